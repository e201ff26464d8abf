"""Dual-hand tension (seed Sec. 4.3, Eq 67-69): squeeze force between two point contacts.

Coordinate: the differential motion of the hands along the line that joins them,
``J = S_y ᵛR_0 Δ_rl J_rl = uᵀ (J_rh - J_lh)`` (Eq 67-68, :mod:`hand_pair`), the rate of minus the
hand distance. The level is **force controlled** (``FORCE_CONTROL``, Corollary 2): its reference
is the operational force ``F`` itself, ``Γ = J*ᵀ_{t|prec} F``, from the purely integral law

    F = -K_i ∫_0^t (F_k - F_des) dt                                   (Eq 69)

(:class:`~wbosc.primitives.policies.PIDForcePolicy`; optional ``kp``/``kv`` give Eq 42's PID).

Force sensing: ``F_k`` is the measured squeeze force. Each tick :meth:`sense` reads the
contact wrenches on the two hands' links from the world (the servo loop serves them from the
simulation) and keeps ``measured_tension(...)`` = ``½ uᵀ (f_lh - f_rh)``, positive when
squeezing; :meth:`set_measured_force` sets it directly (e.g. from a real force sensor). The integral advances by ``period`` (the servo period) once per model update.
The desired tension ``F_des`` is the task's goal.
"""  # noqa: E501 (docstring: rewrapping would change its text)

from __future__ import annotations

from typing import Any

import numpy as np

from wbosc.controller.prioritized_control import TaskLevel
from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.policies import PIDForcePolicy
from wbosc.primitives.task import Task, WorldView
from wbosc.primitives.tasks.hand_pair import HandPairCache, hand_frames, measured_tension, tension_row
from wbosc.primitives.tasks.object_position_task import HAND_SCHEMA

_GAIN = {"type": "number", "minimum": 0}


class DualHandTensionTask(Task):
    policy: PIDForcePolicy  # type: ignore[assignment]  # a force task's PID where motion tasks have a PD policy
    SENSES_WORLD = True
    TYPE = "dual_hand_tension"
    FORCE_CONTROL = True
    CONFIG_SCHEMA = {
        "properties": {
            **HAND_SCHEMA,
            "goal": {"description": "Desired squeeze force F_des between the hands (N)"},
            "ki": {**_GAIN, "default": 20.0, "description": "Integral gain K_i of Eq 69 (1/s)"},
            "kv": {**_GAIN, "default": 0.0, "description": "Force-rate gain K_v of Eq 42 (s)"},
            "max_force": {"type": "number", "exclusiveMinimum": 0, "default": 100.0,
                          "description": "Clamp of the commanded force and of the integral (N)"},
            "period": {"type": "number", "exclusiveMinimum": 0, "default": 0.001,
                       "description": "Servo period the integral advances by per tick (s)"},
        },
        "required": [],
    }
    DEFAULT_KP = 0.0  # Eq 69 is purely integral; kp > 0 adds Eq 42's proportional term
    GOAL_SIZE = 1  # F_des (N)

    def __init__(self, name: str, right: str = "right_hand", left: str = "left_hand", ki: float = 20.0,
                 kv: float = 0.0, max_force: float | None = 100.0, period: float = 0.001,
                 kp: float | None = None, kd: float | None = None, max_velocity: float | None = None) -> None:
        super().__init__(name, 1)
        if not period > 0:
            raise ValueError(f"period must be positive, got {period!r}")
        self.policy = PIDForcePolicy(1, kp=0.0 if kp is None else kp, ki=ki,
                                     kv=kv if kd is None else kd, max_force=max_force)
        self.right, self.left = right, left
        self.hands = HandPairCache(right, left)
        self.period = float(period)
        self.goal = np.zeros(1)
        self.measured = np.zeros(1)
        self.force = np.zeros(1)
        self._stamp = -1

    def set_goal(self, tension: np.ndarray | float) -> None:
        """Desired tension F_des (N)."""
        self.goal = np.asarray(tension, dtype=float).reshape(1).copy()
        self.goal_set = True

    def set_measured_force(self, value: float | np.ndarray) -> None:
        """Latest measured tension F_k (N); call once per tick before the controller runs."""
        self.measured = np.asarray(value, dtype=float).reshape(1).copy()

    def sense(self, world: WorldView, robot: RobotModel) -> None:
        """Measured squeeze force from the contact wrenches on the two hands."""
        frames = robot.robot.frames
        links = [frames[name].body if name in frames else name for name in (self.right, self.left)]
        p_rh = robot.frame_placement(self.right).translation
        p_lh = robot.frame_placement(self.left).translation
        wrenches = world.contact_wrenches(links, [p_rh, p_lh])
        self.set_measured_force(measured_tension(p_rh, p_lh, wrenches[0, :3], wrenches[1, :3]))

    def set_feedforward(self, velocity: np.ndarray | None = None, acceleration: np.ndarray | None = None) -> None:
        """A force task has no motion feedforward."""

    def current(self, robot: RobotModel) -> np.ndarray:
        return self.measured.copy()

    def hold(self, robot: RobotModel) -> None:
        """Keep F_des: holding a grasp means keeping its tension, not adopting the current one."""
        self.goal_set = True

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        return self.goal - self.measured

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        return tension_row(self.hands(robot))

    def evaluate(self, robot: RobotModel) -> TaskLevel:
        """Force reference of Eq 69 (advanced once per model update)."""
        self.check_goal_set()
        jacobian, drift = self.compute_jacobian(robot)
        self.error = self.compute_error(robot)
        self.velocity_error = jacobian @ robot.v
        if self._stamp != robot.update_count:
            self._stamp = robot.update_count
            self.force = self.policy.update(self.measured, self.goal, self.period)
        self.reference = self.force.copy()
        return TaskLevel(jacobian=jacobian, drift=drift, reference=self.reference, force_control=True, name=self.name)

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> DualHandTensionTask:
        right, left = hand_frames(config, robot)
        return cls(name, right=right, left=left, ki=config.get("ki", 20.0), kv=config.get("kv", 0.0),
                   max_force=config.get("max_force", 100.0), period=config.get("period", 0.001),
                   kp=config.get("kp"), kd=config.get("kd"))
