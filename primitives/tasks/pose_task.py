"""Full 6D pose of a frame: position rows then orientation rows."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.orientation_task import rotation_from_rpy
from wbosc.primitives.tasks.position_task import FRAME_SCHEMA


class PoseTask(Task):
    TYPE = "pose"
    CONFIG_SCHEMA = {
        "properties": {
            "frame": FRAME_SCHEMA,
            "goal": {"description": "Pose goal, world frame: {position: [x, y, z], rpy: [r, p, y]} (rpy optional: "
                                    "the orientation goal is kept)",
                     "type": "object", "required": ["position"], "additionalProperties": False,
                     "properties": {
                         "position": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
                         "rpy": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
                     }},
        },
        "required": ["frame"],
    }
    DEFAULT_KP = 100.0

    def __init__(self, name: str, frame: str, **gains: Any) -> None:
        super().__init__(name, 6, **gains)
        self.frame = frame
        self.goal_position = np.zeros(3)
        self.goal_rotation = np.eye(3)

    def set_goal(self, position: np.ndarray, rotation: np.ndarray | None = None) -> None:
        self.goal_position = np.asarray(position, dtype=float).reshape(3).copy()
        if rotation is not None:
            rotation = np.asarray(rotation, dtype=float)
            self.goal_rotation = rotation_from_rpy(rotation) if rotation.shape == (3,) else rotation.reshape(3, 3).copy()

    def current(self, robot: RobotModel) -> np.ndarray:
        return robot.frame_placement(self.frame).translation.copy()

    def hold(self, robot: RobotModel) -> None:
        placement = robot.frame_placement(self.frame)
        self.goal_position = placement.translation.copy()
        self.goal_rotation = placement.rotation.copy()

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        placement = robot.frame_placement(self.frame)
        return np.concatenate(
            [self.goal_position - placement.translation, pin.log3(self.goal_rotation @ placement.rotation.T)]
        )

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        return robot.frame_jacobian(self.frame), robot.frame_drift(self.frame)

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> "PoseTask":
        robot.frame_id(config["frame"])
        return cls(name, frame=config["frame"], **cls.gains_from_config(config))
