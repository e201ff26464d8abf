"""Checkpoints: the plant's complete physics state, recorded every :data:`CHECKPOINT_SECONDS`.

A checkpoint message (encoding ``wbosc-checkpoint``) is the magic ``WBC1``, a little-endian ``u32``
header length, a JSON header (``tick``, ``time``, ``size``) and the state vector
(:meth:`Plant.physics_state <wbosc.controller.plant.Plant.physics_state>`, float64: MuJoCo's
``mjSTATE_INTEGRATION``, all it needs to continue bit for bit). A fork re-runs the recorded run and
compares its physics with every checkpoint it passes (:mod:`~wbosc.behaviors.recording.fork`): the
proof that it reproduces the recording, and where it stopped doing so if it does not.

Not recorded (yet): the controller's own state (task filters and integrators, goal tracks, the
internal-force integrators and planner, the state machine's clocks), which a resume straight from a
checkpoint would need; a fork therefore re-runs the run from its start.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass

import numpy as np

ENCODING = "wbosc-checkpoint"
MAGIC = b"WBC1"
_LENGTH = struct.Struct("<I")
CHECKPOINT_SECONDS = 0.1
MAX_STATE = 1 << 20  # floats a reader accepts


class CheckpointError(ValueError):
    """A checkpoint message that is not what this module writes."""


@dataclass(frozen=True)
class Checkpoint:
    tick: int  # the plant's time over its step, after the tick
    time: float
    physics: np.ndarray


def encode(tick: int, time: float, physics: np.ndarray) -> bytes:
    header = json.dumps({"tick": int(tick), "time": float(time), "size": int(physics.size)}).encode()
    return MAGIC + _LENGTH.pack(len(header)) + header + np.ascontiguousarray(physics, dtype="<f8").tobytes()


def decode(payload: bytes) -> Checkpoint:
    if payload[:4] != MAGIC or len(payload) < 8:
        raise CheckpointError("not a wbosc checkpoint (bad magic)")
    (length,) = _LENGTH.unpack(payload[4:8])
    try:
        header = json.loads(payload[8 : 8 + length])
        tick, time, size = int(header["tick"]), float(header["time"]), int(header["size"])
    except (ValueError, KeyError, TypeError) as exc:
        raise CheckpointError(f"unreadable checkpoint header: {exc}") from None
    if not 0 <= size <= MAX_STATE or len(payload) != 8 + length + 8 * size:
        raise CheckpointError(f"checkpoint of {size} floats does not match its {len(payload)} bytes")
    return Checkpoint(tick, time, np.frombuffer(payload, dtype="<f8", offset=8 + length).copy())
