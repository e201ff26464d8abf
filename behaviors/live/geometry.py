"""Scene geometry on the wire: the plant's merged body meshes for remote viewers.

The engine asks its plant once for the visual meshes (:meth:`~wbosc.controller.plant.Plant.visual_meshes`,
one merged mesh per body) and serves them on the ``scene`` queryable (:func:`encode` /
:func:`decode`), so a GUI on another machine needs no robot files; it then streams only body
poses (telemetry ``bodies``). ``DEFAULT_CELL`` is the simplification grid the engine asks for.
"""

from __future__ import annotations

import base64
import json

import numpy as np

from wbosc.behaviors.live.protocol import PROTOCOL_VERSION, decode_large
from wbosc.controller.plant import BodyMesh

DEFAULT_CELL = 0.006  # m


def encode(bodies: list[BodyMesh]) -> bytes:
    """Wire form: JSON with base64 little-endian float32 vertices / uint32 faces."""
    entries = [{
        "name": body.name,
        "body_id": body.body_id,
        "rgba": list(body.rgba),
        "vertices": base64.b64encode(body.vertices.astype("<f4").tobytes()).decode(),
        "faces": base64.b64encode(body.faces.astype("<u4").tobytes()).decode(),
    } for body in bodies]
    return json.dumps({"v": PROTOCOL_VERSION, "bodies": entries}).encode()


def decode(payload: bytes) -> list[BodyMesh]:
    message = decode_large(payload)
    bodies = []
    for entry in message["bodies"]:
        vertices = np.frombuffer(base64.b64decode(entry["vertices"]), dtype="<f4").reshape(-1, 3)
        faces = np.frombuffer(base64.b64decode(entry["faces"]), dtype="<u4").reshape(-1, 3)
        bodies.append(BodyMesh(str(entry["name"]), int(entry["body_id"]), vertices, faces,
                               tuple(float(c) for c in entry["rgba"])))  # type: ignore[arg-type]  # rgba: four components
    return bodies
