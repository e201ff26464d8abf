"""The closed-form rotations of controller/rotations.py agree with Pinocchio's at random inputs."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbosc.controller import rotations

RNG = np.random.default_rng(5)
RPYS = [RNG.uniform([-np.pi, -1.5, -np.pi], [np.pi, 1.5, np.pi]) for _ in range(20)]


@pytest.mark.parametrize("rpy", RPYS)
def test_rpy_forms_match_pinocchio(rpy: np.ndarray) -> None:
    expected = pin.rpy.rpyToMatrix(*rpy)
    assert np.allclose(rotations.rpy_to_matrix(rpy), expected, atol=1e-15)
    w, x, y, z = rotations.rpy_to_quat_wxyz(rpy)
    assert np.allclose(pin.Quaternion(w, x, y, z).toRotationMatrix(), expected, atol=1e-15)
    assert np.allclose(rotations.quat_wxyz_to_matrix(2 * w, 2 * x, 2 * y, 2 * z), expected, atol=1e-15)  # any norm


def test_cross_products_and_skew() -> None:
    a, b = RNG.normal(size=(2, 7, 3))
    assert np.allclose(rotations.cross(a[0], b[0]), np.cross(a[0], b[0]), atol=1e-15)
    assert np.allclose(rotations.skew(a[0]) @ b[0], np.cross(a[0], b[0]), atol=1e-15)
    assert np.allclose(rotations.skew(a[0]), pin.skew(a[0]), atol=0)
