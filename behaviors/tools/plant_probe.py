"""Measurements on the plant (MuJoCo), tick by tick, for the experiments' figures.

A figure that claims a physical outcome (a distance kept, a hand at its target, a joint clear of
its stop) is read here from the simulation itself: link poses as simulated, joint angles of the
simulated state, scene objects where MuJoCo has them, sensed contact wrenches. Nothing here uses
the controller's model of the robot.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from wbosc.behaviors.runtime.runner import BehaviorRunner
from wbosc.primitives.tasks.distance_task import RobotSphere


def frame_pose(runner: BehaviorRunner, frame: str) -> tuple[np.ndarray, np.ndarray]:
    """World position and rotation of a robot frame (a description frame or a URDF link) as
    simulated."""
    spec = runner.plant.robot.frames.get(frame)
    position, rotation = runner.plant.link_pose(spec.body if spec is not None else frame)
    if spec is None:
        return position, rotation
    return position + rotation @ spec.position, rotation @ spec.rotation


def sphere_centre(runner: BehaviorRunner, sphere: RobotSphere) -> np.ndarray:
    """World centre of a sphere fixed to a robot frame, as simulated."""
    position, rotation = frame_pose(runner, sphere.frame)
    return position + rotation @ np.asarray(sphere.offset)


def joint_angle(runner: BehaviorRunner, joint: str) -> float:
    """A joint's angle in the simulated state (rad)."""
    q, _ = runner.plant.state()
    return float(q[7 + runner.plant.joint_names.index(joint)])


class Series:
    """Named per-tick samples (every servo tick), read back as arrays."""

    def __init__(self) -> None:
        self._columns: dict[str, list[float]] = defaultdict(list)

    def add(self, **values: float) -> None:
        for key, value in values.items():
            self._columns[key].append(value)

    def __getitem__(self, key: str) -> np.ndarray:
        return np.asarray(self._columns[key], dtype=float)

    def __len__(self) -> int:
        return len(self._columns["t"])
