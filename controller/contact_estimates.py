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

from wbosc.controller.contact_space import ContactGeometry
from wbosc.controller.kernel_cache import njit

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


#: Columns of the per-contact table ``estimate_table`` returns (one array, boxed once per tick).
NORMAL, COP_LOCAL, COP_WORLD, ALPHA, RATIO, BETA, IN_CONE, INSIDE = 0, 1, 3, 6, 8, 9, 10, 11
COLUMNS = 12


def estimate_table(rotations, anchors, flat, half_sizes, row_starts, wrenches, friction) -> np.ndarray:
    """``estimate_table_into`` into a new (k, COLUMNS) table."""
    table = np.zeros((rotations.shape[0], COLUMNS))
    estimate_table_into(rotations, anchors, flat, half_sizes, row_starts, wrenches, friction, table)
    return table


@njit(cache=True)
def estimate_table_into(rotations, anchors, flat, half_sizes, row_starts, wrenches, friction, table) -> None:
    """Per contact (a row of ``table``, k x COLUMNS): normal force, CoP (surface offset and world
    point), friction angles α (Eq 26), tangential/normal ratio (Eq 28), rotational index β
    (Eq 27), in-cone and CoP-inside flags (1.0 or 0.0), in the columns named above."""
    for i in range(rotations.shape[0]):
        start = row_starts[i]
        R = rotations[i]
        f0, f1, f2 = wrenches[start], wrenches[start + 1], wrenches[start + 2]
        force = (R[0, 0] * f0 + R[1, 0] * f1 + R[2, 0] * f2, R[0, 1] * f0 + R[1, 1] * f1 + R[2, 1] * f2,
                 R[0, 2] * f0 + R[1, 2] * f1 + R[2, 2] * f2)  # Eq 22: surface frame
        fn = force[2]
        safe = fn if fn > 1e-9 else 1e-9
        tangential = math.hypot(force[0], force[1])
        table[i, :] = 0.0
        table[i, NORMAL] = fn
        table[i, ALPHA] = math.atan2(fn, abs(force[0]))
        table[i, ALPHA + 1] = math.atan2(fn, abs(force[1]))
        table[i, RATIO] = tangential / safe
        table[i, IN_CONE] = 1.0 if fn > 0 and tangential <= friction * fn else 0.0
        x = y = 0.0
        if flat[i]:
            m0, m1, m2 = wrenches[start + 3], wrenches[start + 4], wrenches[start + 5]
            moment = (R[0, 0] * m0 + R[1, 0] * m1 + R[2, 0] * m2, R[0, 1] * m0 + R[1, 1] * m1 + R[2, 1] * m2,
                      R[0, 2] * m0 + R[1, 2] * m1 + R[2, 2] * m2)
            x = -moment[1] / safe  # Eq 16-17 with P_z = S_z
            y = moment[0] / safe
            table[i, BETA] = moment[2] / safe
            inside = fn > 0 and abs(x) <= half_sizes[i, 0] and abs(y) <= half_sizes[i, 1]
        else:
            inside = fn > 0
        table[i, COP_LOCAL], table[i, COP_LOCAL + 1] = x, y
        table[i, INSIDE] = 1.0 if inside else 0.0
        for a in range(3):
            table[i, COP_WORLD + a] = anchors[i, a] + R[a, 0] * x + R[a, 1] * y


@njit(cache=True)
def normal_forces_and_margins_into(rotations, wrenches, friction, out) -> None:
    """Per contact ``i`` (row ``i`` of the (k, 6) ``wrenches``, force first, world axes): its
    normal force ``out[0, i]`` (``estimate_table_into``'s ``NORMAL``) and friction margin
    ``out[1, i]`` = μ f_n - |f_t| (Eq 28; the normal force itself when not positive), by the
    formulas of ``estimate_table_into`` and ``ContactEstimate.friction_margin`` (equal to them to
    rounding: the compiler may fuse the products differently): what a recorder folds every tick,
    without the rest of the table (3 µs a tick instead of 13)."""
    for i in range(rotations.shape[0]):
        R = rotations[i]
        f0, f1, f2 = wrenches[i, 0], wrenches[i, 1], wrenches[i, 2]
        force = (R[0, 0] * f0 + R[1, 0] * f1 + R[2, 0] * f2, R[0, 1] * f0 + R[1, 1] * f1 + R[2, 1] * f2,
                 R[0, 2] * f0 + R[1, 2] * f1 + R[2, 2] * f2)  # Eq 22: surface frame
        fn = force[2]
        safe = fn if fn > 1e-9 else 1e-9
        ratio = math.hypot(force[0], force[1]) / safe
        out[0, i] = fn
        out[1, i] = fn * (friction - ratio) if fn > 0 else fn


def contact_estimates_from_table(geometry: ContactGeometry, wrenches: np.ndarray, table: np.ndarray,
                                 friction: float) -> list[ContactEstimate]:
    """The ``ContactEstimate`` of each contact from its row of ``estimate_table``."""
    return [
        ContactEstimate(
            name=contact.name,
            wrench_world=wrenches[rows].copy(),
            normal_force=float(row[NORMAL]),
            cop_local=row[COP_LOCAL : COP_LOCAL + 2],
            cop_world=row[COP_WORLD : COP_WORLD + 3],
            friction_angles=row[ALPHA : ALPHA + 2],
            friction_ratio=float(row[RATIO]),
            rotational_index=float(row[BETA]),
            in_friction_cone=bool(row[IN_CONE]),
            cop_inside=bool(row[INSIDE]),
            friction_coefficient=friction,
            half_size=geometry.half_sizes[i] if geometry.flat[i] else None,
        )
        for i, (contact, rows, row) in enumerate(zip(geometry.contacts, geometry.row_slices, table))
    ]
