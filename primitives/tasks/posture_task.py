"""Joint posture task: all joints (the residual posture of Eq 35) or a named subset."""

from __future__ import annotations

from typing import Any

import numpy as np

from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.task import Task


class PostureTask(Task):
    TYPE = "posture"
    CONFIG_SCHEMA = {
        "properties": {
            "joints": {"type": "array", "items": {"type": "string"}, "uniqueItems": True,
                       "description": "Controlled joints; default all actuated joints"},
            "goal": {"description": "'home' or {joint name: angle (rad)}, unlisted joints keep their goal",
                     "anyOf": [{"enum": ["home"]},
                               {"type": "object", "minProperties": 1, "additionalProperties": {"type": "number"}}],
                     "x-wbosc-goal-forms": ["ramp", "sinusoid"]},
        },
        "required": [],
    }
    DEFAULT_KP = 50.0

    def __init__(self, name: str, robot: RobotModel, joints: list[str] | None = None, **gains: Any) -> None:
        self.joints = list(joints) if joints else list(robot.joint_names)
        self.indices = np.array([robot.joint_index(j) for j in self.joints], dtype=int)
        super().__init__(name, len(self.indices), **gains)
        self.covers_all_joints = len(self.indices) == robot.n_actuated
        self.goal = robot.home_joint_positions()[self.indices]
        self.goal_set = True  # the default goal is the home posture
        self._jacobian = np.zeros((len(self.indices), robot.nv))
        self._jacobian[np.arange(len(self.indices)), 6 + self.indices] = 1.0
        self._drift = np.zeros(len(self.indices))

    def set_goal(self, angles: np.ndarray | dict[str, float]) -> None:
        """Goal as a vector over ``joints`` or a mapping joint -> angle (others unchanged)."""
        if isinstance(angles, dict):
            for joint, value in angles.items():
                self.goal[self.joints.index(joint)] = float(value)
        else:
            self.goal = np.asarray(angles, dtype=float).reshape(self.dim).copy()
        self.goal_set = True

    def current(self, robot: RobotModel) -> np.ndarray:
        return robot.joint_positions[self.indices].copy()

    def hold(self, robot: RobotModel) -> None:
        self.goal = self.current(robot)
        self.goal_set = True

    @property
    def goal_size(self) -> int:
        """One angle per controlled joint."""
        return self.dim

    def goal_from_value(self, value: Any, robot: RobotModel) -> np.ndarray:
        """``'home'``, ``{joint: angle}`` (other joints keep their goal) or one angle per joint."""
        if isinstance(value, str) and value == "home":
            return robot.home_joint_positions()[self.indices]
        if isinstance(value, dict):
            vector = self.goal_vector()
            for joint, angle in value.items():
                vector[self.joints.index(joint)] = float(angle)
            return vector
        return super().goal_from_value(value, robot)

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        return self.goal - robot.joint_positions[self.indices]

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        return self._jacobian, self._drift

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> "PostureTask":
        return cls(name, robot, joints=config.get("joints"), **cls.gains_from_config(config))
