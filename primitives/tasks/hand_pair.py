"""Kinematics of the two-hand "augmented object" (seed Sec. 4.3, Eq 60-69), shared by the
``object_position``, ``object_orientation`` and ``dual_hand_tension`` tasks.

Two point contacts, right hand ``p_rh`` and left hand ``p_lh`` (frame origins, world axes), with
position Jacobians ``J_rh``, ``J_lh`` (linear rows only: point contacts transmit no moments) and
drifts ``J̇ v``. Let ``r = p_lh - p_rh``, ``ℓ = |r|``, ``u = r / ℓ`` (the line from the right to the
left hand), ``w = ṙ = (J_lh - J_rh) v`` and ``α = (J̇_lh - J̇_rh) v``.

Virtual frame (Eq 62): ``y_v = u``, ``z_v`` = world up made perpendicular to ``u``,
``z_v = (e_z - u_z u) / |e_z - u_z u|``, ``x_v = y_v × z_v``; ``⁰R_v = [x_v y_v z_v]``. The frame
is a function of ``u`` alone, so its orientation has two degrees of freedom: the rotations about
``x_v`` (tilting the line) and ``z_v`` (turning it); the rotation about ``y_v`` is not
controllable with point contacts.

Angular velocity of the object (Eq 65-66). With the hand positions taken relative to the
object centre ``c = ½ (p_rh + p_lh)`` (``p_rh - c = -r/2``, ``p_lh - c = r/2``) and each hand's
angular rate ``ω_i = (p_i - c) × v_i / |p_i - c|²`` (Eq 66 with the squared norm that makes it an
angular velocity), ``ω = ½ (ω_rh + ω_lh) = u × w / ℓ``, which is the part of the line's angular
velocity normal to ``u`` (``u̇ = ω × u``). In Jacobian form this is Eq 63-64,
``ω = Q_rl J_rl v`` with ``Q_rl = ½ [ (p_rh - c)^ / |p_rh - c|² | (p_lh - c)^ / |p_lh - c|² ]
= (1/ℓ) [ -û | û ]`` and ``J_rl = [J_rh; J_lh]``. Because ``ω ⟂ u`` already,
``⁰R_v S_xz ᵛR_0 = I - u uᵀ`` leaves it unchanged: Eq 63 is a 3-row Jacobian of rank 2. The task
uses its two independent rows, the ``x_v`` and ``z_v`` components (``S_xz ᵛR_0 Q_rl J_rl``):

    J_ori = [ x_vᵀ ; z_vᵀ ] û (J_lh - J_rh) / ℓ = [ z_vᵀ ; -x_vᵀ ] (J_lh - J_rh) / ℓ.

Tension (Eq 67-68): ``Δ_rl J_rl = J_rh - J_lh`` and ``S_y ᵛR_0`` picks the component along
``y_v = u``: ``J_tension = uᵀ (J_rh - J_lh)``, the rate of ``-ℓ``. A positive force on this
coordinate, ``Γ = J_tensionᵀ F``, pushes the right hand along ``+u`` and the left along ``-u``:
it squeezes what lies between the hands with ``F`` at each hand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wbosc.controller.robot_model import RobotModel
from wbosc.controller.rotations import cross

_EZ = np.array([0.0, 0.0, 1.0])
#: |e_z - u_z u| below this: the hand line is (nearly) vertical and the virtual frame undefined.
VERTICAL_LINE_LIMIT = 1e-6


def hand_frames(config: dict, robot: RobotModel) -> tuple[str, str]:
    """The ``right`` and ``left`` hand frames of a dual-hand task's configuration, checked."""
    right, left = config.get("right", "right_hand"), config.get("left", "left_hand")
    robot.frame_id(right)
    robot.frame_id(left)
    if right == left:
        raise ValueError("right and left hand frames must differ")
    return right, left


class HandPairError(RuntimeError):
    """The hands coincide or the line between them is vertical: the virtual frame is undefined."""


@dataclass
class HandPairState:
    """Everything the three object tasks need at the current state (computed once per tick)."""

    p_rh: np.ndarray
    p_lh: np.ndarray
    J_rh: np.ndarray  # (3, nv)
    J_lh: np.ndarray
    a_rh: np.ndarray  # J̇ v (3,)
    a_lh: np.ndarray
    length: float  # ℓ
    u: np.ndarray  # y_v
    x: np.ndarray  # x_v
    z: np.ndarray  # z_v
    w: np.ndarray  # ṙ
    alpha: np.ndarray  # (J̇_lh - J̇_rh) v

    @property
    def rotation(self) -> np.ndarray:
        """⁰R_v, the virtual frame (Eq 62; its quaternion is the seed's λ_virtual_frame)."""
        return np.column_stack([self.x, self.u, self.z])


