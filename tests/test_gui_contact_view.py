"""The friction-cone geometry of the GUI's contact view: the cone has the half angle atan μ
(Eq 28) and is turned onto the surface normal; the margin colours switch where they should."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbosc.gui.contact_view import TIGHT, cone_mesh, margin_level, z_to


@pytest.mark.parametrize("normal", [[0, 0, 1], [0.3, -0.2, 0.9], [1, 0, 0], [0, 0, -1], [0.0, 1e-12, -1.0]])
def test_the_cone_axis_is_turned_onto_the_normal(normal) -> None:
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    w, x, y, z = z_to(n)
    rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
    np.testing.assert_allclose(rotation @ [0.0, 0.0, 1.0], n, atol=1e-9)
    np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)


def test_the_cone_opens_at_the_friction_angle() -> None:
    vertices, faces = cone_mesh(0.8, height=0.1, segments=16)
    ring = vertices[1:]
    np.testing.assert_allclose(np.hypot(ring[:, 0], ring[:, 1]) / ring[:, 2], 0.8, rtol=1e-6)  # tan(half angle) = μ
    assert faces.shape == (16, 3) and faces.max() == 16 and np.all(faces[:, 0] == 0)  # a fan from the apex


def test_margin_levels() -> None:
    mu = 0.8
    assert margin_level(0.5, mu) == "ok"
    assert margin_level(TIGHT * mu * 0.99, mu) == "tight"
    assert margin_level(0.0, mu) == "outside" and margin_level(-0.1, mu) == "outside"
    assert margin_level(float("nan"), mu) == "outside"
