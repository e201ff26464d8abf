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
from numba import njit

from wbosc.controller.contact_space import ContactGeometry

#: Heuristic bound on the rotational friction index |β| = |m_n / f_n| (Eq 29), in metres.
ROTATIONAL_FRICTION_BOUND = 0.02


@dataclass(slots=True)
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
    friction_coefficient: float = 0.0
    half_size: np.ndarray | None = None  # (2,) of a flat contact's surface; None for a point

    @property
    def feasible(self) -> bool:
        return self.in_friction_cone and self.cop_inside and abs(self.rotational_index) <= ROTATIONAL_FRICTION_BOUND

    @property
    def friction_margin(self) -> float:
        """μ f_n - |f_t| (N): how much more tangential force the contact could take (Eq 28);
        negative outside the cone."""
        return self.normal_force * (self.friction_coefficient - self.friction_ratio) if self.normal_force > 0 \
            else self.normal_force

    @property
    def cop_margin(self) -> float | None:
        """Distance (m) from the CoP to the nearest edge of the surface (Eq 30), negative outside;
        None for a point contact."""
        if self.half_size is None:
            return None
        return float(np.min(self.half_size - np.abs(self.cop_local)))


@njit(cache=True)
def estimate_arrays(rotations, anchors, flat, half_sizes, row_starts, wrenches, friction):
    """Per contact: normal force, CoP (surface offset and world point), friction angles α (Eq 26),
    tangential/normal ratio (Eq 28), rotational index β (Eq 27), in-cone and CoP-inside flags."""
    k = rotations.shape[0]
    normal = np.zeros(k)
    cop_local = np.zeros((k, 2))
    cop_world = np.zeros((k, 3))
    alpha = np.zeros((k, 2))
    ratio = np.zeros(k)
    beta = np.zeros(k)
    in_cone = np.zeros(k, dtype=np.bool_)
    inside = np.zeros(k, dtype=np.bool_)
    for i in range(k):
        R = rotations[i]
        Rt = np.ascontiguousarray(R.T)
        start = row_starts[i]
        force = Rt @ wrenches[start : start + 3]  # Eq 22: surface frame
        fn = force[2]
        safe = fn if fn > 1e-9 else 1e-9
        tangential = math.hypot(force[0], force[1])
        normal[i] = fn
        alpha[i, 0] = math.atan2(fn, abs(force[0]))
        alpha[i, 1] = math.atan2(fn, abs(force[1]))
        ratio[i] = tangential / safe
        in_cone[i] = fn > 0 and tangential <= friction * fn
        if flat[i]:
            moment = Rt @ wrenches[start + 3 : start + 6]
            cop_local[i, 0] = -moment[1] / safe  # Eq 16-17 with P_z = S_z
            cop_local[i, 1] = moment[0] / safe
            beta[i] = moment[2] / safe
            inside[i] = fn > 0 and abs(cop_local[i, 0]) <= half_sizes[i, 0] and abs(cop_local[i, 1]) <= half_sizes[i, 1]
        else:
            inside[i] = fn > 0
        cop_world[i] = anchors[i] + R[:, 0] * cop_local[i, 0] + R[:, 1] * cop_local[i, 1]
    return normal, cop_local, cop_world, alpha, ratio, beta, in_cone, inside


def contact_estimates_from_arrays(geometry: ContactGeometry, wrenches: np.ndarray, arrays: tuple,
                                  friction: float) -> list[ContactEstimate]:
    normal, cop_local, cop_world, alpha, ratio, beta, in_cone, inside = arrays
    return [
        ContactEstimate(
            name=contact.name,
            wrench_world=wrenches[rows].copy(),
            normal_force=float(normal[i]),
            cop_local=cop_local[i],
            cop_world=cop_world[i],
            friction_angles=alpha[i],
            friction_ratio=float(ratio[i]),
            rotational_index=float(beta[i]),
            in_friction_cone=bool(in_cone[i]),
            cop_inside=bool(inside[i]),
            friction_coefficient=friction,
            half_size=geometry.half_sizes[i] if geometry.flat[i] else None,
        )
        for i, (contact, rows) in enumerate(zip(geometry.contacts, geometry.row_slices))
    ]
