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

from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.task import WorldView
from wbosc.primitives.tasks.position_task import FRAME_SCHEMA
from wbosc.primitives.tasks.scalar_force_task import GAIN_SCHEMA, ScalarForceTask, force_gain_schema


class FrameForceTask(ScalarForceTask):
    TYPE = "force"
    CONFIG_SCHEMA = {
        "properties": {
            "frame": FRAME_SCHEMA,
            "axis": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3,
                     "description": "World direction of the force the frame applies, e.g. [0, 0, -1] to press down"},
            "goal": {"description": "Desired force along the axis F_des (N)"},
            **force_gain_schema(ki=10.0, max_force=50.0, integral="Eq 42"),
            "damping": {**GAIN_SCHEMA, "default": 0.0, "description": "Damping D of the motion along the axis (N s/m)"},
        },
        "required": ["frame", "axis"],
    }

    def __init__(self, name: str, frame: str, axis: np.ndarray, ki: float = 10.0, kv: float = 0.0,
                 max_force: float | None = 50.0, period: float = 0.001, damping: float = 0.0,
                 kp: float | None = None, kd: float | None = None) -> None:
        axis = np.asarray(axis, dtype=float).reshape(3)
        if not np.linalg.norm(axis) > 0:
            raise ValueError(f"axis must be non-zero, got {axis.tolist()}")
        super().__init__(name, ki=ki, kv=kv, max_force=max_force, period=period, kp=kp, kd=kd)
        self.axis = axis / np.linalg.norm(axis)
        self.frame = frame
        self.damping = float(damping)

    def sense(self, world: WorldView, robot: RobotModel) -> None:
        """The force applied along the axis: minus the contact force on the frame's link."""
        frames = robot.robot.frames
        link = frames[self.frame].body if self.frame in frames else self.frame
        point = robot.frame_placement(self.frame).translation
        wrench = world.contact_wrenches([link], [point])[0]
        self.set_measured_force(-float(self.axis @ wrench[:3]))

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        return (self.axis @ robot.frame_jacobian(self.frame)[:3]).reshape(1, -1), np.array(
            [self.axis @ robot.frame_drift(self.frame)[:3]])

    def feedforward(self) -> np.ndarray:
        """The desired force itself: the integral only corrects what the model misses."""
        return self.goal

    def force_reference(self) -> np.ndarray:
        """The PID's force minus ``D ẋ`` along the axis."""
        return self.force - self.damping * self.velocity_error

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> FrameForceTask:
        robot.frame_id(config["frame"])
        return cls(name, frame=config["frame"], axis=config["axis"], ki=config.get("ki", 10.0),
                   kv=config.get("kv", 0.0), max_force=config.get("max_force", 50.0),
                   period=config.get("period", 0.001), damping=config.get("damping", 0.0), kp=config.get("kp"),
                   kd=config.get("kd"))
