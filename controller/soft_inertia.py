"""Directions a level can hardly move in, pushed gently (beyond the seed).

When a higher level takes most of what a task could move along some direction (a joint-limit
lock taking the joint a reach relied on, seed Fig. 8), ``Λ*_{k|prec(k)}`` (Eq 38) grows without
bound along it: the exact recursion demands the task's full acceleration there through the
joints that are left, with torques that saturate and push the contacts' CoPs off the soles
(measured on a low side reach with the joint limits held: both feet tipped and the G1 fell
within 0.3 s of its waist-roll lock). κ (Eq 45) need not see it (it compares the level's
directions with each other, and the lock may leave them all weak).

The floor is set by the task's own mobility: the mean eigenvalue of its unprojected inverse
inertia ``A_u = J*_k Φ J*_kᵀ`` (trace / rows). Along an eigendirection of the projected one,
``A_p = J*_{k|prec(k)} Φ J*_{k|prec(k)}ᵀ``, whose eigenvalue ``μ`` is below ``mean / κ_soft²``, the
level's force is that of an eigenvalue at the floor: its acceleration there is scaled by
``μ κ_soft² / mean`` instead of demanded in full (an effective mass capped at ``κ_soft²`` times the
task's mean, as damped least squares caps a joint speed near a singularity). Only the force
changes: ``J̄*`` and so ``N*`` (Eq 43) keep the exact ``Λ*``, so that lower levels still cannot
disturb the level, and κ and the ranks are those of the exact recursion. Levels with no direction
below the floor keep the exact ``Λ*`` bit for bit, and so does the first level (constraints such
as the joint-limit locks come first: they are held exactly). Directions the truncated inverse
dropped near a singularity stay dropped.
"""

from __future__ import annotations

import numpy as np
from numba import uint64

from wbosc.controller.kernel_cache import njit
from wbosc.controller.linalg import copy_matrix, jacobi_into

#: κ_soft: a direction whose eigenvalue of A_p is below the task's mean unprojected one over
#: ``SOFT_CONDITION²`` gets the force of one at that floor (module docstring). Measured on the
#: low side reach with joint limits: 3 keeps it standing (with ``support_governor``).
SOFT_CONDITION = 3.0
#: Eigenvalues at or below this share of trace(A_u) are directions a truncated inverse dropped
#: (``prioritized_control.TRUNCATION``): they stay dropped.
LOST_SHARE = 1e-8


@njit(cache=True)
def soften_lost_directions_into(own: float, projected: np.ndarray, inertia: np.ndarray, truncated: bool,
                                scratch: np.ndarray, vectors: np.ndarray) -> None:
    """Rewrite ``inertia`` (the level's ``Λ*``, m x m) as the module docstring says, given
    ``own`` = trace(A_u), ``projected`` = A_p and whether its inverse was ``truncated``;
    ``scratch``, ``vectors``: m x m scratch. ``inertia`` is left as it is when no direction is
    below the floor."""
    m = inertia.shape[0]
    floor = own / m / (SOFT_CONDITION * SOFT_CONDITION)
    copy_matrix(projected, scratch)
    jacobi_into(scratch, vectors, True)
    lowest = scratch[0, 0]
    for e in range(1, m):
        lowest = min(lowest, scratch[e, e])
    if lowest >= floor:
        return
    for e in range(m):  # 1 / max(μ, floor), 0 for a direction the truncated inverse dropped
        value = scratch[e, e]
        scratch[e, 0] = 0.0 if truncated and value <= LOST_SHARE * own else 1.0 / max(value, floor)
    for i in range(m):
        for c in range(uint64(m)):
            total = 0.0
            for e in range(m):
                total += vectors[i, e] * scratch[e, 0] * vectors[c, e]
            inertia[i, c] = total
