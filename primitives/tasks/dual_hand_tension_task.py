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

from wbosc.controller.robot_model import RobotModel
from wbosc.primitives.task import WorldView
from wbosc.primitives.tasks.hand_pair import HandPairCache, hand_frames, measured_tension, tension_row
from wbosc.primitives.tasks.object_position_task import HAND_SCHEMA
from wbosc.primitives.tasks.scalar_force_task import ScalarForceTask, force_gain_schema


class DualHandTensionTask(ScalarForceTask):
    TYPE = "dual_hand_tension"
    CONFIG_SCHEMA = {
        "properties": {
            **HAND_SCHEMA,
            "goal": {"description": "Desired squeeze force F_des between the hands (N)"},
            **force_gain_schema(ki=20.0, max_force=100.0, integral="Eq 69"),
        },
        "required": [],
    }

    def __init__(self, name: str, right: str = "right_hand", left: str = "left_hand", ki: float = 20.0,
                 kv: float = 0.0, max_force: float | None = 100.0, period: float = 0.001,
                 kp: float | None = None, kd: float | None = None) -> None:
        super().__init__(name, ki=ki, kv=kv, max_force=max_force, period=period, kp=kp, kd=kd)
        self.right, self.left = right, left
        self.hands = HandPairCache(right, left)

    def sense(self, world: WorldView, robot: RobotModel) -> None:
        """Measured squeeze force from the contact wrenches on the two hands."""
        frames = robot.robot.frames
        links = [frames[name].body if name in frames else name for name in (self.right, self.left)]
        p_rh = robot.frame_placement(self.right).translation
        p_lh = robot.frame_placement(self.left).translation
        wrenches = world.contact_wrenches(links, [p_rh, p_lh])
        self.set_measured_force(measured_tension(p_rh, p_lh, wrenches[0, :3], wrenches[1, :3]))

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        return tension_row(self.hands(robot))

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> DualHandTensionTask:
        right, left = hand_frames(config, robot)
        return cls(name, right=right, left=left, ki=config.get("ki", 20.0), kv=config.get("kv", 0.0),
                   max_force=config.get("max_force", 100.0), period=config.get("period", 0.001),
                   kp=config.get("kp"), kd=config.get("kd"))
