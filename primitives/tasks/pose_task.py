"""Full 6D pose of a frame: position rows then orientation rows.

Its goal vector is the position then roll, pitch, yaw; a goal sample's rates are fed forward
(the orientation's as world angular rates), and a ramp moves the position along a line and turns
the orientation along SO(3)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from wbosc.controller.robot_model import RobotModel
from wbosc.controller.rotations import rotation_error
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.orientation_task import rotation_displacement, rotation_from_rpy, rpy_goal_sample
from wbosc.primitives.tasks.position_task import FRAME_SCHEMA
from wbosc.primitives.trajectories import Ramp, RotationRamp, Stacked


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

    # goal vector: position then roll, pitch, yaw (module docstring)
    def goal_vector(self) -> np.ndarray:
        return np.concatenate([self.goal_position, pin.rpy.matrixToRpy(self.goal_rotation)])

    def current_value(self, robot: RobotModel) -> np.ndarray:
        placement = robot.frame_placement(self.frame)
        return np.concatenate([placement.translation, pin.rpy.matrixToRpy(placement.rotation)])

    def set_goal_vector(self, value: np.ndarray, velocity: np.ndarray | None = None,
                        acceleration: np.ndarray | None = None) -> None:
        """Position and roll, pitch, yaw with their rates: the goal and the feedforward (Eq 41)."""
        value = np.asarray(value, dtype=float)
        self.goal_position = value[:3].copy()
        self.goal_rotation, angular_velocity, angular_acceleration = rpy_goal_sample(
            value[3:6], None if velocity is None else velocity[3:6],
            None if acceleration is None else acceleration[3:6])
        self.goal_set = True
        if velocity is None:
            self.set_feedforward(None, None)
            return
        linear_acceleration = np.zeros(3) if acceleration is None else acceleration[:3]
        self.set_feedforward(np.concatenate([velocity[:3], angular_velocity]),
                             np.concatenate([linear_acceleration, angular_acceleration]))

    def goal_ramp(self, start: np.ndarray, end: np.ndarray, duration: float,
                  start_velocity: np.ndarray | None = None,
                  start_acceleration: np.ndarray | None = None) -> Stacked:
        def part(rates: np.ndarray | None, cut: slice) -> np.ndarray | None:
            return None if rates is None else np.asarray(rates, float)[cut]

        position, rotation = slice(0, 3), slice(3, 6)
        return Stacked((Ramp(start[position], end[position], duration, part(start_velocity, position),
                             part(start_acceleration, position)),
                        RotationRamp(start[rotation], end[rotation], duration, part(start_velocity, rotation),
                                     part(start_acceleration, rotation))))

    def goal_displacement(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        return np.concatenate([super().goal_displacement(start[:3], end[:3]), rotation_displacement(start[3:6],
                                                                                                    end[3:6])])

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
