"""Cartesian position of a frame's origin (e.g. a hand reaching, Table 1): 3D or any subset of the
world's x, y, z axes (a tool held on a surface in its plane while a force task presses along the
normal, seed Fig. 4)."""

from __future__ import annotations

from typing import Any

import numpy as np

from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.bound_arrays import InPlaceArray
from wbosc.primitives.row_kinds import POSITION
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.point_rows import AXES_SCHEMA, AxisSelection, point_rows

FRAME_SCHEMA = {"type": "string", "description": "Named frame of the robot description or a URDF link"}


class PositionTask(Task):
    TYPE = "position"
    CONFIG_SCHEMA = {
        "properties": {
            "frame": FRAME_SCHEMA,
            "axes": AXES_SCHEMA,
            "goal": {"description": "Frame position goal, world frame: [x, y, z] (all three, whatever the axes)",
                     "type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
        },
        "required": ["frame"],
    }
    DEFAULT_KP = 100.0
    GOAL_SIZE = 3
    GOAL_IS_POINT = True
    ROW_KIND = POSITION
    goal = InPlaceArray()

    def __init__(self, name: str, frame: str, axes: str = "xyz", **gains: Any) -> None:
        selection = AxisSelection(axes)
        self.axes, self.rows = axes, selection.rows
        super().__init__(name, len(self.rows), **gains)
        self._select, self._row_index = selection.select, selection.row_index
        self.frame = frame
        self.goal = np.zeros(3)

    def table_entry(self, robot: RobotModel) -> tuple[int, np.ndarray, np.ndarray]:
        """The frame's slot, the controlled rows of its Jacobian, no extra parameter (``task_table``)."""
        return robot.frame_slot(self.frame), self._row_index, np.zeros(0)

    def set_goal_vector(self, value: np.ndarray, velocity: np.ndarray | None = None,
                        acceleration: np.ndarray | None = None) -> None:
        """A 3D goal; the feedforward of the controlled axes only."""
        self.set_goal(value)
        self.set_feedforward(None if velocity is None else velocity[self.rows],
                             None if acceleration is None else acceleration[self.rows])

    def set_goal(self, position: np.ndarray) -> None:
        self.goal = np.asarray(position, dtype=float).reshape(3).copy()
        self.goal_set = True

    def current(self, robot: RobotModel) -> np.ndarray:
        return robot.frame_placement(self.frame).translation.copy()

    def hold(self, robot: RobotModel) -> None:
        self.goal = self.current(robot)
        self.goal_set = True

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        return (self.goal - robot.frame_placement(self.frame).translation)[self._select]

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        return robot.frame_jacobian(self.frame)[:3][self._select], robot.frame_drift(self.frame)[:3][self._select]

    def write_rows(self, robot: RobotModel, jacobian: np.ndarray, drift: np.ndarray, reference: np.ndarray,
                   error: np.ndarray, velocity_error: np.ndarray) -> None:
        """``compute_jacobian``, ``compute_error`` and the PD policy in one compiled call."""
        position, _, frame_jacobian, frame_drift = robot.tracked_frame(self.frame)
        policy = self.policy
        point_rows(self.goal, position, self._row_index, frame_jacobian, frame_drift, robot.v, policy.kp, policy.kd,
                   self.goal_velocity, self.goal_acceleration, policy.velocity_cap, jacobian, drift, reference, error,
                   velocity_error)

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> PositionTask:
        robot.frame_id(config["frame"])
        return cls(name, frame=config["frame"], axes=config.get("axes", "xyz"), **cls.gains_from_config(config))
