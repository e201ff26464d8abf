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
its rates back as roll-pitch-yaw rates (``angular_to_rpy_rates``), through the roll-pitch-yaw
Jacobian ``ω = J(φ) φ̇`` and its time derivative. These, ``exp3``, its right Jacobian,
``rpy_to_matrix`` and ``matrix_to_rpy`` are compiled: an SO(3) goal ramp samples them every tick
(73 µs a sample through Pinocchio's Python calls), and a moving orientation goal sets its rotation
and feedforward in one call (``rpy_goal``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from wbosc.controller.kernel_cache import njit

#: |cos pitch| below which roll and yaw are one axis (gimbal lock): no roll-pitch-yaw rates exist
#: for a general angular velocity there, and ``angular_to_rpy_rates`` gives zero rates.
GIMBAL_LOCK_COS = 1e-6


@njit(cache=True)
def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """Rotation matrix R = Rz(yaw) Ry(pitch) Rx(roll) of a float array, the URDF convention."""
    cr, sr = math.cos(rpy[0]), math.sin(rpy[0])
    cp, sp = math.cos(rpy[1]), math.sin(rpy[1])
    cy, sy = math.cos(rpy[2]), math.sin(rpy[2])
    rotation = np.empty((3, 3))
    rotation[0, 0], rotation[0, 1], rotation[0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    rotation[1, 0], rotation[1, 1], rotation[1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    rotation[2, 0], rotation[2, 1], rotation[2, 2] = -sp, cp * sr, cp * cr
    return rotation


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


@njit(cache=True)
def rpy_jacobian(rpy: np.ndarray) -> np.ndarray:
    """J(φ) of ``ω = J(φ) φ̇`` for R(φ) = Rz(y) Ry(p) Rx(r), ω in world axes: the columns are the
    roll axis Rz Ry x, the pitch axis Rz y and the yaw axis z (Pinocchio's ``computeRpyJacobian``
    in ``WORLD``, compiled)."""
    cp, sp = math.cos(rpy[1]), math.sin(rpy[1])
    cy, sy = math.cos(rpy[2]), math.sin(rpy[2])
    jacobian = np.zeros((3, 3))
    jacobian[0, 0], jacobian[1, 0], jacobian[2, 0] = cy * cp, sy * cp, -sp
    jacobian[0, 1], jacobian[1, 1] = -sy, cy
    jacobian[2, 2] = 1.0
    return jacobian


@njit(cache=True)
def rpy_jacobian_rate(rpy: np.ndarray, rate: np.ndarray) -> np.ndarray:
    """dJ/dt of :func:`rpy_jacobian` along φ̇ = ``rate`` (``computeRpyJacobianTimeDerivative``, WORLD)."""
    cp, sp = math.cos(rpy[1]), math.sin(rpy[1])
    cy, sy = math.cos(rpy[2]), math.sin(rpy[2])
    pitch_rate, yaw_rate = rate[1], rate[2]
    derivative = np.zeros((3, 3))
    derivative[0, 0] = -sy * cp * yaw_rate - cy * sp * pitch_rate
    derivative[1, 0] = cy * cp * yaw_rate - sy * sp * pitch_rate
    derivative[2, 0] = -cp * pitch_rate
    derivative[0, 1], derivative[1, 1] = -cy * yaw_rate, -sy * yaw_rate
    return derivative


@njit(cache=True)
def rpy_rates_to_angular(rpy: np.ndarray, rate: np.ndarray, acceleration: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World angular velocity and acceleration of R(φ(t)) = Rz(y) Ry(p) Rx(r) from φ, φ̇, φ̈ (float
    arrays): ``ω = J φ̇`` and ``ω̇ = J φ̈ + J̇ φ̇`` (:func:`rpy_jacobian`, world axes). Defined
    everywhere, gimbal lock included."""
    jacobian = rpy_jacobian(rpy)
    return jacobian @ rate, jacobian @ acceleration + rpy_jacobian_rate(rpy, rate) @ rate


@njit(cache=True)
def rpy_goal(rpy: np.ndarray, rate: np.ndarray, acceleration: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A roll-pitch-yaw goal sample (float arrays) as what an orientation task tracks: the rotation
    ``R(φ)`` and the world angular velocity and acceleration fed forward
    (:func:`rpy_rates_to_angular`), in one call (a moving goal sets it every tick)."""
    omega, alpha = rpy_rates_to_angular(rpy, rate, acceleration)
    return rpy_to_matrix(rpy), omega, alpha


@njit(cache=True)
def angular_to_rpy_rates(rpy: np.ndarray, omega: np.ndarray, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """φ̇ and φ̈ of a rotation moving at world angular velocity ω and acceleration ω̇ through R(φ)
    (float arrays): the inverse of :func:`rpy_rates_to_angular`. At gimbal lock
    (``GIMBAL_LOCK_COS``) there are none: zero rates (a goal passing exactly through pitch ±π/2
    loses its feedforward there)."""
    cp = math.cos(rpy[1])
    if abs(cp) < GIMBAL_LOCK_COS:
        return np.zeros(3), np.zeros(3)
    sp, cy, sy = math.sin(rpy[1]), math.cos(rpy[2]), math.sin(rpy[2])
    inverse = np.zeros((3, 3))  # J(φ)⁻¹ in closed form (det J = cos p)
    inverse[0, 0], inverse[0, 1] = cy / cp, sy / cp
    inverse[1, 0], inverse[1, 1] = -sy, cy
    inverse[2, 0], inverse[2, 1], inverse[2, 2] = cy * sp / cp, sy * sp / cp, 1.0
    rate = inverse @ omega
    return rate, inverse @ (alpha - rpy_jacobian_rate(rpy, rate) @ rate)


@njit(cache=True)
def matrix_to_rpy(rotation: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) of R = Rz(yaw) Ry(pitch) Rx(roll), pitch in [-π/2, π/2] (Pinocchio's
    ``matrixToRpy``, compiled). At gimbal lock only yaw ∓ roll is defined: yaw is 0 there."""
    pitch = math.atan2(-rotation[2, 0], math.hypot(rotation[0, 0], rotation[1, 0]))
    result = np.empty(3)
    if abs(math.cos(pitch)) >= GIMBAL_LOCK_COS:
        result[0] = math.atan2(rotation[2, 1], rotation[2, 2])
        result[2] = math.atan2(rotation[1, 0], rotation[0, 0])
    elif pitch > 0.0:  # R[0, 1] = sin(r - y), R[1, 1] = cos(r - y)
        result[0], result[2] = math.atan2(rotation[0, 1], rotation[1, 1]), 0.0
    else:  # R[0, 1] = -sin(r + y), R[1, 1] = cos(r + y)
        result[0], result[2] = math.atan2(-rotation[0, 1], rotation[1, 1]), 0.0
    result[1] = pitch
    return result


@njit(cache=True)
def _skew_terms(v: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """θ = |v|, [v]× and [v]×²."""
    theta = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    hat = np.zeros((3, 3))
    hat[0, 1], hat[0, 2], hat[1, 2] = -v[2], v[1], -v[0]
    hat[1, 0], hat[2, 0], hat[2, 1] = v[2], -v[1], v[0]
    return theta, hat, hat @ hat


@njit(cache=True)
def exp3(v: np.ndarray) -> np.ndarray:
    """exp([v]×) = I + (sin θ / θ) [v]× + ((1 - cos θ) / θ²) [v]×² (Rodrigues; series below 1e-3
    rad; Pinocchio's ``exp3``, compiled)."""
    theta, hat, hat2 = _skew_terms(v)
    if theta < 1e-3:
        t2 = theta * theta
        a, b = 1.0 - t2 / 6.0 + t2 * t2 / 120.0, 0.5 - t2 / 24.0 + t2 * t2 / 720.0
    else:
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / (theta * theta)
    return np.eye(3) + a * hat + b * hat2


@njit(cache=True)
def right_jacobian3(v: np.ndarray) -> np.ndarray:
    """SO(3)'s right Jacobian Jr(v) = I - ((1 - cos θ) / θ²) [v]× + ((θ - sin θ) / θ³) [v]×²:
    exp(v + δ) ≈ exp(v) exp(Jr(v) δ) (series below 1e-3 rad; Pinocchio's ``Jexp3``, compiled)."""
    theta, hat, hat2 = _skew_terms(v)
    if theta < 1e-3:
        t2 = theta * theta
        b, c = 0.5 - t2 / 24.0 + t2 * t2 / 720.0, 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0
    else:
        b = (1.0 - math.cos(theta)) / (theta * theta)
        c = (theta - math.sin(theta)) / (theta * theta * theta)
    return np.eye(3) - b * hat + c * hat2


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
