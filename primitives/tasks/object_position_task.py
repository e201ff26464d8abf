"""Augmented object position (seed Sec. 4.3, Eq 60-61): the midpoint of two hand points.

``x = ½ (p_rh + p_lh)``, ``J = ½ (J_rh + J_lh)`` (linear rows), ``J̇ v = ½ (J̇_rh v + J̇_lh v)``;
PD policy (the seed's "Proportional-derivative").
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.hand_pair import hand_frames
from wbosc.primitives.tasks.position_task import FRAME_SCHEMA

HAND_SCHEMA = {
    "right": {**FRAME_SCHEMA, "default": "right_hand", "description": "Right hand contact point frame"},
    "left": {**FRAME_SCHEMA, "default": "left_hand", "description": "Left hand contact point frame"},
}


class ObjectPositionTask(Task):
    TYPE = "object_position"
    CONFIG_SCHEMA = {
        "properties": {**HAND_SCHEMA, "goal": {"description": "Object (hands' midpoint) position goal, world frame"}},
        "required": [],
    }
    DEFAULT_KP = 100.0
    GOAL_SIZE = 3
    GOAL_IS_POINT = True

    def __init__(self, name: str, right: str = "right_hand", left: str = "left_hand", **gains: Any) -> None:
        super().__init__(name, 3, **gains)
        self.right, self.left = right, left
        self.goal = np.zeros(3)

    def set_goal(self, position: np.ndarray) -> None:
        self.goal = np.asarray(position, dtype=float).reshape(3).copy()
        self.goal_set = True

    def current(self, robot: RobotModel) -> np.ndarray:
        return 0.5 * (robot.frame_placement(self.right).translation + robot.frame_placement(self.left).translation)

    def hold(self, robot: RobotModel) -> None:
        self.goal = self.current(robot)
        self.goal_set = True

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        return self.goal - self.current(robot)

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        J = 0.5 * (robot.frame_jacobian(self.right)[:3] + robot.frame_jacobian(self.left)[:3])  # Eq 61
        drift = 0.5 * (robot.frame_drift(self.right)[:3] + robot.frame_drift(self.left)[:3])
        return J, drift

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> ObjectPositionTask:
        right, left = hand_frames(config, robot)
        return cls(name, right=right, left=left, **cls.gains_from_config(config))
