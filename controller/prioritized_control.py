"""Strictly prioritized whole-body torques (seed Eq 33-45), no QP.

Each priority level stacks the rows of one or more tasks: Jacobian ``J_k`` (rows over the
generalized velocities), drift ``J̇_k v`` and either a reference acceleration ``a_ref`` (motion,
Corollary 1) or a commanded operational force (force control, Corollary 2). Working in the
n-dimensional space of constrained joint velocities, level k gets

* ``J*_k = J_k UN̄_s`` (Eq 15) and ``J*_{k|prec(k)} = J*_k N*_{prec(k)}`` (Eq 36);
* ``Λ*_{k|prec(k)} = (J*_{k|prec(k)} Φ J*_{k|prec(k)}ᵀ)⁻¹`` (on request, the force's is softened along
  directions the levels above took from the task, ``soft_inertia``; ``J̄*`` keeps the exact one);
* ``F_{k|prec(k)} = Λ* (a_ref - ẍ_{k,0} - J*_k Φ Σ_{i<k} Γ_i)`` — Eq 38 with ``μ* + p*`` (Eq 39-40)
  folded into the task's free acceleration ``ẍ_{k,0} = J_k ϑ̇_0 + J̇_k v`` under the contacts,
  and ``J_k A⁻¹ (U N_s)ᵀ = J*_k Φ`` the coupling term;
* ``Γ_{k|prec(k)} = J*_{k|prec(k)}ᵀ F_{k|prec(k)}`` (Eq 37);
* ``N*_{prec(k+1)} = N*_{prec(k)} - J̄*_{k|prec(k)} J*_{k|prec(k)}`` with
  ``J̄* = Φ J*ᵀ Λ*`` (Eq 43);
* feasibility ``κ(J*_{k|prec(k)}) = σ_max / σ_min`` (Eq 45), and the directions behind it
  (``singular_directions``: the task-space directions a level cannot move in, seed Fig. 10).

The residual posture is ``N*_tᵀ Γ_posture`` (Eq 35) with ``Γ_posture = Φ⁺ (a_posture - q̈_0 - Φ Γ)``:
the joint-space analogue of Eq 38 (joint "task" Jacobian U, so ``J* Φ = Φ`` and ``Λ* = Φ⁺``).

The levels and their results are ``task_level``'s; the kernels write into preallocated arrays
(``LevelWork``, ``StackArrays``: ``stack_layout``). ``(Φ + Z Zᵀ)⁻¹`` is never formed: the contact
space gives its Cholesky factor, and ``J*`` comes from one forward and one backward substitution
per row.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import uint64

from wbosc.controller.contact_space import ContactSpace
from wbosc.controller.kernel_cache import njit
from wbosc.controller.linalg import (
    FAST,
    cholesky_inverse_into,
    cholesky_solve_rows_into,
    condition_number,
    copy_matrix,
    copy_vector,
    frobenius_product,
    nonzero_columns_into,
    product_into,
    product_transposed_into,
    psd_pseudo_inverse,
    sparse_product_into,
    symmetric_product_vector_into,
)
from wbosc.controller.soft_inertia import soften_lost_directions_into
from wbosc.controller.stack_layout import (
    LEVEL_FIELDS,
    LevelWork,
    StackArrays,
    level_views,
    level_work_shapes,
    stack_arrays,
    stack_into,
    stack_views,
)
from wbosc.controller.task_level import LevelResult, PrioritizedSolution, TaskLevel
from wbosc.controller.work_arrays import WorkArrays, block, matrix, square, vector

#: A direction of J*_{k|prec(k)} is lost when its σ² falls below this fraction of the task's own
#: unprojected scale trace(J*_k J*_kᵀ): higher levels took it (κ = ∞).
SINGULAR_CUTOFF = 1e-9
#: Above this κ (Eq 45) a level is inverted with eigenvalue truncation instead of Cholesky,
#: dropping the directions of Λ*⁻¹ weaker than this fraction of trace(J*_k Φ J*_kᵀ).
CHOLESKY_CONDITION_LIMIT = 1e4
TRUNCATION = 1e-8


@njit(cache=True, fastmath=FAST)
def _subtract_product(minuend: np.ndarray, left: np.ndarray, right: np.ndarray, out: np.ndarray) -> None:
    """out = minuend - left @ right (row updates)."""
    width = uint64(out.shape[1])
    for i in range(out.shape[0]):
        for j in range(width):
            out[i, j] = minuend[i, j]
        for k in range(left.shape[1]):
            factor = left[i, k]
            if factor != 0.0:
                for j in range(width):
                    out[i, j] -= factor * right[k, j]


@njit(cache=True, fastmath=FAST)
def level_operators_into(Psi_u: np.ndarray, upper: np.ndarray, J_all: np.ndarray, level_ends: np.ndarray,
                         work: LevelWork, soften: bool) -> None:
    """The model part of Eq 33-45: what depends on the state but not on the references.

    Per level k (rows ``level_ends[k-1]:level_ends[k]``): ``J*_k Φ = J_k Ψ Uᵀ``, ``J*_k``
    (Eq 15, ``(J_k Ψ Uᵀ)(Φ + Z Zᵀ)⁻¹`` because ``Ψ Uᵀ Z = 0``, see ``contact_space``; ``upper``
    factors ``Φ + Z Zᵀ``), ``J*_{k|prec(k)}`` (Eq 36), Λ*, κ (Eq 45), the rank
    kept and ``J̄*ᵀ = Λ* J*_{k|prec(k)} Φ``; with ``soften``, the Λ* the forces use is softened along
    the directions the levels above took (``soft_inertia``).

    ``N*_prec(k) = I - Σ_{i<k} J̄*_i J*_{i|prec(i)}`` (Eq 43) is never formed: ``J*_k N*_prec(k)`` is
    ``J*_k - (J*_k J̄*_{<k}) J*_{<k|prec}`` over the rows above, and likewise ``J*_{k|prec(k)} Φ`` is
    ``J*_k Φ - (J*_k J̄*_{<k}) J*_{<k|prec} Φ``: a level costs products with its own rows and those
    above it, not with n x n matrices.
    """
    nonzero_columns_into(J_all, work.columns, work.counts)
    sparse_product_into(J_all, work.columns, work.counts, Psi_u, 0, work.J_star_phi)  # J Ψ Uᵀ = J_k A⁻¹ (U N_s)ᵀ
    cholesky_solve_rows_into(upper, work.J_star_phi, work.J_star, work.transposed)  # Eq 15: J_k UN̄_s
    start = 0
    for k in range(level_ends.shape[0]):
        end = level_ends[k]
        rows = end - start
        J_star = work.J_star[start:end]
        J_prec = work.J_prec[start:end]
        J_prec_phi = work.J_prec_phi[start:end]
        if k == 0:  # N*_prec(0) = I
            copy_matrix(J_star, J_prec)
            copy_matrix(work.J_star_phi[start:end], J_prec_phi)
        else:  # Eq 36 with Eq 43
            coupling = block(work.coupling, rows, start)
            product_transposed_into(J_star, work.Jbar_T[:start], coupling)
            _subtract_product(J_star, coupling, work.J_prec[:start], J_prec)
            _subtract_product(work.J_star_phi[start:end], coupling, work.J_prec_phi[:start], J_prec_phi)
        scale = frobenius_product(J_star, J_star)
        kappa = condition_number(J_prec, SINGULAR_CUTOFF * scale, square(work.square[0], rows))  # Eq 45
        inverse_inertia = square(work.square[1], rows)
        product_transposed_into(J_prec_phi, J_prec, inverse_inertia)
        inertia = square(work.inertias[k], rows)
        rank = rows
        ok = kappa < CHOLESKY_CONDITION_LIMIT and cholesky_inverse_into(
            inverse_inertia, inertia, square(work.square[2], rows), square(work.square[3], rows))
        softened = soften and k > 0  # the force's Λ* along directions the levels above took (J̄* keeps the exact one)
        own = frobenius_product(work.J_star_phi[start:end], J_star) if softened or not ok else 0.0  # tr(J*_k Φ J*_kᵀ)
        if not ok:  # near a singularity: drop the lost directions
            truncated, rank = psd_pseudo_inverse(inverse_inertia.copy(), TRUNCATION * own)
            copy_matrix(truncated, inertia)
        product_into(inertia, J_prec_phi, work.Jbar_T[start:end])  # J̄*ᵀ = Λ* J*_{k|prec(k)} Φ (Φ, Λ* symmetric)
        if softened:
            soften_lost_directions_into(own, inverse_inertia, inertia, not ok, square(work.square[0], rows),
                                        square(work.square[2], rows))
        work.kappas[k] = kappa
        work.ranks[k] = rank
        start = end


@njit(cache=True, fastmath=FAST)
def level_torques_into(work: LevelWork, Phi: np.ndarray, upper: np.ndarray, Z: np.ndarray,
                       acc0: np.ndarray, stack: StackArrays, use_posture: bool, torques: np.ndarray,
                       forces: np.ndarray, level_torques: np.ndarray) -> None:
    """The reference part of Eq 33-43 given ``level_operators_into``: forces, torques per level
    and in total, then the residual posture (Eq 35) if ``use_posture``. ``Z``: the orthonormal rows
    spanning null(Φ) (``contact_space``)."""
    J_all, drift_all, reference_all = stack.jacobian, stack.drift, stack.reference
    n = uint64(torques.shape[0])
    for r in range(J_all.shape[0]):  # ẍ_{k,0} = J_k ϑ̇_0 + J̇_k v
        total = drift_all[r]
        for t in range(work.counts[r]):
            j = work.columns[r, t]
            total += J_all[r, j] * acc0[j]
        work.free_acceleration[r] = total
    for j in range(n):
        torques[j] = 0.0
    start = 0
    for k in range(stack.level_ends.shape[0]):
        end = stack.level_ends[k]
        rows = end - start
        force = forces[start:end]
        if stack.force_control[k]:
            copy_vector(reference_all[start:end], force)  # Eq 42
        else:  # Eq 38-40
            residual = work.rows[start:end]
            for i in range(rows):
                coupled = 0.0
                for j in range(n):
                    coupled += work.J_star_phi[start + i, j] * torques[j]
                residual[i] = reference_all[start + i] - work.free_acceleration[start + i] - coupled
            inertia = square(work.inertias[k], rows)
            for i in range(rows):
                total = 0.0
                for c in range(rows):
                    total += inertia[i, c] * residual[c]
                force[i] = total
        level_torque = level_torques[k]
        for j in range(n):
            level_torque[j] = 0.0
        for i in range(rows):  # Eq 37
            value = force[i]
            for j in range(n):
                level_torque[j] += value * work.J_prec[start + i, j]
        for j in range(n):
            torques[j] += level_torque[j]
        start = end
    if use_posture:  # Eq 35: N*_tᵀ Γ_posture with Γ_posture = Φ⁺ (a - q̈_0 - Φ Γ), Φ⁺ = (Φ + Z Zᵀ)⁻¹ - Z Zᵀ
        residual, posture = work.residual[0:1], work.residual[1:2]
        symmetric_product_vector_into(Phi, torques, posture[0])
        for j in range(n):
            residual[0, j] = stack.posture_reference[j] - acc0[uint64(6) + j] - posture[0, j]
        cholesky_solve_rows_into(upper, residual, posture, work.transposed)
        for c in range(Z.shape[0]):
            along = 0.0
            for j in range(n):
                along += Z[c, j] * residual[0, j]
            for j in range(n):
                posture[0, j] -= along * Z[c, j]
        for j in range(n):
            torques[j] += posture[0, j]
        for r in range(J_all.shape[0]):  # N*_tᵀ = I - Σ_k J*_{k|prec(k)}ᵀ J̄*ᵀ (Eq 43)
            along = 0.0
            for j in range(n):
                along += work.Jbar_T[r, j] * posture[0, j]
            for j in range(n):
                torques[j] -= along * work.J_prec[r, j]


def level_results(levels: list[TaskLevel], forces: np.ndarray, level_torques: np.ndarray, kappas: np.ndarray,
                  ranks: np.ndarray) -> list[LevelResult]:
    """Per-level diagnostics from the recursion's outputs."""
    results = []
    start = 0
    for level, torque, kappa, rank in zip(levels, level_torques, kappas.tolist(), ranks.tolist()):
        end = start + level.jacobian.shape[0]
        results.append(LevelResult(level.name, end - start, kappa, rank, forces[start:end], torque))
        start = end
    return results


