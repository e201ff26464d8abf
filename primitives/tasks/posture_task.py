"""Joint posture task: all joints (the residual posture of Eq 35) or a named subset."""

from __future__ import annotations

from typing import Any

import numpy as np

from wbosc.controller.kernel_cache import njit
from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.bound_arrays import InPlaceArray
from wbosc.primitives.policies import pd_motion_into
from wbosc.primitives.row_kinds import JOINTS
from wbosc.primitives.task import Task


@njit(cache=True)
def joint_rows(goal: np.ndarray, q: np.ndarray, v: np.ndarray, indices: np.ndarray, kp: np.ndarray, kd: np.ndarray,
               goal_velocity: np.ndarray, goal_acceleration: np.ndarray, max_velocity: float, jacobian: np.ndarray,
               drift: np.ndarray, reference: np.ndarray, error: np.ndarray, velocity_error: np.ndarray) -> None:
    """A posture task's evaluation in one call: the joints' selection rows (drift zero), the angle
    errors ``goal - q_j`` (Pinocchio q: joint j at 7 + j, its velocity at 6 + j) and ``pd_motion_into``."""
    jacobian[:] = 0.0
    for r in range(indices.shape[0]):
        jacobian[r, 6 + indices[r]] = 1.0
        drift[r] = 0.0
        error[r] = goal[r] - q[7 + indices[r]]
    pd_motion_into(kp, kd, error, jacobian, v, goal_velocity, goal_acceleration, max_velocity, velocity_error,
                   reference)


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
    ROW_KIND = JOINTS
    goal = InPlaceArray()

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

    def table_entry(self, robot: RobotModel) -> tuple[int, np.ndarray, np.ndarray]:
        """No frame, the joints' indices, no extra parameter (``task_table``)."""
        return -1, self.indices, np.zeros(0)

    def hold(self, robot: RobotModel) -> None:
        self.goal = self.current(robot)
        self.goal_set = True

    @property
    def goal_size(self) -> int:
        """One angle per controlled joint."""
        return self.dim

    def goal_labels(self) -> tuple[str, ...]:
        return tuple(self.joints)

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

    def write_rows(self, robot: RobotModel, jacobian: np.ndarray, drift: np.ndarray, reference: np.ndarray,
                   error: np.ndarray, velocity_error: np.ndarray) -> None:
        """``compute_jacobian``, ``compute_error`` and the PD policy in one compiled call."""
        policy = self.policy
        joint_rows(self.goal, robot.q, robot.v, self.indices, policy.kp, policy.kd, self.goal_velocity,
                   self.goal_acceleration, policy.velocity_cap, jacobian, drift, reference, error, velocity_error)

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> PostureTask:
        return cls(name, robot, joints=config.get("joints"), **cls.gains_from_config(config))
