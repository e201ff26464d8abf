"""Rotations and cross products, in one place: the closed forms the rest of the code calls.

Pinocchio's (``pin.rpy``, ``pin.Quaternion``, ``pin.log3``) serve the task goals; these are the
few closed forms that run every servo tick or inside per-contact loops, where a call into
Pinocchio costs more than the arithmetic, or that fix a convention for robot description files
and scenes (URDF roll-pitch-yaw, MuJoCo's w-first quaternions). Each is checked against
Pinocchio's in ``tests/test_rotations.py``. (The gaze task keeps its own float-tuple vector
helpers: its whole error runs on Python floats.)
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """Rotation matrix R = Rz(yaw) Ry(pitch) Rx(roll), the URDF convention."""
    cr, sr = np.cos(rpy[0]), np.sin(rpy[0])
    cp, sp = np.cos(rpy[1]), np.sin(rpy[1])
    cy, sy = np.cos(rpy[2]), np.sin(rpy[2])
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rpy_to_quat_wxyz(rpy: Iterable[float]) -> np.ndarray:
    """Quaternion (w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll), the URDF convention."""
    roll, pitch, yaw = (0.5 * float(a) for a in rpy)
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def quat_wxyz_to_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    """Rotation matrix of a quaternion; the quaternion need not be exactly unit norm."""
    s = 2.0 / (w * w + x * x + y * y + z * z)
    wx, wy, wz = s * w * x, s * w * y, s * w * z
    xx, xy, xz = s * x * x, s * x * y, s * x * z
    yy, yz, zz = s * y * y, s * y * z, s * z * z
    return np.array(
        [
            [1.0 - yy - zz, xy - wz, xz + wy],
            [xy + wz, 1.0 - xx - zz, yz - wx],
            [xz - wy, yz + wx, 1.0 - xx - yy],
        ]
    )


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """3-vector cross product without ``np.cross``'s per-call axis handling (any indexable a, b)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def skew(r: np.ndarray) -> np.ndarray:
    """[r]×, the matrix with [r]× v = r × v."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
