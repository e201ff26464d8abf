"""Gaze task (Table 1: coordinates "head orientation"): point a head-fixed axis at a target point.

Coordinates are the two rotations about axes perpendicular to the gaze axis ``u``: the error is
the rotation vector that turns ``u`` onto the direction to the target, projected on an
orthonormal pair ``P = [p1 p2]`` normal to ``u``, and the Jacobian is ``Pᵀ J_ω``, so ``J v`` is
the part of the head's angular velocity that turns ``u`` (``Pᵀ (u × u̇)``). ``P`` is a function
of ``u`` and turns with it (``u̇ = ω × u``): the drift is ``J̇ v = Ṗᵀ ω + Pᵀ α``.

The target is assumed static over one tick and the head's translation is not part of the
coordinate (as in the seed), so a head that translates relative to a near target sees its error
change without a matching ``J v``; the PD closes it. (Adding the line-of-sight term
``[d]_× J_o / r`` to the rows was tried: the lowest-priority gaze then moves the whole body to
translate the head, and the benchmark's swaying robot fell after 4 s.) A moving target enters
through its goal velocity.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wbosc.controller.kernel_cache import njit
from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.bound_arrays import InPlaceArray
from wbosc.primitives.policies import pd_motion_into
from wbosc.primitives.row_kinds import GAZE
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.position_task import FRAME_SCHEMA


@njit(cache=True)
def _cross(a: tuple[float, float, float], b: tuple[float, float, float]) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True)
def _dot(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def _axpy(alpha: float, x: tuple[float, float, float], y: tuple[float, float, float]) -> tuple[float, float, float]:
    """alpha x + y."""
    return (alpha * x[0] + y[0], alpha * x[1] + y[1], alpha * x[2] + y[2])


@njit(cache=True)
def _scale(alpha: float, x: tuple[float, float, float]) -> tuple[float, float, float]:
    return (alpha * x[0], alpha * x[1], alpha * x[2])


@njit(cache=True)
def _helper_axis(u: tuple[float, float, float]) -> tuple[float, float, float]:
    """A world axis far from u, from which the normal pair is built (piecewise constant)."""
    return (0.0, 0.0, 1.0) if abs(u[2]) < 0.9 else (1.0, 0.0, 0.0)


@njit(cache=True)
def _normal_pair_columns(u: tuple[float, float, float]
                         ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """``p1 = (u × h) / |u × h|``, ``p2 = u × p1`` with the helper axis h."""
    c = _cross(u, _helper_axis(u))
    p1 = _scale(1.0 / math.sqrt(_dot(c, c)), c)
    return p1, _cross(u, p1)


def normal_pair(u: np.ndarray) -> np.ndarray:
    """3x2 orthonormal basis ``[p1 p2]`` of the plane normal to unit vector u (``_normal_pair_columns``)."""
    p1, p2 = _normal_pair_columns(tuple(u.tolist()))
    return np.array([[p1[0], p2[0]], [p1[1], p2[1]], [p1[2], p2[2]]])


@njit(cache=True)
def _normal_pair_rate(u: tuple[float, float, float], u_dot: tuple[float, float, float],
                      p1: tuple[float, float, float]) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """d/dt of the columns of ``normal_pair(u)`` for a rate u̇."""
    c = _cross(u, _helper_axis(u))
    c_dot = _cross(u_dot, _helper_axis(u))
    p1_dot = _scale(1.0 / math.sqrt(_dot(c, c)), _axpy(-_dot(p1, c_dot), p1, c_dot))  # (I - p1 p1ᵀ) ċ / |c|
    return p1_dot, _axpy(1.0, _cross(u_dot, p1), _cross(u, p1_dot))


@njit(cache=True)
def gaze_rows_into(rotation: np.ndarray, origin: np.ndarray, axis: np.ndarray, goal: np.ndarray, jacobian: np.ndarray,
                   drift: np.ndarray, v: np.ndarray, error: np.ndarray, rows: np.ndarray,
                   drift_rows: np.ndarray) -> None:
    """Error, Jacobian ``Pᵀ J_ω`` and drift ``Ṗᵀ ω + Pᵀ α`` of the gaze (module docstring), from the
    frame's rotation, origin, 6-row Jacobian and drift, written into ``error``, ``rows`` and
    ``drift_rows``."""
    u = (rotation[0, 0] * axis[0] + rotation[0, 1] * axis[1] + rotation[0, 2] * axis[2],
         rotation[1, 0] * axis[0] + rotation[1, 1] * axis[1] + rotation[1, 2] * axis[2],
         rotation[2, 0] * axis[0] + rotation[2, 1] * axis[1] + rotation[2, 2] * axis[2])
    p1, p2 = _normal_pair_columns(u)
    error[0] = error[1] = 0.0
    to_target = (goal[0] - origin[0], goal[1] - origin[1], goal[2] - origin[2])
    if math.sqrt(_dot(to_target, to_target)) >= 1e-6:
        turn = _cross(u, to_target)
        s = math.sqrt(_dot(turn, turn))
        if s >= 1e-12:
            scale = math.atan2(s, (u[0] * goal[0] + u[1] * goal[1] + u[2] * goal[2])
                               - (u[0] * origin[0] + u[1] * origin[1] + u[2] * origin[2])) / s
            turn = _scale(scale, turn)
            error[0] = _dot(p1, turn)
            error[1] = _dot(p2, turn)
    nv = jacobian.shape[1]
    omega = [0.0, 0.0, 0.0]
    for j in range(nv):
        wx, wy, wz = jacobian[3, j], jacobian[4, j], jacobian[5, j]
        rows[0, j] = p1[0] * wx + p1[1] * wy + p1[2] * wz
        rows[1, j] = p2[0] * wx + p2[1] * wy + p2[2] * wz
        omega[0] += wx * v[j]
        omega[1] += wy * v[j]
        omega[2] += wz * v[j]
    w = (omega[0], omega[1], omega[2])
    p1_dot, p2_dot = _normal_pair_rate(u, _cross(w, u), p1)
    alpha = (drift[3], drift[4], drift[5])
    drift_rows[0] = _dot(p1, alpha) + _dot(p1_dot, w)
    drift_rows[1] = _dot(p2, alpha) + _dot(p2_dot, w)


@njit(cache=True)
def gaze_rows(rotation: np.ndarray, origin: np.ndarray, axis: np.ndarray, goal: np.ndarray, jacobian: np.ndarray,
              drift: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``gaze_rows_into`` returning new arrays: error, Jacobian and drift."""
    error, rows, drift_rows = np.empty(2), np.empty((2, jacobian.shape[1])), np.empty(2)
    gaze_rows_into(rotation, origin, axis, goal, jacobian, drift, v, error, rows, drift_rows)
    return error, rows, drift_rows


