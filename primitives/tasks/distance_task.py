"""Shared kinematics of the repulsion-field tasks (seed Sec. 3.3, Table 1 "Self Collisions:
distances, repulsion field", Fig. 9, 13): points on robot bodies and the distance between two
spheres.

Not a task type itself: :mod:`obstacle_task` and :mod:`self_collision_task` build on it.

A body is approximated by a sphere (radius ``r``) centred at a point fixed in a robot frame,
``p = o + R c`` (frame origin ``o``, rotation ``R``, offset ``c``). Its kinematics, world axes:

    ṗ = (J_v - [R c]_× J_ω) v,   J̇_p v = a_o + α × R c + ω × (ω × R c)

with ``a_o, α`` the frame's drift (classical acceleration at zero joint acceleration). Between
sphere a and sphere (or obstacle) b, with ``δ = p_a - p_b``, ``ρ = |δ|``, ``n = δ / ρ``:

    d = ρ - r_a - r_b,   ḋ = nᵀ δ̇,   J_d = nᵀ (J_a - J_b),
    d̈ = nᵀ δ̈ + (|δ̇|² - (nᵀ δ̇)²) / ρ   ⇒   J̇_d v = nᵀ (J̇_a v - J̇_b v) + |δ̇_⊥|² / ρ.

A distance task is one coordinate (Eq 31-32), active (one row) only while ``d`` is inside the
influence distance; its reference is the one-sided :class:`~wbosc.primitives.policies.RepulsionPolicy`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from wbosc.controller.robot_model import RobotModel
from wbosc.controller.rotations import cross, skew
from wbosc.controller.task_level import TaskLevel
from wbosc.primitives.policies import RepulsionPolicy
from wbosc.primitives.task import Task

OFFSET_SCHEMA = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3,
                 "description": "Sphere centre in the frame (m), default the frame origin"}
RADIUS_SCHEMA = {"type": "number", "minimum": 0, "description": "Sphere radius (m)"}
DISTANCE_SCHEMA = {
    "safety_distance": {"type": "number", "minimum": 0, "default": 0.05,
                        "description": "Surface distance the repulsion field enforces (m)"},
    "influence_distance": {"type": "number", "exclusiveMinimum": 0, "default": 0.15,
                           "description": "Surface distance below which the task is active (m); > safety_distance"},
}


@dataclass(frozen=True)
class RobotSphere:
    """A sphere fixed to a robot frame: ``frame``, centre ``offset`` in it, ``radius``."""

    frame: str
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0

    @classmethod
    def from_config(cls, config: dict[str, Any], robot: RobotModel) -> RobotSphere:
        robot.frame_id(config["frame"])
        offset = np.asarray(config.get("offset", (0.0, 0.0, 0.0)), dtype=float).reshape(3)
        radius = float(config.get("radius", 0.0))
        if radius < 0 or not np.all(np.isfinite(offset)):
            raise ValueError(f"sphere on '{config['frame']}': radius must be >= 0 and offset finite")
        return cls(config["frame"], tuple(offset), radius)


def point_kinematics(robot: RobotModel, sphere: RobotSphere) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Centre ``p`` (3,), Jacobian ``J_p`` (3, nv), drift ``J̇_p v`` (3,) and velocity ``ṗ`` (3,)."""
    placement = robot.frame_placement(sphere.frame)
    J = robot.frame_jacobian(sphere.frame)
    drift = robot.frame_drift(sphere.frame)
    if sphere.offset == (0.0, 0.0, 0.0):
        p = placement.translation.copy()
        Jp = J[:3].copy()
        return p, Jp, drift[:3].copy(), Jp @ robot.v
    r = placement.rotation @ np.asarray(sphere.offset)
    p = placement.translation + r
    Jw = J[3:]
    Jp = J[:3] - skew(r) @ Jw  # (ω × r) = -[r]_× ω
    omega = Jw @ robot.v
    a = drift[:3] + cross(drift[3:], r) + cross(omega, cross(omega, r))
    return p, Jp, a, Jp @ robot.v


@dataclass
class DistanceState:
    """Distance coordinate of one sphere pair at the current state."""

    distance: float
    rate: float  # ḋ, including the obstacle's own velocity
    normal: np.ndarray  # n, from b to a
    jacobian: np.ndarray  # (1, nv)
    drift: np.ndarray  # (1,)


