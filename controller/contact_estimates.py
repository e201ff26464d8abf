"""Per-contact reaction force, CoP and friction-feasibility estimates (seed Eq 16-17, 22-30).

Input: the contact wrenches predicted by Eq 6 for the torques actually sent (environment on
robot, world axes, at each contact's anchor). Each wrench is rotated into its surface frame
(Eq 22, z along the normal) and evaluated against the friction cone, the rotational friction
index and the sole rectangle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.contact_space import ContactSpace
from controller.robot_model import RobotModel

#: Heuristic bound on the rotational friction index |β| = |m_n / f_n| (Eq 29), in metres.
ROTATIONAL_FRICTION_BOUND = 0.02


@dataclass
class ContactEstimate:
    name: str
    wrench_world: np.ndarray  # (6,) or (3,) [force; moment] at the anchor, world axes
    normal_force: float  # f_surf,z (N); positive when pressing
    cop_local: np.ndarray  # (2,) CoP offset from the anchor in the surface frame (Eq 16-17)
    cop_world: np.ndarray  # (3,)
    friction_angles: np.ndarray  # α_surf (Eq 26): angles between surface plane and force (rad)
    friction_ratio: float  # |f_t| / f_n, feasible when <= μ (Eq 28)
    rotational_index: float  # β_surf = m_n / f_n (Eq 27)
    in_friction_cone: bool
    cop_inside: bool  # Eq 30

    @property
    def feasible(self) -> bool:
        return self.in_friction_cone and self.cop_inside and abs(self.rotational_index) <= ROTATIONAL_FRICTION_BOUND


def estimate_contacts(
    robot: RobotModel, space: ContactSpace, wrenches: np.ndarray, friction: float
) -> list[ContactEstimate]:
    estimates = []
    for contact, rows in zip(space.contacts, space.row_slices):
        placement = robot.frame_placement(f"contact:{contact.name}")
        R = placement.rotation
        w = wrenches[rows]
        fx, fy, fn = (R.T @ w[:3]).tolist()  # Eq 22: surface frame
        tangential = math.hypot(fx, fy)
        safe_fn = fn if fn > 1e-9 else 1e-9
        alpha = np.array([math.atan2(fn, abs(fx)), math.atan2(fn, abs(fy))])  # Eq 26
        if contact.kind == "flat":
            mx, my, mz = (R.T @ w[3:6]).tolist()
            cop_local = np.array([-my / safe_fn, mx / safe_fn])  # Eq 16-17 with P_z = S_z
            beta = mz / safe_fn  # Eq 27
            hx, hy = 0.5 * contact.size[0], 0.5 * contact.size[1]
            inside = fn > 0 and abs(cop_local[0]) <= hx and abs(cop_local[1]) <= hy  # Eq 30
        else:
            cop_local = np.zeros(2)
            beta = 0.0
            inside = fn > 0
        estimates.append(
            ContactEstimate(
                name=contact.name,
                wrench_world=w.copy(),
                normal_force=fn,
                cop_local=cop_local,
                cop_world=placement.translation + R[:, :2] @ cop_local,
                friction_angles=alpha,
                friction_ratio=tangential / safe_fn,
                rotational_index=beta,
                in_friction_cone=bool(fn > 0 and tangential <= friction * fn),  # Eq 28
                cop_inside=bool(inside),
            )
        )
    return estimates