@njit(cache=True)
def gaze_task_rows(rotation: np.ndarray, origin: np.ndarray, axis: np.ndarray, goal: np.ndarray,
                   frame_jacobian: np.ndarray, frame_drift: np.ndarray, v: np.ndarray, kp: np.ndarray, kd: np.ndarray,
                   goal_velocity: np.ndarray, goal_acceleration: np.ndarray, max_velocity: float, jacobian: np.ndarray,
                   drift: np.ndarray, reference: np.ndarray, error: np.ndarray, velocity_error: np.ndarray) -> None:
    """A gaze task's evaluation in one call: ``gaze_rows_into`` and ``pd_motion_into``."""
    gaze_rows_into(rotation, origin, axis, goal, frame_jacobian, frame_drift, v, error, jacobian, drift)
    pd_motion_into(kp, kd, error, jacobian, v, goal_velocity, goal_acceleration, max_velocity, velocity_error,
                   reference)


class GazeTask(Task):
    TYPE = "gaze"
    CONFIG_SCHEMA = {
        "properties": {
            "frame": {**FRAME_SCHEMA, "default": "head"},
            "axis": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3,
                     "description": "Gaze axis in the frame; default: the robot description's gaze_axis"},
            "goal": {"description": "Point to look at, world frame: [x, y, z]",
                     "type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
        },
        "required": [],
    }
    DEFAULT_KP = 100.0
    GOAL_SIZE = 3  # the point looked at
    GOAL_IS_POINT = True
    ROW_KIND = GAZE
    goal = InPlaceArray()

    def __init__(self, name: str, frame: str, axis: np.ndarray, **gains: Any) -> None:
        super().__init__(name, 2, **gains)
        self.frame = frame
        axis = np.asarray(axis, dtype=float).reshape(3)
        self.axis = axis / np.linalg.norm(axis)
        self.goal = np.zeros(3)
        self._rows_key: tuple[int, bytes] | None = None
        self._rows_cache: tuple[np.ndarray, np.ndarray, np.ndarray] = (np.zeros(2), np.zeros((2, 0)), np.zeros(2))

    def set_goal(self, target: np.ndarray) -> None:
        self.goal = np.asarray(target, dtype=float).reshape(3).copy()
        self.goal_set = True

    def table_entry(self, robot: RobotModel) -> tuple[int, np.ndarray, np.ndarray]:
        """The head frame's slot, no row indices, the gaze axis (``task_table``)."""
        return robot.frame_slot(self.frame), np.zeros(0, dtype=np.int64), self.axis

    def hold(self, robot: RobotModel) -> None:
        placement = robot.frame_placement(self.frame)
        self.goal = placement.translation + placement.rotation @ self.axis
        self.goal_set = True

    def current(self, robot: RobotModel) -> np.ndarray:
        placement = robot.frame_placement(self.frame)
        return placement.translation + placement.rotation @ self.axis

    def compared_value(self, robot: RobotModel) -> np.ndarray:
        """The point on the gaze axis at the goal's distance: the goal itself once the gaze is on it."""
        placement = robot.frame_placement(self.frame)
        distance = float(np.linalg.norm(self.goal - placement.translation))
        return placement.translation + distance * (placement.rotation @ self.axis)

    def _rows(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Error, Jacobian and drift (``gaze_rows``), computed once per model update and goal."""
        key = (robot.update_count, self.goal.tobytes())
        if key != self._rows_key:
            placement = robot.frame_placement(self.frame)
            self._rows_cache = gaze_rows(placement.rotation, placement.translation, self.axis, self.goal,
                                         robot.frame_jacobian(self.frame), robot.frame_drift(self.frame), robot.v)
            self._rows_key = key
        return self._rows_cache

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        return self._rows(robot)[0]

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        """``Pᵀ J_ω`` and its drift ``Ṗᵀ ω + Pᵀ α`` (α: the frame's angular drift)."""
        _, jacobian, drift = self._rows(robot)
        return jacobian, drift

    def write_rows(self, robot: RobotModel, jacobian: np.ndarray, drift: np.ndarray, reference: np.ndarray,
                   error: np.ndarray, velocity_error: np.ndarray) -> None:
        """``compute_jacobian``, ``compute_error`` and the PD policy in one compiled call."""
        origin, rotation, frame_jacobian, frame_drift = robot.tracked_frame(self.frame)
        policy = self.policy
        gaze_task_rows(rotation, origin, self.axis, self.goal, frame_jacobian, frame_drift, robot.v, policy.kp,
                       policy.kd, self.goal_velocity, self.goal_acceleration, policy.velocity_cap, jacobian, drift,
                       reference, error, velocity_error)

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> GazeTask:
        frame = config.get("frame", "head")
        robot.frame_id(frame)
        axis = config.get("axis", robot.robot.gaze_axis)
        return cls(name, frame=frame, axis=axis, **cls.gains_from_config(config))
