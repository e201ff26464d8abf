"""Gaze task (Table 1): point a head-fixed axis at a target point.

Coordinates are the two rotations about axes perpendicular to the gaze axis ``u``: the error is
the rotation vector that turns ``u`` onto the direction to the target, projected on an orthonormal
pair ``P = [p1 p2]`` normal to ``u``, and the Jacobian is ``Pᵀ J_ω``. The target is assumed static
over one tick; a moving target enters through its goal velocity.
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


def _normal_pair(u: np.ndarray) -> np.ndarray:
    """3x2 orthonormal basis of the plane normal to unit vector u (small-vector math in floats)."""
    ux, uy, uz = u.tolist()
    helper = (0.0, 0.0, 1.0) if abs(uz) < 0.9 else (1.0, 0.0, 0.0)
    p1 = _cross((ux, uy, uz), helper)
    norm = math.sqrt(p1[0] ** 2 + p1[1] ** 2 + p1[2] ** 2)
    p1 = (p1[0] / norm, p1[1] / norm, p1[2] / norm)
    p2 = _cross((ux, uy, uz), p1)
    return np.array([[p1[0], p2[0]], [p1[1], p2[1]], [p1[2], p2[2]]])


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
            self._cache = (placement.translation, u, _normal_pair(u))
            self._cache_stamp = robot.update_count
        return self._cache

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        origin, u, basis = self._gaze_axes(robot)
        dx, dy, dz = (self.goal - origin).tolist()
        distance = math.sqrt(dx * dx + dy * dy + dz * dz)
        if distance < 1e-6:
            return np.zeros(2)
        d = (dx / distance, dy / distance, dz / distance)
        ux, uy, uz = u.tolist()
        ax, ay, az = _cross((ux, uy, uz), d)
        s = math.sqrt(ax * ax + ay * ay + az * az)
        if s < 1e-12:
            return np.zeros(2)
        scale = math.atan2(s, ux * d[0] + uy * d[1] + uz * d[2]) / s
        return basis.T @ np.array([ax * scale, ay * scale, az * scale])

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        _, _, basis = self._gaze_axes(robot)
        return basis.T @ robot.frame_jacobian(self.frame)[3:], basis.T @ robot.frame_drift(self.frame)[3:]

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> "GazeTask":
        frame = config.get("frame", "head")
        robot.frame_id(frame)
        axis = config.get("axis", robot.robot.gaze_axis)
        return cls(name, frame=frame, axis=axis, **cls.gains_from_config(config))
