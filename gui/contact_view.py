"""The contacts in the 3D view: force arrows, CoPs and friction cones with their margins.

Per active contact (telemetry ``contacts``, see :mod:`wbosc.behaviors.live.protocol`):

* two force arrows from the CoP, :data:`FORCE_SCALE` m per N: the controller's estimate (Eq 6,
  orange) and the force the plant senses on the contact body (blue);
* the CoP the controller estimates (Eq 16-17, a magenta point);
* the friction cone (Eq 28: half angle ``atan μ`` about the surface normal, apex at the CoP),
  translucent, coloured by the margin ``μ - |f_t| / f_n`` relative to ``μ``: green with room to
  spare, yellow when less than :data:`TIGHT` of it is left, red outside the cone;
* a label with the normal force and the margin.

Arrows and CoPs are one node each for all contacts; cones and labels one node per contact,
created when a contact appears and removed when it goes.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import viser

FORCE_SCALE = 0.0015  # m per N: ~0.25 m for the G1 standing on one foot
ESTIMATED_COLOR = (230, 120, 20)
SENSED_COLOR = (30, 110, 230)
COP_COLOR = (200, 30, 200)
CONE_HEIGHT = 0.07  # m
CONE_SEGMENTS = 24
CONE_OPACITY = 0.35
TIGHT = 0.25  # fraction of μ left below which a contact is close to slipping
MARGIN_COLORS = {"ok": (40, 170, 70), "tight": (230, 190, 0), "outside": (220, 40, 40)}


def cone_mesh(mu: float, height: float = CONE_HEIGHT, segments: int = CONE_SEGMENTS) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of a friction cone's side: apex at the origin, opening along +z."""
    angles = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    ring = np.column_stack([mu * height * np.cos(angles), mu * height * np.sin(angles), np.full(segments, height)])
    vertices = np.vstack([np.zeros(3), ring]).astype(np.float32)
    faces = np.array([[0, 1 + i, 1 + (i + 1) % segments] for i in range(segments)], dtype=np.uint32)
    return vertices, faces


def z_to(normal: np.ndarray) -> np.ndarray:
    """wxyz quaternion of the shortest rotation taking +z onto the unit vector ``normal``."""
    z = np.array([0.0, 0.0, 1.0])
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    w = 1.0 + float(z @ n)
    if w < 1e-9:  # opposite: half a turn about x
        return np.array([0.0, 1.0, 0.0, 0.0])
    quat = np.concatenate([[w], np.cross(z, n)])
    return quat / np.linalg.norm(quat)


def margin_level(margin: float, mu: float) -> str:
    """``outside`` the cone, ``tight`` (less than TIGHT of μ left) or ``ok``."""
    if not margin > 0.0:
        return "outside"
    return "tight" if margin < TIGHT * mu else "ok"


class ContactView:
    """Owns the scene nodes under ``/contacts``."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self._arrows: viser.SceneNodeHandle | None = None
        self._cops: viser.SceneNodeHandle | None = None
        self._count = -1
        self._cones: dict[str, viser.MeshHandle] = {}
        self._labels: dict[str, viser.LabelHandle] = {}

    def clear(self) -> None:
        for handle in (self._arrows, self._cops, *self._cones.values(), *self._labels.values()):
            if handle is not None:
                handle.remove()
        self._arrows = self._cops = None
        self._count = -1
        self._cones, self._labels = {}, {}

    def update(self, contacts: list[dict[str, Any]]) -> None:
        """Draw the contacts of one telemetry message (call inside ``server.atomic()``)."""
        drawn = [c for c in contacts if c.get("force") is not None and c.get("cop") is not None]
        if not drawn:
            self.clear()
            return
        self._update_arrows(drawn)
        names = {c["name"] for c in drawn}
        for name in [n for n in self._cones if n not in names]:
            self._cones.pop(name).remove()
            self._labels.pop(name).remove()
        for contact in drawn:
            if contact.get("normal") is not None and contact.get("friction") is not None:
                self._update_cone(contact)

    def _update_arrows(self, drawn: list[dict[str, Any]]) -> None:
        cops = np.array([c["cop"] for c in drawn], dtype=float)
        estimated = np.array([c["force"] for c in drawn], dtype=float)
        sensed = np.array([c.get("sensed_force", c["force"]) for c in drawn], dtype=float)
        arrows = np.concatenate([np.stack([cops, cops + FORCE_SCALE * estimated], axis=1),
                                 np.stack([cops, cops + FORCE_SCALE * sensed], axis=1)]).astype(np.float32)
        colors = np.array([ESTIMATED_COLOR] * len(drawn) + [SENSED_COLOR] * len(drawn), dtype=np.uint8)
        if len(drawn) != self._count:
            for handle in (self._arrows, self._cops):
                if handle is not None:
                    handle.remove()
            self._arrows = self.server.scene.add_arrows(
                "/contacts/forces", arrows, colors, shaft_radius=0.006, head_radius=0.015, head_length=0.03)
            self._cops = self.server.scene.add_point_cloud(
                "/contacts/cops", cops.astype(np.float32), COP_COLOR, point_size=0.03, point_shape="circle")
            self._count = len(drawn)
        else:
            self._arrows.points = arrows  # type: ignore[union-attr]  # created on the first draw (branch above)
            self._cops.points = cops.astype(np.float32)  # type: ignore[union-attr]  # created on the first draw (branch above)

    def _update_cone(self, contact: dict[str, Any]) -> None:
        name, mu, margin = contact["name"], float(contact["friction"]), float(contact["friction_margin"])
        cop, normal = np.asarray(contact["cop"], dtype=float), np.asarray(contact["normal"], dtype=float)
        level = margin_level(margin, mu)
        cone = self._cones.get(name)
        if cone is None:
            vertices, faces = cone_mesh(mu)
            cone = self._cones[name] = self.server.scene.add_mesh_simple(
                f"/contacts/cones/{name}", vertices, faces, color=MARGIN_COLORS[level], opacity=CONE_OPACITY,
                side="double", flat_shading=True, cast_shadow=False, receive_shadow=False)
            self._labels[name] = self.server.scene.add_label(f"/contacts/labels/{name}", "", font_screen_scale=0.7)
        cone.position = tuple(cop)
        cone.wxyz = tuple(z_to(normal))
        if cone.color != MARGIN_COLORS[level]:
            cone.color = MARGIN_COLORS[level]
        label = self._labels[name]
        label.position = tuple(cop + (CONE_HEIGHT + 0.02) * normal)
        text = f"{name}: {contact['normal_force']:.0f} N · friction margin {margin:.2f}" + (
            " (slipping)" if level == "outside" else "")
        if label.text != text:
            label.text = text
