"""What the force-controlled tasks share (seed Corollary 2, Eq 42): one force coordinate whose
level's reference is the operational force itself, ``Γ = J*ᵀ_{t|prec} F``.

A subclass gives the coordinate's Jacobian (``compute_jacobian``) and how the force is sensed
(``sense``, or :meth:`ScalarForceTask.set_measured_force` from a real sensor); this base keeps the
desired force ``F_des`` (the goal, N), the measured ``F_k``, and the PID of Eq 42
(:class:`~wbosc.primitives.policies.PIDForcePolicy`), advanced by ``period`` once per model
update. :meth:`ScalarForceTask.feedforward` (default none) is fed into the PID and
:meth:`ScalarForceTask.force_reference` (default the PID's force) is what the level commands.
No ``TYPE``: not a task type itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wbosc.controller.robot_model import RobotModel
from wbosc.controller.task_level import TaskLevel
from wbosc.primitives.policies import PIDForcePolicy
from wbosc.primitives.task import Task

GAIN_SCHEMA = {"type": "number", "minimum": 0}  # a non-negative gain


def force_gain_schema(ki: float, max_force: float, integral: str) -> dict[str, Any]:
    """The configuration keys of the PID of Eq 42 (``integral``: the equation the integral gain is
    named after), with a task type's own defaults."""
    return {
        "ki": {**GAIN_SCHEMA, "default": ki, "description": f"Integral gain K_i of {integral} (1/s)"},
        "kv": {**GAIN_SCHEMA, "default": 0.0, "description": "Force-rate gain K_v of Eq 42 (s)"},
        "max_force": {"type": "number", "exclusiveMinimum": 0, "default": max_force,
                      "description": "Clamp of the commanded force and of the integral (N)"},
        "period": {"type": "number", "exclusiveMinimum": 0, "default": 0.001,
                   "description": "Servo period the integral advances by per tick (s)"},
    }


class ScalarForceTask(Task):
    """One force-controlled coordinate (module docstring)."""

    policy: PIDForcePolicy  # type: ignore[assignment]  # a force task's PID where motion tasks have a PD policy
    SENSES_WORLD = True
    FORCE_CONTROL = True
    DEFAULT_KP = 0.0  # integral (and fed-forward) force control; kp > 0 adds Eq 42's proportional term
    GOAL_SIZE = 1  # F_des (N)

    def __init__(self, name: str, ki: float, kv: float = 0.0, max_force: float | None = None, period: float = 0.001,
                 kp: float | None = None, kd: float | None = None) -> None:
        super().__init__(name, 1)
        if not period > 0:
            raise ValueError(f"period must be positive, got {period!r}")
        self.policy = PIDForcePolicy(1, kp=0.0 if kp is None else kp, ki=ki, kv=kv if kd is None else kd,
                                     max_force=max_force)
        self.period = float(period)
        self.goal = np.zeros(1)
        self.measured = np.zeros(1)
        self.force = np.zeros(1)
        self._stamp = -1

    def set_goal(self, force: np.ndarray | float) -> None:
        """Desired force F_des (N)."""
        self.goal = np.asarray(force, dtype=float).reshape(1).copy()
        self.goal_set = True

    def set_measured_force(self, value: float | np.ndarray) -> None:
        """Latest measured force F_k (N); once per tick before the controller runs."""
        self.measured = np.asarray(value, dtype=float).reshape(1).copy()

    def set_feedforward(self, velocity: np.ndarray | None = None, acceleration: np.ndarray | None = None) -> None:
        """A force task has no motion feedforward."""

    def current(self, robot: RobotModel) -> np.ndarray:
        return self.measured.copy()

    def hold(self, robot: RobotModel) -> None:
        """Keep F_des: holding a grasp or a press means keeping its force, not adopting the current one."""
        self.goal_set = True

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        return self.goal - self.measured

    def feedforward(self) -> np.ndarray | None:
        """The force fed into the PID besides its feedback (none by default)."""
        return None

    def force_reference(self) -> np.ndarray:
        """The force the level commands, from the PID's (``self.force``) this tick."""
        return self.force.copy()

    def evaluate(self, robot: RobotModel) -> TaskLevel:
        """Force reference of Eq 42 (the PID advanced once per model update)."""
        self.check_goal_set()
        jacobian, drift = self.compute_jacobian(robot)
        self.error = self.compute_error(robot)
        self.velocity_error = jacobian @ robot.v
        if self._stamp != robot.update_count:
            self._stamp = robot.update_count
            self.force = self.policy.update(self.measured, self.goal, self.period, feedforward=self.feedforward())
        self.reference = self.force_reference()
        return TaskLevel(jacobian=jacobian, drift=drift, reference=self.reference, force_control=True, name=self.name)
