"""The 3D view: body meshes added once, then body poses, contact forces and task goals streamed.

Meshes come from the engine's ``scene`` queryable (:mod:`wbosc.behaviors.live.geometry`), one merged triangle mesh
per MuJoCo body, added once; each telemetry message moves them (``bodies`` poses). Contacts (force
arrows, CoPs, friction cones) are :mod:`wbosc.gui.contact_view`'s, the red arrows of infeasible tasks'
uncontrollable directions :mod:`wbosc.gui.uncontrollable_view`'s. Every task with a point goal
(``goals``) gets a transform gizmo: dragging it sends ``set_goal``; while the user drags (and for :data:`HOLD_AFTER_DRAG` s after) telemetry does
not move it back.
"""  # noqa: E501 (docstring: rewrapping would change its text)

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, cast

import numpy as np
import viser

from wbosc.controller.plant import BodyMesh
from wbosc.gui.contact_view import ContactView
from wbosc.gui.uncontrollable_view import UncontrollableView

HOLD_AFTER_DRAG = 1.0  # s
GOAL_SCALE = 0.12


class SceneView:
    """Owns the scene nodes under ``/world`` (bodies), ``/contacts`` and ``/goals``."""

    def __init__(self, server: viser.ViserServer, on_goal: Callable[[str, list[float]], None]) -> None:
        self.server = server
        self.on_goal = on_goal
        self._bodies: list[viser.SceneNodeHandle] = []
        self.contacts = ContactView(server)
        self.uncontrollable = UncontrollableView(server)
        self._goals: dict[str, viser.TransformControlsHandle] = {}
        self._touched: dict[str, float] = {}
        server.scene.add_grid("/floor", width=6.0, height=6.0, cell_size=0.25)

    def build(self, meshes: list[BodyMesh]) -> None:
        """Replace the body meshes (called when an engine (re)appears)."""
        self.clear()
        for mesh in meshes:
            color = cast("tuple[int, int, int]", tuple(int(255 * c) for c in mesh.rgba[:3]))
            opacity = mesh.rgba[3] if mesh.rgba[3] < 1.0 else None
            self._bodies.append(self.server.scene.add_mesh_simple(
                f"/world/{mesh.body_id}_{mesh.name}", mesh.vertices, mesh.faces, color=color, opacity=opacity
            ))

    def clear(self) -> None:
        for handle in self._bodies:
            handle.remove()
        self._bodies = []
        for name in list(self._goals):
            self._remove_goal(name)
        self.contacts.clear()
        self.uncontrollable.clear()

    def update(self, telemetry: dict[str, Any]) -> None:
        """Move everything to the poses of one telemetry message."""
        bodies = telemetry.get("bodies") or {}
        positions, quats = bodies.get("pos", []), bodies.get("quat", [])
        with self.server.atomic():
            if len(positions) == len(self._bodies):
                for handle, position, quat in zip(self._bodies, positions, quats):
                    handle.position = position
                    handle.wxyz = quat
            self.contacts.update(telemetry.get("contacts") or [])
            self.uncontrollable.update(telemetry.get("tasks") or [])
            self._update_goals(telemetry.get("goals") or {})

    # -- goals ----------------------------------------------------------------------------------
    def _remove_goal(self, name: str) -> None:
        self._goals.pop(name).remove()
        self._touched.pop(name, None)

    def _update_goals(self, goals: dict[str, list[float]]) -> None:
        for name in [n for n in self._goals if n not in goals]:
            self._remove_goal(name)
        now = time.monotonic()
        for name, position in goals.items():
            handle = self._goals.get(name)
            if handle is None:
                handle = self.server.scene.add_transform_controls(
                    f"/goals/{name}", scale=GOAL_SCALE, disable_rotations=True, position=position,  # type: ignore[arg-type]  # any 3-sequence
                )
                self.server.scene.add_label(f"/goals/{name}/label", name)
                handle.on_update(self._goal_callback(name))
                self._goals[name] = handle
            elif now - self._touched.get(name, -1e9) > HOLD_AFTER_DRAG:
                if np.linalg.norm(np.asarray(handle.position) - position) > 1e-4:
                    handle.position = position  # type: ignore[assignment]  # viser takes any 3-sequence

    def _goal_callback(self, name: str) -> Callable[[viser.TransformControlsEvent], None]:
        def moved(event: viser.TransformControlsEvent) -> None:
            if event.client is None:
                return
            self._touched[name] = time.monotonic()
            self.on_goal(name, [float(x) for x in event.target.position])
        return moved
