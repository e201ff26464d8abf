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

from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.position_task import FRAME_SCHEMA


def _cross(a: tuple[float, float, float], b: tuple[float, float, float]) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _axpy(alpha: float, x: tuple[float, float, float], y: tuple[float, float, float]) -> tuple[float, float, float]:
    """alpha x + y."""
    return (alpha * x[0] + y[0], alpha * x[1] + y[1], alpha * x[2] + y[2])


def _scale(alpha: float, x: tuple[float, float, float]) -> tuple[float, float, float]:
    return (alpha * x[0], alpha * x[1], alpha * x[2])


def _helper_axis(u: tuple[float, float, float]) -> tuple[float, float, float]:
    """A world axis far from u, from which the normal pair is built (piecewise constant)."""
    return (0.0, 0.0, 1.0) if abs(u[2]) < 0.9 else (1.0, 0.0, 0.0)


def normal_pair(u: np.ndarray) -> np.ndarray:
    """3x2 orthonormal basis ``[p1 p2]`` of the plane normal to unit vector u:
    ``p1 = (u × h) / |u × h|``, ``p2 = u × p1`` with the helper axis h (small-vector math in floats)."""
    ut = tuple(u.tolist())
    c = _cross(ut, _helper_axis(ut))
    p1 = _scale(1.0 / math.sqrt(_dot(c, c)), c)
    p2 = _cross(ut, p1)
    return np.array([[p1[0], p2[0]], [p1[1], p2[1]], [p1[2], p2[2]]])


def _normal_pair_rate(u: tuple[float, float, float], u_dot: tuple[float, float, float],
                      p1: tuple[float, float, float]) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """d/dt of the columns of ``normal_pair(u)`` for a rate u̇."""
    c = _cross(u, _helper_axis(u))
    c_dot = _cross(u_dot, _helper_axis(u))
    p1_dot = _scale(1.0 / math.sqrt(_dot(c, c)), _axpy(-_dot(p1, c_dot), p1, c_dot))  # (I - p1 p1ᵀ) ċ / |c|
    return p1_dot, _axpy(1.0, _cross(u_dot, p1), _cross(u, p1_dot))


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

    def __init__(self, name: str, frame: str, axis: np.ndarray, **gains: Any) -> None:
        super().__init__(name, 2, **gains)
        self.frame = frame
        axis = np.asarray(axis, dtype=float).reshape(3)
        self.axis = axis / np.linalg.norm(axis)
        self.goal = np.zeros(3)
        self._cache_stamp = -1
        self._cache: tuple[np.ndarray, np.ndarray, np.ndarray] = (np.zeros(3), self.axis, np.zeros((3, 2)))

    def set_goal(self, target: np.ndarray) -> None:
        self.goal = np.asarray(target, dtype=float).reshape(3).copy()
        self.goal_set = True

    def hold(self, robot: RobotModel) -> None:
        placement = robot.frame_placement(self.frame)
        self.goal = placement.translation + placement.rotation @ self.axis
        self.goal_set = True

    def current(self, robot: RobotModel) -> np.ndarray:
        placement = robot.frame_placement(self.frame)
        return placement.translation + placement.rotation @ self.axis

    def _gaze_axes(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Frame origin, gaze direction u and the normal pair P, computed once per model update."""
        if self._cache_stamp != robot.update_count:
            placement = robot.frame_placement(self.frame)
            u = placement.rotation @ self.axis
            self._cache = (placement.translation, u, normal_pair(u))
            self._cache_stamp = robot.update_count
        return self._cache

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        origin, u, basis = self._gaze_axes(robot)
        to_target = tuple((self.goal - origin).tolist())
        distance = math.sqrt(_dot(to_target, to_target))
        if distance < 1e-6:
            return np.zeros(2)
        axis = _cross(tuple(u.tolist()), to_target)
        s = math.sqrt(_dot(axis, axis))
        if s < 1e-12:
            return np.zeros(2)
        scale = math.atan2(s, float(u @ self.goal - u @ origin)) / s
        return basis.T @ np.array([axis[0] * scale, axis[1] * scale, axis[2] * scale])

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        """``Pᵀ J_ω`` and its drift ``Ṗᵀ ω + Pᵀ α`` (α: the frame's angular drift)."""
        _, u, basis = self._gaze_axes(robot)
        J_w = robot.frame_jacobian(self.frame)[3:]
        omega = tuple((J_w @ robot.v).tolist())
        ut = tuple(u.tolist())
        p1_dot, p2_dot = _normal_pair_rate(ut, _cross(omega, ut), tuple(basis[:, 0].tolist()))
        drift = basis.T @ robot.frame_drift(self.frame)[3:]
        drift[0] += _dot(p1_dot, omega)
        drift[1] += _dot(p2_dot, omega)
        return basis.T @ J_w, drift

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> "GazeTask":
        frame = config.get("frame", "head")
        robot.frame_id(frame)
        axis = config.get("axis", robot.robot.gaze_axis)
        return cls(name, frame=frame, axis=axis, **cls.gains_from_config(config))
