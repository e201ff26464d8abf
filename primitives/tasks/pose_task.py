"""Full 6D pose of a frame: position rows then orientation rows."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from wbosc.controller.robot_model import RobotModel
from wbosc.controller.rotations import nearest_turn, rotation_error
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
    GOAL_SIZE = 6  # position, then roll, pitch, yaw
    GOAL_COMPONENTS = ("x", "y", "z", "roll", "pitch", "yaw")
    GOAL_IS_POINT = True  # its position part is dragged; the orientation is kept

    def __init__(self, name: str, frame: str, **gains: Any) -> None:
        super().__init__(name, 6, **gains)
        self.frame = frame
        self.goal_position = np.zeros(3)
        self.goal_rotation = np.eye(3)

    def set_goal(self, position: np.ndarray, rotation: np.ndarray | None = None) -> None:
        self.goal_position = np.asarray(position, dtype=float).reshape(3).copy()
        if rotation is not None:
            rotation = np.asarray(rotation, dtype=float)
            self.goal_rotation = (rotation_from_rpy(rotation) if rotation.shape == (3,)
                                  else rotation.reshape(3, 3).copy())
        self.goal_set = True

    def current(self, robot: RobotModel) -> np.ndarray:
        return robot.frame_placement(self.frame).translation.copy()

    def hold(self, robot: RobotModel) -> None:
        placement = robot.frame_placement(self.frame)
        self.goal_position = placement.translation.copy()
        self.goal_rotation = placement.rotation.copy()
        self.goal_set = True

    # goal vector: position then roll, pitch, yaw; rates are not fed forward
    def goal_vector(self) -> np.ndarray:
        return np.concatenate([self.goal_position, pin.rpy.matrixToRpy(self.goal_rotation)])

    def current_value(self, robot: RobotModel) -> np.ndarray:
        placement = robot.frame_placement(self.frame)
        return np.concatenate([placement.translation, pin.rpy.matrixToRpy(placement.rotation)])

    def set_goal_vector(self, value: np.ndarray, velocity: np.ndarray | None = None,
                        acceleration: np.ndarray | None = None) -> None:
        self.set_goal(value[:3], value[3:6])

    def nearest_goal_vector(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        start = np.asarray(start, dtype=float)
        return np.concatenate([start[:3], nearest_turn(start[3:], np.asarray(end, float)[3:])])

    def goal_from_value(self, value: Any, robot: RobotModel) -> np.ndarray:
        """``{position, rpy?}`` or a 6-vector; a position alone (a dict without ``rpy``, or a
        3-vector from an operator) keeps the present orientation goal."""
        if isinstance(value, dict):
            rpy = value.get("rpy", self.goal_vector()[3:])
            return np.concatenate([np.asarray(value["position"], float), np.asarray(rpy, float)])
        vector = super().goal_from_value(value, robot)
        return np.concatenate([vector, self.goal_vector()[3:]]) if vector.shape == (3,) else vector

    def goal_from_placement(self, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        return np.concatenate([position, pin.rpy.matrixToRpy(rotation)])

    def point_goal(self) -> np.ndarray | None:
        return self.goal_position

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        placement = robot.frame_placement(self.frame)
        return np.concatenate(
            [self.goal_position - placement.translation, rotation_error(self.goal_rotation, placement.rotation)]
        )

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        return robot.frame_jacobian(self.frame), robot.frame_drift(self.frame)

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> PoseTask:
        robot.frame_id(config["frame"])
        return cls(name, frame=config["frame"], **cls.gains_from_config(config))
