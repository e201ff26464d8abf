"""Force a frame applies along a fixed world axis (seed Corollary 2, Eq 42): a tool pressed on a
surface (seed Fig. 4: a screwgun pressing a screw).

Coordinate: the frame's position along the unit axis ``a`` (world), ``J = aᵀ J_p`` (the linear
rows of the frame Jacobian). The level is **force controlled** (``FORCE_CONTROL``): its reference
is the operational force itself, ``Γ = J*ᵀ_{t|prec} F``, from Eq 42 with the desired force fed
forward,

    F = F_des - K_p (F_k - F_des) - K_v Ḟ_k - K_i ∫_0^t (F_k - F_des) dt - D ẋ

(:class:`~wbosc.primitives.policies.PIDForcePolicy`), so that the integral only corrects what
the model misses (the arm's weight along the axis, which a force level does not compensate,
friction). ``D ẋ`` (``damping``, N s/m, on the velocity along the axis) brakes the tool when it
moves along the axis: it touches the surface without bouncing off and does not fly off in free
space; at rest on the surface it is zero.

Force sensing: ``F_k`` is the force the robot applies along ``a``, minus the ``a`` component of
the contact force the environment applies on the frame's link (:meth:`sense` reads it from the
world every tick; :meth:`set_measured_force` sets it, e.g. from a wrist force sensor). The desired
force ``F_des`` (N, along ``a``) is the task's goal. Motion along ``a`` belongs to this task: a
position task on the same frame below it keeps the other directions (its row along ``a`` is
taken by this level, Prop. 1).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wbosc.controller.prioritized_control import TaskLevel
from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.policies import PIDForcePolicy
from wbosc.primitives.task import Task, WorldView
from wbosc.primitives.tasks.position_task import FRAME_SCHEMA

_GAIN = {"type": "number", "minimum": 0}


class FrameForceTask(Task):
    SENSES_WORLD = True
    TYPE = "force"
    FORCE_CONTROL = True
    CONFIG_SCHEMA = {
        "properties": {
            "frame": FRAME_SCHEMA,
            "axis": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3,
                     "description": "World direction of the force the frame applies, e.g. [0, 0, -1] to press down"},
            "goal": {"description": "Desired force along the axis F_des (N)"},
            "ki": {**_GAIN, "default": 10.0, "description": "Integral gain K_i of Eq 42 (1/s)"},
            "kv": {**_GAIN, "default": 0.0, "description": "Force-rate gain K_v of Eq 42 (s)"},
            "max_force": {"type": "number", "exclusiveMinimum": 0, "default": 50.0,
                          "description": "Clamp of the commanded force and of the integral (N)"},
            "period": {"type": "number", "exclusiveMinimum": 0, "default": 0.001,
                       "description": "Servo period the integral advances by per tick (s)"},
            "damping": {**_GAIN, "default": 0.0, "description": "Damping D of the motion along the axis (N s/m)"},
        },
        "required": ["frame", "axis"],
    }
    policy: PIDForcePolicy  # type: ignore[assignment]  # a force task's PID where motion tasks have a PD policy
    DEFAULT_KP = 0.0  # the desired force fed forward plus an integral; kp > 0 adds a proportional term
    GOAL_SIZE = 1  # F_des (N)

    def __init__(self, name: str, frame: str, axis: np.ndarray, ki: float = 10.0, kv: float = 0.0,
                 max_force: float | None = 50.0, period: float = 0.001, damping: float = 0.0,
                 kp: float | None = None, kd: float | None = None, max_velocity: float | None = None) -> None:
        super().__init__(name, 1)
        axis = np.asarray(axis, dtype=float).reshape(3)
        if not np.linalg.norm(axis) > 0 or not period > 0:
            raise ValueError(f"axis must be non-zero and period positive, got {axis.tolist()} and {period!r}")
        self.axis = axis / np.linalg.norm(axis)
        self.frame = frame
        self.policy = PIDForcePolicy(1, kp=0.0 if kp is None else kp, ki=ki,
                                     kv=kv if kd is None else kd, max_force=max_force)
        self.period = float(period)
        self.damping = float(damping)
        self.goal = np.zeros(1)
        self.measured = np.zeros(1)
        self.force = np.zeros(1)
        self._stamp = -1

    def set_goal(self, force: np.ndarray | float) -> None:
        """Desired force F_des along the axis (N)."""
        self.goal = np.asarray(force, dtype=float).reshape(1).copy()
        self.goal_set = True

    def set_measured_force(self, value: float | np.ndarray) -> None:
        """Latest measured force along the axis F_k (N); once per tick before the controller runs."""
        self.measured = np.asarray(value, dtype=float).reshape(1).copy()

    def sense(self, world: WorldView, robot: RobotModel) -> None:
        """The force applied along the axis: minus the contact force on the frame's link."""
        frames = robot.robot.frames
        link = frames[self.frame].body if self.frame in frames else self.frame
        point = robot.frame_placement(self.frame).translation
        wrench = world.contact_wrenches([link], [point])[0]
        self.set_measured_force(-float(self.axis @ wrench[:3]))

    def set_feedforward(self, velocity: np.ndarray | None = None, acceleration: np.ndarray | None = None) -> None:
        """A force task has no motion feedforward."""

    def current(self, robot: RobotModel) -> np.ndarray:
        return self.measured.copy()

    def hold(self, robot: RobotModel) -> None:
        """Keep F_des: holding a press means keeping its force, not adopting the current one."""
        self.goal_set = True

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        return self.goal - self.measured

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        return (self.axis @ robot.frame_jacobian(self.frame)[:3]).reshape(1, -1), np.array(
            [self.axis @ robot.frame_drift(self.frame)[:3]])

    def evaluate(self, robot: RobotModel) -> TaskLevel:
        """Force reference of Eq 42 (advanced once per model update)."""
        self.check_goal_set()
        jacobian, drift = self.compute_jacobian(robot)
        self.error = self.compute_error(robot)
        self.velocity_error = jacobian @ robot.v
        if self._stamp != robot.update_count:
            self._stamp = robot.update_count
            self.force = self.policy.update(self.measured, self.goal, self.period, feedforward=self.goal)
        self.reference = self.force - self.damping * self.velocity_error
        return TaskLevel(jacobian=jacobian, drift=drift, reference=self.reference, force_control=True, name=self.name)

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> FrameForceTask:
        robot.frame_id(config["frame"])
        return cls(name, frame=config["frame"], axis=config["axis"], ki=config.get("ki", 10.0),
                   kv=config.get("kv", 0.0), max_force=config.get("max_force", 50.0),
                   period=config.get("period", 0.001), damping=config.get("damping", 0.0), kp=config.get("kp"),
                   kd=config.get("kd"))
