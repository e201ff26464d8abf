"""Shared test helpers: random robot states and states along a constant-velocity curve."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wbosc.controller.robot_model import RobotModel


def random_state(robot: RobotModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random base pose and velocity, joints well inside their limits."""
    q = pin.neutral(robot.model)
    q[:3] = rng.normal(scale=0.2, size=3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    low, high = robot.lower_limits, robot.upper_limits
    q[7:] = low + (high - low) * rng.uniform(0.2, 0.8, size=robot.n_actuated)
    return q, rng.normal(size=robot.nv)


def along(robot: RobotModel, q: np.ndarray, v: np.ndarray, t: float) -> None:
    """Update the model at q(t) = q ⊕ t v with constant v (so ϑ̇ = 0 and ẍ = J̇ v)."""
    robot.update(pin.integrate(robot.model, q, v * t), v)
