"""Rotations and cross products, in one place: the closed forms the rest of the code calls.

Pinocchio's (``pin.rpy``, ``pin.Quaternion``) serve the task goals; these are the few closed
forms that run every servo tick (the orientation error, a compiled ``log3``) or inside
per-contact loops, where a call into Pinocchio costs more than the arithmetic, or that fix a
convention for robot description files and scenes (URDF roll-pitch-yaw, MuJoCo's w-first
quaternions). Each is checked against Pinocchio's in ``tests/test_rotations.py``. (The gaze task
keeps its own float-tuple vector helpers: its whole error runs on Python floats.)
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from wbosc.controller.kernel_cache import njit


def nearest_turn(angles: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``angles`` shifted by whole turns (2π) to within π of ``reference``, each on its own: the
    same rotation written so that a move from one to the other in roll, pitch and yaw turns the
    short way (3.1 -> -3.1 rad is 0.08 rad, not 6.2)."""
    angles, reference = np.asarray(angles, float), np.asarray(reference, float)
    return angles + 2.0 * np.pi * np.round((reference - angles) / (2.0 * np.pi))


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


@njit(cache=True)
def quat_wxyz_to_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    """Rotation matrix of a quaternion; the quaternion need not be exactly unit norm (compiled:
    the servo tick's state read calls it too)."""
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


@njit(cache=True)
def rotation_error(goal: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """``log3(goal rotationᵀ)``: the world-axes rotation vector taking ``rotation`` to ``goal``
    (an orientation task's error), in one compiled call instead of a product and a Pinocchio call.

    With M = goal rotationᵀ, w = vee(M - Mᵀ) / 2 = sin θ a and cos θ = (tr M - 1) / 2, the angle is
    atan2(|w|, cos θ) and the result θ w / |w| (θ/sin θ by its series near 0). Near π, where w
    vanishes, the axis comes from (M + Mᵀ) / 2 - cos θ I = (1 - cos θ) a aᵀ (its largest column),
    with the sign of w."""
    M = goal @ rotation.T
    wx, wy, wz = 0.5 * (M[2, 1] - M[1, 2]), 0.5 * (M[0, 2] - M[2, 0]), 0.5 * (M[1, 0] - M[0, 1])
    cosine = 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0)
    sine = math.sqrt(wx * wx + wy * wy + wz * wz)
    theta = math.atan2(sine, cosine)
    result = np.empty(3)
    if theta < 1e-4:  # θ / sin θ = 1 + θ²/6 + 7θ⁴/360 (+ O(θ⁶) < 1e-25)
        scale = 1.0 + sine * sine / 6.0 + 7.0 * sine ** 4 / 360.0
        result[0], result[1], result[2] = scale * wx, scale * wy, scale * wz
    elif theta < math.pi - 1e-4:
        scale = theta / sine
        result[0], result[1], result[2] = scale * wx, scale * wy, scale * wz
    else:  # near π: the axis from the symmetric part
        best = 0
        for i in range(1, 3):
            if M[i, i] > M[best, best]:
                best = i
        column = np.empty(3)
        for i in range(3):
            column[i] = 0.5 * (M[i, best] + M[best, i])
        column[best] -= cosine
        norm = math.sqrt(column[0] ** 2 + column[1] ** 2 + column[2] ** 2)
        sign = 1.0 if column[0] * wx + column[1] * wy + column[2] * wz >= 0.0 else -1.0
        for i in range(3):
            result[i] = sign * theta * column[i] / norm
    return result
