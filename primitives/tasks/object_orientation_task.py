"""Augmented object orientation (seed Sec. 4.3, Eq 62-66): the 2D orientation that two point
contacts can realise.

The virtual frame has ``y_v`` along the line from the right to the left hand and ``z_v`` up,
perpendicular to it (:mod:`hand_pair`); only rotations about ``x_v`` and ``z_v`` are controllable.
The task has two rows, the ``x_v`` and ``z_v`` components of the object's angular velocity
``ω = Q_rl J_rl v = u × ṙ / ℓ`` (Eq 63-66; see :mod:`hand_pair` for why the seed's 3-row
``⁰R_v S_xz ᵛR_0 Q_rl J_rl`` has rank 2 and these two rows span it).

Goal: a line direction ``u_g`` (or a rotation whose y column is it: the goal virtual frame).
Error: the rotation vector ``θ k`` that turns ``u`` onto ``u_g`` by the shortest way
(``k = u × u_g / |u × u_g|``, ``θ = ∠(u, u_g)``), which is normal to ``u``, in virtual-frame
components ``[x_v·θk, z_v·θk]``. PD policy.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wbosc.controller.robot_model import RobotModel
from wbosc.controller.rotations import cross
from wbosc.primitives.task import Task
from wbosc.primitives.tasks.hand_pair import HandPairCache, hand_frames, orientation_rows
from wbosc.primitives.tasks.object_position_task import HAND_SCHEMA


class ObjectOrientationTask(Task):
    TYPE = "object_orientation"
    CONFIG_SCHEMA = {
        "properties": {**HAND_SCHEMA,
                       "goal": {"description": "Goal direction of the right-to-left hand line (3 numbers, world)"}},
        "required": [],
    }
    DEFAULT_KP = 100.0
    GOAL_SIZE = 3  # the direction of the hand line
    GOAL_COMPONENTS = ("x", "y", "z")

    def __init__(self, name: str, right: str = "right_hand", left: str = "left_hand", **gains: Any) -> None:
        super().__init__(name, 2, **gains)
        self.right, self.left = right, left
        self.hands = HandPairCache(right, left)
        self.goal = np.array([0.0, 1.0, 0.0])

    def set_goal(self, direction: np.ndarray) -> None:
        """Goal line direction (3,), or a goal virtual frame (3x3, its y column is used)."""
        direction = np.asarray(direction, dtype=float)
        direction = direction[:, 1] if direction.shape == (3, 3) else direction.reshape(3)
        norm = np.linalg.norm(direction)
        if not norm > 0:
            raise ValueError("goal direction must be non-zero")
        self.goal = direction / norm
        self.goal_set = True

    def current(self, robot: RobotModel) -> np.ndarray:
        return self.hands(robot).u.copy()

    def goal_from_placement(self, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """A frame or object's y axis: the direction the hand-to-hand line takes (Eq 62)."""
        return rotation[:, 1].copy()

    def hold(self, robot: RobotModel) -> None:
        self.goal = self.current(robot)
        self.goal_set = True

    def compute_error(self, robot: RobotModel) -> np.ndarray:
        s = self.hands(robot)
        axis = cross(s.u, self.goal)
        sine = math.sqrt(axis @ axis)
        if sine < 1e-12:
            return np.zeros(2)  # aligned (an opposite goal is not reachable by continuity anyway)
        rotation = axis * (math.atan2(sine, float(s.u @ self.goal)) / sine)
        return np.array([s.x @ rotation, s.z @ rotation])

    def compute_jacobian(self, robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
        return orientation_rows(self.hands(robot))

    @classmethod
    def from_config(cls, name: str, config: dict[str, Any], robot: RobotModel) -> ObjectOrientationTask:
        right, left = hand_frames(config, robot)
        return cls(name, right=right, left=left, **cls.gains_from_config(config))
