"""The 3D view: body meshes added once, then body poses, contact forces and task goals streamed.

Meshes come from the engine's ``scene`` queryable (:mod:`wbosc.behaviors.live.geometry`), one merged triangle mesh
per MuJoCo body, added once; each telemetry message moves them (``bodies`` poses). Contacts are drawn as arrows
(the predicted contact force, :data:`FORCE_SCALE` m per N) starting at each contact's CoP, with
the CoPs as points. Every task with a point goal (``goals``) gets a transform gizmo: dragging it
sends ``set_goal``; while the user drags (and for :data:`HOLD_AFTER_DRAG` s after) telemetry does
not move it back.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import viser

from wbosc.controller.plant import BodyMesh

FORCE_SCALE = 0.0015  # m per N: ~0.25 m for the G1 standing on one foot
HOLD_AFTER_DRAG = 1.0  # s
FORCE_COLOR = (230, 120, 20)
COP_COLOR = (200, 30, 200)
GOAL_SCALE = 0.12


class SceneView:
    """Owns the scene nodes under ``/world`` (bodies), ``/contacts`` and ``/goals``."""

    def __init__(self, server: viser.ViserServer, on_goal: Callable[[str, list[float]], None]) -> None:
        self.server = server
        self.on_goal = on_goal
        self._bodies: list[viser.SceneNodeHandle] = []
        self._arrows: viser.SceneNodeHandle | None = None
        self._cops: viser.SceneNodeHandle | None = None
        self._contact_count = -1
        self._goals: dict[str, viser.TransformControlsHandle] = {}
        self._touched: dict[str, float] = {}
        server.scene.add_grid("/floor", width=6.0, height=6.0, cell_size=0.25)

    def build(self, meshes: list[BodyMesh]) -> None:
        """Replace the body meshes (called when an engine (re)appears)."""
        self.clear()
        for mesh in meshes:
            color = tuple(int(255 * c) for c in mesh.rgba[:3])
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
        self._remove_contacts()

    def update(self, telemetry: dict[str, Any]) -> None:
        """Move everything to the poses of one telemetry message."""
        bodies = telemetry.get("bodies") or {}
        positions, quats = bodies.get("pos", []), bodies.get("quat", [])
        with self.server.atomic():
            if len(positions) == len(self._bodies):
                for handle, position, quat in zip(self._bodies, positions, quats):
                    handle.position = position
                    handle.wxyz = quat
            self._update_contacts(telemetry.get("contacts") or [])
            self._update_goals(telemetry.get("goals") or {})

    # -- contacts -------------------------------------------------------------------------------
    def _remove_contacts(self) -> None:
        for handle in (self._arrows, self._cops):
            if handle is not None:
                handle.remove()
        self._arrows = self._cops = None
        self._contact_count = -1

    def _update_contacts(self, contacts: list[dict[str, Any]]) -> None:
        drawn = [c for c in contacts if c.get("force") is not None and c.get("cop") is not None]
        if not drawn:
            self._remove_contacts()
            return
        cops = np.array([c["cop"] for c in drawn], dtype=float)
        tips = cops + FORCE_SCALE * np.array([c["force"] for c in drawn], dtype=float)
        arrows = np.stack([cops, tips], axis=1).astype(np.float32)
        if len(drawn) != self._contact_count:
            self._remove_contacts()
            self._arrows = self.server.scene.add_arrows(
                "/contacts/forces", arrows, FORCE_COLOR, shaft_radius=0.006, head_radius=0.015, head_length=0.03
            )
            self._cops = self.server.scene.add_point_cloud(
                "/contacts/cops", cops.astype(np.float32), COP_COLOR, point_size=0.03, point_shape="circle"
            )
            self._contact_count = len(drawn)
        else:
            self._arrows.points = arrows  # type: ignore[union-attr]
            self._cops.points = cops.astype(np.float32)  # type: ignore[union-attr]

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
                    f"/goals/{name}", scale=GOAL_SCALE, disable_rotations=True, position=position
                )
                self.server.scene.add_label(f"/goals/{name}/label", name)
                handle.on_update(self._goal_callback(name))
                self._goals[name] = handle
            elif now - self._touched.get(name, -1e9) > HOLD_AFTER_DRAG:
                if np.linalg.norm(np.asarray(handle.position) - position) > 1e-4:
                    handle.position = position

    def _goal_callback(self, name: str) -> Callable[[viser.TransformControlsEvent], None]:
        def moved(event: viser.TransformControlsEvent) -> None:
            if event.client is None:
                return
            self._touched[name] = time.monotonic()
            self.on_goal(name, [float(x) for x in event.target.position])
        return moved
