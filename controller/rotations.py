"""Rotations and cross products, in one place: the closed forms the rest of the code calls.

Pinocchio's (``pin.rpy``, ``pin.Quaternion``) serve the task goals; these are the few closed
forms that run every servo tick (the orientation error, a compiled ``log3``) or inside
per-contact loops, where a call into Pinocchio costs more than the arithmetic, or that fix a
convention for robot description files and scenes (URDF roll-pitch-yaw, MuJoCo's w-first
quaternions). Each is checked against Pinocchio's in ``tests/test_rotations.py``. (The gaze task
keeps its own float-tuple vector helpers: its whole error runs on Python floats.)

Orientation goals are written and logged as roll, pitch, yaw, but tracked as rotations: the
rates of a roll-pitch-yaw goal convert to the world angular velocity and acceleration the
orientation rows take as feedforward (``rpy_rates_to_angular``), and an SO(3) trajectory gives
its rates back as roll-pitch-yaw rates (``angular_to_rpy_rates``), through Pinocchio's
roll-pitch-yaw Jacobian ``ω = J(φ) φ̇`` and its time derivative.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import pinocchio as pin

from wbosc.controller.kernel_cache import njit

#: |cos pitch| below which roll and yaw are one axis (gimbal lock): no roll-pitch-yaw rates exist
#: for a general angular velocity there, and ``angular_to_rpy_rates`` gives zero rates.
GIMBAL_LOCK_COS = 1e-6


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


def rpy_rates_to_angular(rpy: np.ndarray, rpy_rate: np.ndarray,
                         rpy_acceleration: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World angular velocity and acceleration of R(φ(t)) = Rz(y) Ry(p) Rx(r) from φ, φ̇, φ̈:
    ``ω = J φ̇`` and ``ω̇ = J φ̈ + J̇ φ̇`` (Pinocchio's roll-pitch-yaw Jacobian, world axes).
    Defined everywhere, gimbal lock included."""
    rpy = np.asarray(rpy, dtype=float)
    rate = np.asarray(rpy_rate, dtype=float)
    jacobian = pin.rpy.computeRpyJacobian(rpy, pin.ReferenceFrame.WORLD)
    jacobian_rate = pin.rpy.computeRpyJacobianTimeDerivative(rpy, rate, pin.ReferenceFrame.WORLD)
    return jacobian @ rate, jacobian @ np.asarray(rpy_acceleration, dtype=float) + jacobian_rate @ rate


def angular_to_rpy_rates(rpy: np.ndarray, angular_velocity: np.ndarray,
                         angular_acceleration: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """φ̇ and φ̈ of a rotation moving at world angular velocity ω and acceleration ω̇ through
    R(φ): the inverse of :func:`rpy_rates_to_angular`. At gimbal lock (``GIMBAL_LOCK_COS``) there
    are none: zero rates (a goal passing exactly through pitch ±π/2 loses its feedforward there)."""
    rpy = np.asarray(rpy, dtype=float)
    if abs(math.cos(rpy[1])) < GIMBAL_LOCK_COS:
        return np.zeros(3), np.zeros(3)
    jacobian = pin.rpy.computeRpyJacobian(rpy, pin.ReferenceFrame.WORLD)
    rate = np.linalg.solve(jacobian, np.asarray(angular_velocity, dtype=float))
    jacobian_rate = pin.rpy.computeRpyJacobianTimeDerivative(rpy, rate, pin.ReferenceFrame.WORLD)
    return rate, np.linalg.solve(jacobian, np.asarray(angular_acceleration, dtype=float) - jacobian_rate @ rate)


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