def virtual_frame_axes(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``x_v, z_v`` of the virtual frame whose ``y_v`` is the unit vector ``u``."""
    z_tilde = _EZ - u[2] * u
    norm = math.sqrt(z_tilde @ z_tilde)
    if norm < VERTICAL_LINE_LIMIT:
        raise HandPairError("the line between the hands is vertical: object orientation undefined")
    z = z_tilde / norm
    return cross(u, z), z


def hand_pair_state(robot: RobotModel, right: str, left: str) -> HandPairState:
    p_rh = robot.frame_placement(right).translation.copy()
    p_lh = robot.frame_placement(left).translation.copy()
    J_rh = robot.frame_jacobian(right)[:3].copy()
    J_lh = robot.frame_jacobian(left)[:3].copy()
    a_rh = robot.frame_drift(right)[:3].copy()
    a_lh = robot.frame_drift(left)[:3].copy()
    r = p_lh - p_rh
    length = math.sqrt(r @ r)
    if length < 1e-6:
        raise HandPairError("the two hand points coincide")
    u = r / length
    x, z = virtual_frame_axes(u)
    w = (J_lh - J_rh) @ robot.v
    return HandPairState(p_rh, p_lh, J_rh, J_lh, a_rh, a_lh, length, u, x, z, w, a_lh - a_rh)


class HandPairCache:
    """Per-model-update cache of :func:`hand_pair_state` for one task."""

    def __init__(self, right: str, left: str) -> None:
        self.right, self.left = right, left
        self._stamp = -1
        self._state: HandPairState | None = None

    def __call__(self, robot: RobotModel) -> HandPairState:
        if self._stamp != robot.update_count or self._state is None:
            self._state = hand_pair_state(robot, self.right, self.left)
            self._stamp = robot.update_count
        return self._state


def orientation_rows(s: HandPairState) -> tuple[np.ndarray, np.ndarray]:
    """J_ori (2, nv) and its drift J̇_ori v (2,): rows ``(z_v·ṙ)/ℓ`` and ``-(x_v·ṙ)/ℓ``.

    Drift: d/dt of ``(z·w)/ℓ`` at zero generalized acceleration is
    ``(ż·w + z·α)/ℓ - (z·w) ℓ̇/ℓ²`` with ``ℓ̇ = u·w``, ``u̇ = (w - u (u·w))/ℓ``,
    ``ż = (I - z zᵀ) d/dt(e_z - u_z u) / |e_z - u_z u|`` and ``ẋ = u̇ × z + u × ż``.
    """
    D = s.J_lh - s.J_rh
    ell = s.length
    J = np.vstack([s.z @ D, -(s.x @ D)]) / ell
    u, w = s.u, s.w
    ell_dot = float(u @ w)
    u_dot = (w - u * ell_dot) / ell
    z_tilde = _EZ - u[2] * u
    norm = math.sqrt(z_tilde @ z_tilde)
    z_tilde_dot = -u_dot[2] * u - u[2] * u_dot
    z_dot = (z_tilde_dot - s.z * float(s.z @ z_tilde_dot)) / norm
    x_dot = cross(u_dot, s.z) + cross(u, z_dot)
    zw, xw = float(s.z @ w), float(s.x @ w)
    drift = np.array([
        (float(z_dot @ w) + float(s.z @ s.alpha)) / ell - zw * ell_dot / ell**2,
        -((float(x_dot @ w) + float(s.x @ s.alpha)) / ell - xw * ell_dot / ell**2),
    ])
    return J, drift


def tension_row(s: HandPairState) -> tuple[np.ndarray, np.ndarray]:
    """J_tension = uᵀ (J_rh - J_lh) (1, nv) and its drift ``-(|w|² - (u·w)²)/ℓ - u·α`` (1,)."""
    J = (s.u @ (s.J_rh - s.J_lh)).reshape(1, -1)
    along = float(s.u @ s.w)
    drift = -(float(s.w @ s.w) - along * along) / s.length - float(s.u @ s.alpha)
    return J, np.array([drift])


def measured_tension(p_rh: np.ndarray, p_lh: np.ndarray, f_rh: np.ndarray, f_lh: np.ndarray) -> float:
    """Squeeze force between the hands from their measured contact forces (world axes, forces
    the environment exerts on each hand, e.g. ``MujocoPlant.contact_wrenches(...)[:, :3]``):
    ``t = ½ uᵀ (f_lh - f_rh)``, positive when the hands squeeze an object between them (the
    sign convention of the internal tensions in :mod:`wbosc.controller.internal_forces`)."""
    r = np.asarray(p_lh, dtype=float) - np.asarray(p_rh, dtype=float)
    u = r / np.linalg.norm(r)
    return 0.5 * float(u @ (np.asarray(f_lh, dtype=float) - np.asarray(f_rh, dtype=float)))
