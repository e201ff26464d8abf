"""Orientation of a frame (e.g. keep the pelvis upright), error as a world rotation vector.

Its goal vector is roll, pitch, yaw; a goal sample's rates are their time derivatives, turned
into the world angular velocity and acceleration fed forward (``rpy_rates_to_angular``), and a
ramp turns about one axis along SO(3) (``RotationRamp``)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from wbosc.controller.kernel_cache import njit
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.rotations import rotation_error, rpy_goal, rpy_to_matrix
from wbosc.primitives.bound_arrays import InPlaceArray
from wbosc.primitives.policies import pd_motion_into
from wbosc.primitives.row_kinds import ORIENTATION
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.position_task import FRAME_SCHEMA
from wbosc.primitives.trajectories import RotationRamp


def rotation_from_rpy(rpy: np.ndarray) -> np.ndarray:
    return rpy_to_matrix(np.asarray(rpy, dtype=float).reshape(3))


def rpy_goal_sample(rpy: np.ndarray, rate: np.ndarray | None,
                    acceleration: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """A roll-pitch-yaw goal sample as a rotation and its world angular velocity and acceleration
    (None, None: at rest), in one compiled call when it moves (``rpy_goal``)."""
    rpy = np.asarray(rpy, dtype=float).reshape(3)
    if rate is None:
        return rpy_to_matrix(rpy), None, None
    return rpy_goal(rpy, np.asarray(rate, dtype=float).reshape(3),
                    np.zeros(3) if acceleration is None else np.asarray(acceleration, dtype=float).reshape(3))


def rotation_displacement(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Per world axis, the angle the shortest rotation from roll-pitch-yaw ``start`` to ``end``
    turns (``|θ a|``: its angular velocity components scale with these)."""
    return np.abs(rotation_error(rotation_from_rpy(end), rotation_from_rpy(start)))


@njit(cache=True)
def orientation_rows(goal: np.ndarray, rotation: np.ndarray, frame_jacobian: np.ndarray, frame_drift: np.ndarray,
                     v: np.ndarray, kp: np.ndarray, kd: np.ndarray, goal_velocity: np.ndarray,
                     goal_acceleration: np.ndarray, max_velocity: float, jacobian: np.ndarray, drift: np.ndarray,
                     reference: np.ndarray, error: np.ndarray, velocity_error: np.ndarray) -> None:
    """An orientation task's evaluation in one call: the angular rows of the frame's Jacobian and
    drift, ``rotation_error`` and ``pd_motion_into``."""
    rotated = rotation_error(goal, rotation)
    for r in range(3):
        error[r] = rotated[r]
    for r in range(3):
        drift[r] = frame_drift[3 + r]
        for j in range(frame_jacobian.shape[1]):
            jacobian[r, j] = frame_jacobian[3 + r, j]
    pd_motion_into(kp, kd, error, jacobian, v, goal_velocity, goal_acceleration, max_velocity, velocity_error,
                   reference)


class OrientationTask(Task):
    TYPE = "orientation"
    CONFIG_SCHEMA = {
        "properties": {
            "frame": FRAME_SCHEMA,
            "goal": {"description": "roll, pitch, yaw (rad), world frame: [r, p, y] or {rpy: [r, p, y]}",
                     "anyOf": [{"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
                               {"type": "object", "required": ["rpy"], "additionalProperties": False,
                                "properties": {"rpy": {"type": "array", "items": {"type": "number"},
                                                       "minItems": 3, "maxItems": 3}}}]},
        },
        "required": ["frame"],
    }
    DEFAULT_KP = 100.0
    GOAL_SIZE = 3  # roll, pitch, yaw
    ROW_KIND = ORIENTATION
    goal = InPlaceArray()
    GOAL_COMPONENTS = ("roll", "pitch", "yaw")

    def __init__(self, name: str, frame: str, **gains: Any) -> None:
        super().__init__(name, 3, **gains)
        self.frame = frame
        self.goal = np.eye(3)

    def table_entry(self, robot: RobotModel) -> tuple[int, np.ndarray, np.ndarray]:
        """The frame's slot, no row indices, no extra parameter (``task_table``)."""
        return robot.frame_slot(self.frame), np.zeros(0, dtype=np.int64), np.zeros(0)

    def set_goal(self, rotation: np.ndarray) -> None:
        """Goal as a 3x3 rotation matrix or roll-pitch-yaw angles."""
        rotation = np.asarray(rotation, dtype=float)
        self.goal = rotation_from_rpy(rotation) if rotation.shape == (3,) else rotation.reshape(3, 3).copy()
        self.goal_set = True

    def current(self, robot: RobotModel) -> np.ndarray:
        return robot.frame_placement(self.frame).rotation.copy()

    def hold(self, robot: RobotModel) -> None:
        self.goal = self.current(robot)
        self.goal_set = True

    # goal vector: roll, pitch, yaw of the goal rotation (module docstring)
    def goal_vector(self) -> np.ndarray:
        return pin.rpy.matrixToRpy(self.goal)

    def current_value(self, robot: RobotModel) -> np.ndarray:
        return pin.rpy.matrixToRpy(self.current(robot))

    def set_goal_vector(self, value: np.ndarray, velocity: np.ndarray | None = None,
                        acceleration: np.ndarray | None = None) -> None:
        """Roll, pitch, yaw with their rates: the goal, and the angular feedforward (Eq 41)."""
        self.goal, angular_velocity, angular_acceleration = rpy_goal_sample(value, velocity, acceleration)
        self.goal_set = True
        self.set_feedforward(angular_velocity, angular_acceleration)

    def goal_ramp(self, start: np.ndarray, end: np.ndarray, duration: float,
                  start_velocity: np.ndarray | None = None,
                  start_acceleration: np.ndarray | None = None) -> RotationRamp:
        return RotationRamp(start, end, duration, start_velocity, start_acceleration)

    def goal_displacement(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        return rotation_displacement(start, end)

    def goal_from_value(self, value: Any, robot: RobotModel) -> np.ndarray:
        """``[r, p, y]`` or ``{rpy: [r, p, y]}``."""
        return super().goal_from_value(value["rpy"] if isinstance(value, dict) else value, robot)

    def goal_from_placement(self, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        return pin.rpy.matrixToRpy(rotation)

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        return rotation_error(self.goal, robot.frame_placement(self.frame).rotation)

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        return robot.frame_jacobian(self.frame)[3:], robot.frame_drift(self.frame)[3:]

    def write_rows(self, robot: RobotModel, jacobian: np.ndarray, drift: np.ndarray, reference: np.ndarray,
                   error: np.ndarray, velocity_error: np.ndarray) -> None:
        """``compute_jacobian``, ``compute_error`` and the PD policy in one compiled call."""
        _, rotation, frame_jacobian, frame_drift = robot.tracked_frame(self.frame)
        policy = self.policy
        orientation_rows(self.goal, rotation, frame_jacobian, frame_drift, robot.v, policy.kp, policy.kd,
                         self.goal_velocity, self.goal_acceleration, policy.velocity_cap, jacobian, drift, reference,
                         error, velocity_error)

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> OrientationTask:
        robot.frame_id(config["frame"])
        return cls(name, frame=config["frame"], **cls.gains_from_config(config))
