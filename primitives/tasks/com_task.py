"""Centre-of-mass task (balance, Table 1): 3D or any subset of the x, y, z axes."""

from __future__ import annotations

from typing import Any

import numpy as np

from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.bound_arrays import InPlaceArray
from wbosc.primitives.row_kinds import COM
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.point_rows import AXES_SCHEMA, AxisSelection, point_rows


class CoMTask(Task):
    TYPE = "com"
    CONFIG_SCHEMA = {
        "properties": {
            "axes": {**AXES_SCHEMA, "description": "Controlled CoM axes, e.g. xyz (3D) or xy (planar)"},
            "goal": {"description": "CoM position goal, world frame: [x, y, z] (all three, whatever the axes)",
                     "type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
        },
        "required": [],
    }
    DEFAULT_KP = 100.0
    GOAL_SIZE = 3
    GOAL_IS_POINT = True  # the goal is a 3D point whatever the controlled axes
    ROW_KIND = COM
    goal = InPlaceArray()

    def __init__(self, name: str, axes: str = "xyz", **gains: Any) -> None:
        selection = AxisSelection(axes)
        self.axes, self.rows = axes, selection.rows
        super().__init__(name, len(self.rows), **gains)
        self._select, self._row_index = selection.select, selection.row_index
        self.goal = np.zeros(3)

    def set_goal(self, position: np.ndarray) -> None:
        self.goal = np.asarray(position, dtype=float).reshape(3).copy()
        self.goal_set = True

    def set_goal_vector(self, value: np.ndarray, velocity: np.ndarray | None = None,
                        acceleration: np.ndarray | None = None) -> None:
        """A 3D goal; the feedforward of the controlled axes only."""
        self.set_goal(value)
        self.set_feedforward(None if velocity is None else velocity[self.rows],
                             None if acceleration is None else acceleration[self.rows])

    def hold(self, robot: RobotModel) -> None:
        self.goal = robot.com().copy()
        self.goal_set = True

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        return (self.goal - robot.com())[self._select]

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        return robot.com_jacobian()[self._select], robot.com_drift()[self._select]

    def write_rows(self, robot: RobotModel, jacobian: np.ndarray, drift: np.ndarray, reference: np.ndarray,
                   error: np.ndarray, velocity_error: np.ndarray) -> None:
        """``compute_jacobian``, ``compute_error`` and the PD policy in one compiled call."""
        policy = self.policy
        point_rows(self.goal, robot.com(), self._row_index, robot.com_jacobian(), robot.com_drift(), robot.v,
                   policy.kp, policy.kd, self.goal_velocity, self.goal_acceleration, policy.velocity_cap, jacobian,
                   drift, reference, error, velocity_error)

    def current(self, robot: RobotModel) -> np.ndarray:
        return robot.com().copy()

    def table_entry(self, robot: RobotModel) -> tuple[int, np.ndarray, np.ndarray]:
        """No frame, the controlled axes, no extra parameter (``task_table``)."""
        return -1, self._row_index, np.zeros(0)

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> CoMTask:
        return cls(name, axes=config.get("axes", "xyz"), **cls.gains_from_config(config))