@njit(cache=True)
def _recursion(Psi_u: np.ndarray, upper: np.ndarray, Z: np.ndarray, acc0: np.ndarray,
               stack_floats: np.ndarray, stack_ints: np.ndarray, stack_table: np.ndarray, floats: np.ndarray,
               ints: np.ndarray, table: np.ndarray, use_posture: bool, soften: bool) -> None:
    """``level_operators_into`` then ``level_torques_into`` on a buffer of a ``LevelWork`` and a
    ``_Solution`` (``prioritized_torques``)."""
    stack = stack_views(stack_floats, stack_ints, stack_table)
    work = level_views(floats, ints, table, 0)
    level_operators_into(Psi_u, upper, stack.jacobian, stack.level_ends, work, soften)
    level_torques_into(work, Psi_u[6:], upper, Z, acc0, stack, use_posture, vector(floats, table, LEVEL_FIELDS),
                       vector(floats, table, LEVEL_FIELDS + 1), matrix(floats, table, LEVEL_FIELDS + 2))


class _Solution(NamedTuple):
    """What ``prioritized_torques`` returns, in its buffer after the ``LevelWork``."""

    torques: np.ndarray  # (n,)
    forces: np.ndarray  # (m,)
    level_torques: np.ndarray  # (levels, n)


def prioritized_torques(
    space: ContactSpace,
    levels: list[TaskLevel],
    posture_reference: np.ndarray | None = None,
    soften: bool = False,
) -> PrioritizedSolution:
    """Torques of Eq 35 for the levels in priority order (first = highest), at the operators of
    ``space`` (new arrays: for tests and diagnostics; the engine keeps its own); ``soften``: with
    the forces softened along the directions the levels above took (``soft_inertia``)."""
    operators, solution = _solve(space, levels, posture_reference, soften)
    return PrioritizedSolution(torques=solution.torques.copy(),
                               levels=level_results(levels, solution.forces.copy(), solution.level_torques.copy(),
                                                    operators.kappas.copy(), operators.ranks.copy()))