def sphere_distance(pa: np.ndarray, Ja: np.ndarray, aa: np.ndarray, va: np.ndarray, ra: float,
                    pb: np.ndarray, Jb: np.ndarray | None, ab: np.ndarray, vb: np.ndarray, rb: float) -> DistanceState:
    """Distance kinematics of the module docstring; ``Jb`` None for a body outside the robot."""
    delta = pa - pb
    rho = math.sqrt(delta @ delta)
    if rho < 1e-9:  # coincident centres: any direction; pick world x
        normal = np.array([1.0, 0.0, 0.0])
        rho = 1e-9
    else:
        normal = delta / rho
    J = normal @ Ja if Jb is None else normal @ (Ja - Jb)
    delta_dot = va - vb
    along = float(normal @ delta_dot)
    curvature = (float(delta_dot @ delta_dot) - along * along) / rho
    drift = float(normal @ (aa - ab)) + curvature
    return DistanceState(rho - ra - rb, along, normal, J.reshape(1, -1), np.array([drift]))


class DistanceTask(Task):
    """Base of the one-row repulsion tasks: subclasses implement :meth:`distance_state`."""

    policy: RepulsionPolicy  # type: ignore[assignment]  # a repulsion's gains where other tasks have a PD policy

    HAS_GOAL = False  # a constraint: no goal to set
    ROWS_VARY = True  # one row inside the influence distance, none outside
    ONE_SIDED = True  # a repulsion bound: enforced only when the reference would violate it
    DEFAULT_KP = 400.0

    def __init__(self, name: str, safety_distance: float = 0.05, influence_distance: float = 0.15,
                 kp: float | None = None, kd: float | None = None, max_velocity: float | None = None) -> None:
        for key, value in (("kp", kp), ("kd", kd)):
            if value is not None and np.size(value) != 1:
                raise ValueError(f"{key}: a distance task has one coordinate, got {value!r}")
        super().__init__(name, 0, kp, kd, max_velocity)
        self.policy = RepulsionPolicy(self.DEFAULT_KP if kp is None else kp, kd,
                                      safety_distance, influence_distance)
        self.safety_distance = float(safety_distance)
        self.influence_distance = float(influence_distance)
        self.goal = np.array([self.safety_distance])
        self.distance = math.inf
        self.rate = 0.0

    def distance_state(self, robot: RobotModel) -> DistanceState:
        raise NotImplementedError

    @property
    def active(self) -> bool:
        """True when the last evaluation produced a row (inside the influence distance)."""
        return self.dim == 1

    def evaluate(self, robot: RobotModel) -> TaskLevel:
        """One one-sided row (d̈ >= a_ref) while ``d < influence_distance``, none otherwise. The
        engine enforces the row only when the motion of the other levels would violate it, so
        moving away from the obstacle is never held back."""
        state = self.distance_state(robot)
        self.distance, self.rate = state.distance, state.rate
        if state.distance >= self.influence_distance:
            self.dim = 0
            self.error = np.zeros(0)
            self.velocity_error = np.zeros(0)
            self.reference = np.zeros(0)
            return TaskLevel(np.zeros((0, robot.nv)), np.zeros(0), np.zeros(0), name=self.name)
        self.dim = 1
        self.error = np.array([max(self.safety_distance - state.distance, 0.0)])
        self.velocity_error = np.array([state.rate])
        self.reference = np.array([self.policy.reference(state.distance, state.rate)])
        return TaskLevel(state.jacobian, state.drift, self.reference, name=self.name, one_sided=self.ONE_SIDED)

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        """Penetration of the safety distance, ``max(d_s - d, 0)``, as a (1,) array."""
        return np.array([max(self.safety_distance - self.distance_state(robot).distance, 0.0)])

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        """Row of the distance coordinate (always computed here, whether active or not)."""
        state = self.distance_state(robot)
        return state.jacobian, state.drift

    def current(self, robot: RobotModel) -> np.ndarray:
        return np.array([self.distance_state(robot).distance])

    def hold(self, robot: RobotModel) -> None:
        """The goal is the safety distance, not a state to hold: nothing to do."""

    def set_feedforward(self, velocity: np.ndarray | None = None, acceleration: np.ndarray | None = None) -> None:
        """No goal trajectory: the repulsion field has a fixed target."""

    @staticmethod
    def distance_config(config: dict[str, Any]) -> dict[str, Any]:
        return {
            "safety_distance": float(config.get("safety_distance", 0.05)),
            "influence_distance": float(config.get("influence_distance", 0.15)),
            "kp": config.get("kp"),
            "kd": config.get("kd"),
        }
