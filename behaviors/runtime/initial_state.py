"""Where a run starts: the robot at home, or at home perturbed by a seed (robustness runs).

A seed exists to make runs differ in a reproducible way, so that a sweep over seeds tests that a
skill works from more than one exact starting point. The perturbation is physical and bounded:
every joint that does not carry a contact of the initial state (for a standing skill: waist and
arms, not the legs, so the soles stay flat on the floor) starts uniformly within
±:data:`JOINT_NOISE` of its home angle, inside its limits. Without a seed the run starts exactly
at home, so nominal results (CI, benchmarks, experiments) do not depend on any random draw.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wbosc.controller.robot_model import RobotModel

#: Half-width of the uniform perturbation of the free joints' initial angles (rad).
JOINT_NOISE = 0.05


def contact_free_joints(robot: RobotModel, contacts: Sequence[str]) -> list[int]:
    """Indices (0..n-1) of the actuated joints that move none of the given contacts' bodies."""
    model = robot.model
    carrying: set[int] = set()
    for name in contacts:
        joint = model.frames[robot.frame_id(f"contact:{name}")].parentJoint
        carrying.update(model.supports[joint])
    return [index for index, joint in enumerate(range(2, model.njoints)) if joint not in carrying]


def initial_configuration(robot: RobotModel, home: np.ndarray, contacts: Sequence[str], seed: int | None) -> np.ndarray:
    """``home`` itself without a seed; else ``home`` with the contact-free joints perturbed."""
    q = np.array(home, dtype=float)
    if seed is None:
        return q
    rng = np.random.default_rng(seed)
    joints = np.array(contact_free_joints(robot, contacts), dtype=int)
    low = robot.lower_limits[joints] + JOINT_NOISE
    high = robot.upper_limits[joints] - JOINT_NOISE
    angles = q[7 + joints] + rng.uniform(-JOINT_NOISE, JOINT_NOISE, size=joints.size)
    q[7 + joints] = np.clip(angles, np.minimum(low, high), np.maximum(low, high))
    return q