def _solve(space: ContactSpace, levels: list[TaskLevel], posture_reference: np.ndarray | None,
           soften: bool = False) -> tuple[LevelWork, _Solution]:
    """The recursion of Eq 33-45 on new arrays: the level operators and the solution."""
    rows = [level.jacobian.shape[0] for level in levels]
    nv = space.Psi_u.shape[0]
    stack = stack_arrays(rows, [level.force_control for level in levels], nv)
    arrays = stack.views[StackArrays]
    stack_into(levels, arrays)
    if posture_reference is not None:
        arrays.posture_reference[:] = posture_reference
    n = nv - 6
    work = WorkArrays((LevelWork, level_work_shapes(rows, nv)),
                      (_Solution, {"torques": (float, (n,)), "forces": (float, (sum(rows),)),
                                   "level_torques": (float, (len(rows), n))}))
    _recursion(space.Psi_u, space.Phi_tilde_factor, np.ascontiguousarray(space.Z.T), space.free_acceleration,
               *stack.arrays, *work.arrays, posture_reference is not None, soften)
    return work.views[LevelWork], work.views[_Solution]


def singular_directions(space: ContactSpace, levels: list[TaskLevel], index: int) -> tuple[np.ndarray, np.ndarray]:
    """The singular values of ``J*_{k|prec(k)}`` (Eq 36) for level ``index`` of ``levels`` (in
    priority order, as the engine solved them), largest first, and its singular directions in
    task space: the columns of ``U`` in ``J*_{k|prec(k)} = U Σ Vᵀ`` (the right singular vectors
    of ``J*ᵀ``), one per task coordinate of the level, in the order of the values.

    A motion the higher levels leave free (``δϑ = N*_prec(k) δ``) moves the task by
    ``J*_{k|prec(k)} δ``: along the direction of a singular value ``σ_i`` by at most ``σ_i |δ|``. The
    directions of the smallest values are the uncontrollable space of seed Fig. 10; their ratio
    to the largest is ``1/κ`` (Eq 45). Computed on request (an SVD of a few rows), not every tick.
    """
    operators, _ = _solve(space, levels[: index + 1], None)
    start = sum(level.jacobian.shape[0] for level in levels[:index])
    directions, values, _ = np.linalg.svd(operators.J_prec[start:], full_matrices=False)
    return values, directions
