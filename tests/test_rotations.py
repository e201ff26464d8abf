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


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-5, 1e-4, 0.3, 2.0, np.pi - 1e-3, np.pi - 1e-5, np.pi - 1e-9, np.pi])
def test_rotation_error_is_pinocchios_log3(angle: float) -> None:
    for axis in RNG.normal(size=(5, 3)):
        axis /= np.linalg.norm(axis)
        rotation = pin.exp3(RNG.normal(size=3))
        goal = pin.exp3(angle * axis) @ rotation
        expected = pin.log3(goal @ rotation.T)
        error = rotations.rotation_error(goal, rotation)
        if angle > np.pi - 1e-4:  # ±axis at π: the same rotation; conditioned as 1/sin θ near it
            assert np.allclose(pin.exp3(error), pin.exp3(expected), atol=1e-9)
            assert abs(np.linalg.norm(error) - np.linalg.norm(expected)) < 1e-9
        else:
            assert np.allclose(error, expected, rtol=0, atol=1e-12)
