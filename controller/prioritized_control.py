"""Strictly prioritized whole-body torques (seed Eq 33-45), no QP.

Each priority level stacks the rows of one or more tasks: Jacobian ``J_k`` (rows over the
generalized velocities), drift ``J̇_k v`` and either a reference acceleration ``a_ref`` (motion,
Corollary 1) or a commanded operational force (force control, Corollary 2). Working in the
n-dimensional space of constrained joint velocities, level k gets

* ``J*_k = J_k UN̄_s`` (Eq 15) and ``J*_{k|prec(k)} = J*_k N*_{prec(k)}`` (Eq 36);
* ``Λ*_{k|prec(k)} = (J*_{k|prec(k)} Φ J*_{k|prec(k)}ᵀ)⁻¹``;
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

The kernels write into preallocated arrays (``LevelWork``, ``StackArrays``; see ``work_arrays``).
``(Φ + Z Zᵀ)⁻¹`` is never formed: the contact space gives its Cholesky factor, and ``J*`` comes
from one forward and one backward substitution per row.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit, uint64

from wbosc.controller.contact_space import ContactSpace
from wbosc.controller.linalg import (
    FAST,
    cholesky_inverse_into,
    cholesky_solve_rows_into,
    condition_number,
    copy_matrix,
    copy_vector,
    nonzero_columns_into,
    product_into,
    product_transposed_into,
    psd_pseudo_inverse,
    sparse_product_into,
    symmetric_product_vector_into,
)
from wbosc.controller.work_arrays import WorkArrays, block, int_matrix, int_vector, matrix, square, vector

#: A direction of J*_{k|prec(k)} is lost when its σ² falls below this fraction of the task's own
#: unprojected scale trace(J*_k J*_kᵀ): higher levels took it (κ = ∞).
SINGULAR_CUTOFF = 1e-9
#: Above this κ (Eq 45) a level is inverted with eigenvalue truncation instead of Cholesky,
#: dropping the directions of Λ*⁻¹ weaker than this fraction of trace(J*_k Φ J*_kᵀ).
CHOLESKY_CONDITION_LIMIT = 1e4
TRUNCATION = 1e-8


@dataclass
class TaskLevel:
    """One priority level: stacked task rows and what to do with them."""

    jacobian: np.ndarray  # (m, nv)
    drift: np.ndarray  # (m,) J̇ v
    reference: np.ndarray  # (m,) a_ref, or the operational force when ``force_control``
    force_control: bool = False
    name: str = ""
    #: rows are lower bounds ẍ >= a_ref (a repulsion field): the level is enforced only when the
    #: motion the other levels produce would violate them, row by row (see controller.one_sided)
    one_sided: bool = False
    #: per row, how far it is blended in (0..1; None: every row fully there, as the seed has it).
    #: A row at weight w < 1 is given ``w a_ref + (1 - w) ẍ_free``, ẍ_free its acceleration under
    #: the torques of the stack without it and the rows blended no further than it
    #: (``WholeBodyController._blend_rows``), so that the torques are ``w Γ_with + (1 - w)
    #: Γ_without``: a row added or removed over a ramp of w causes no torque step (a joint lock
    #: engaging, ``JointLimitsTask``)
    activation: np.ndarray | None = None
    #: filled by the engine for the rows it blends (``activation`` < 1; the others are left as they
    #: are): each one's ẍ_free, what the row would do released
    free_acceleration: np.ndarray | None = None

    def rows(self, mask: np.ndarray) -> TaskLevel:
        """The level reduced to the rows of ``mask`` (its enforced one-sided rows, the rows above a
        blending weight), named after them: operator caches keyed by level names tell row sets apart."""
        return TaskLevel(self.jacobian[mask], self.drift[mask], self.reference[mask], self.force_control,
                         f"{self.name}{np.flatnonzero(mask).tolist()}", one_sided=self.one_sided)


@dataclass(slots=True)
class LevelResult:
    """Diagnostics of one level after the recursion."""

    name: str
    dim: int
    condition_number: float  # κ(J*_{k|prec(k)}), Eq 45; inf when a direction is lost
    rank: int
    force: np.ndarray  # F_{k|prec(k)}
    torque: np.ndarray  # Γ_{k|prec(k)}
    active: bool = True  # False for a one-sided level whose bounds held without it


@dataclass
class PrioritizedSolution:
    torques: np.ndarray  # Σ_k Γ_{k|prec(k)} + N*_tᵀ Γ_posture (Eq 35)
    levels: list[LevelResult] = field(default_factory=list)


class StackArrays(NamedTuple):
    """Every level's rows stacked in priority order, and the residual posture's reference."""

    jacobian: np.ndarray  # (m, nv)
    drift: np.ndarray  # (m,) J̇ v
    reference: np.ndarray  # (m,) a_ref or forces
    posture_reference: np.ndarray  # (n,) joint accelerations of the residual posture (Eq 35)
    level_ends: np.ndarray  # (levels,) int: one past each level's last row
    force_control: np.ndarray  # (levels,) int: 1 for a force-controlled level (Eq 42)


def stack_arrays(rows: Sequence[int], force_control: Sequence[bool], nv: int) -> WorkArrays:
    """Zeroed ``StackArrays`` for levels of these row counts, in priority order."""
    levels, m = len(rows), int(sum(rows))
    work = WorkArrays((StackArrays, {"jacobian": (float, (m, nv)), "drift": (float, (m,)), "reference": (float, (m,)),
                                     "posture_reference": (float, (nv - 6,)), "level_ends": (int, (levels,)),
                                     "force_control": (int, (levels,))}))
    views = work.views[StackArrays]
    views.level_ends[:] = np.cumsum(rows, dtype=np.int64)
    views.force_control[:] = np.asarray(force_control, dtype=np.int64)
    return work


@njit(cache=True)
def stack_views(floats: np.ndarray, ints: np.ndarray, table: np.ndarray) -> StackArrays:
    """``StackArrays`` of a ``stack_arrays`` buffer."""
    return StackArrays(matrix(floats, table, 0), vector(floats, table, 1), vector(floats, table, 2),
                       vector(floats, table, 3), int_vector(ints, table, 4), int_vector(ints, table, 5))


class LevelWork(NamedTuple):
    """The level operators of a stack (``level_operators_into``), its recursion's outputs
    (``level_torques_into``) and their scratch; ``widest``: the most rows of one level."""

    J_star_phi: np.ndarray  # (m, n) J*_k Φ = J_k Ψ Uᵀ
    J_star: np.ndarray  # (m, n) Eq 15
    J_prec: np.ndarray  # (m, n) J*_{k|prec(k)}, Eq 36
    J_prec_phi: np.ndarray  # (m, n) J*_{k|prec(k)} Φ
    Jbar_T: np.ndarray  # (m, n) J̄*_{k|prec(k)}ᵀ = Λ* J*_{k|prec(k)} Φ
    inertias: np.ndarray  # (levels, widest²) Λ*_{k|prec(k)}, row-major rows × rows
    kappas: np.ndarray  # (levels,) κ, Eq 45
    free_acceleration: np.ndarray  # (m,) ẍ_{k,0} = J_k ϑ̇_0 + J̇_k v
    coupling: np.ndarray  # (widest · m,) scratch: J*_k J̄*_{<k}
    square: np.ndarray  # (4, widest²) scratch
    residual: np.ndarray  # (2, n) scratch: the posture's residual and torque
    rows: np.ndarray  # (m,) scratch
    transposed: np.ndarray  # (n · max(m, 1),) scratch: the right-hand sides of a solve, by column
    columns: np.ndarray  # (m, nv) int: the nonzero columns of each stacked row
    counts: np.ndarray  # (m,) int
    ranks: np.ndarray  # (levels,) int: directions kept


#: Table rows of a ``LevelWork`` (a buffer's next record starts after them).
LEVEL_FIELDS = len(LevelWork._fields)


def level_work_shapes(rows: Sequence[int], nv: int) -> dict[str, tuple[type, tuple[int, ...]]]:
    """The ``LevelWork`` layout of levels with these row counts."""
    levels, m, n = len(rows), int(sum(rows)), nv - 6
    widest = max(rows, default=0)
    square = widest * widest
    return {"J_star_phi": (float, (m, n)), "J_star": (float, (m, n)), "J_prec": (float, (m, n)),
            "J_prec_phi": (float, (m, n)), "Jbar_T": (float, (m, n)), "inertias": (float, (levels, square)),
            "kappas": (float, (levels,)), "free_acceleration": (float, (m,)), "coupling": (float, (widest * m,)),
            "square": (float, (4, square)), "residual": (float, (2, n)), "rows": (float, (m,)),
            "transposed": (float, (n * max(m, 1),)),
            "columns": (int, (m, nv)), "counts": (int, (m,)), "ranks": (int, (levels,))}


@njit(cache=True)
def level_views(floats: np.ndarray, ints: np.ndarray, table: np.ndarray, base: int) -> LevelWork:
    """``LevelWork`` of a buffer whose table holds it from row ``base``."""
    return LevelWork(matrix(floats, table, base), matrix(floats, table, base + 1), matrix(floats, table, base + 2),
                     matrix(floats, table, base + 3), matrix(floats, table, base + 4), matrix(floats, table, base + 5),
                     vector(floats, table, base + 6), vector(floats, table, base + 7), vector(floats, table, base + 8),
                     matrix(floats, table, base + 9), matrix(floats, table, base + 10),
                     vector(floats, table, base + 11), vector(floats, table, base + 12),
                     int_matrix(ints, table, base + 13), int_vector(ints, table, base + 14),
                     int_vector(ints, table, base + 15))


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
                         work: LevelWork) -> None:
    """The model part of Eq 33-45: what depends on the state but not on the references.

    Per level k (rows ``level_ends[k-1]:level_ends[k]``): ``J*_k Φ = J_k Ψ Uᵀ``, ``J*_k``
    (Eq 15, ``(J_k Ψ Uᵀ)(Φ + Z Zᵀ)⁻¹`` because ``Ψ Uᵀ Z = 0``, see ``contact_space``; ``upper``
    factors ``Φ + Z Zᵀ``), ``J*_{k|prec(k)}`` (Eq 36), Λ*, κ (Eq 45), the rank
    kept and ``J̄*ᵀ = Λ* J*_{k|prec(k)} Φ``.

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
        scale = 0.0
        for i in range(rows):
            for j in range(uint64(J_star.shape[1])):
                scale += J_star[i, j] * J_star[i, j]
        kappa = condition_number(J_prec, SINGULAR_CUTOFF * scale, square(work.square[0], rows))  # Eq 45
        inverse_inertia = square(work.square[1], rows)
        product_transposed_into(J_prec_phi, J_prec, inverse_inertia)
        inertia = square(work.inertias[k], rows)
        rank = rows
        ok = kappa < CHOLESKY_CONDITION_LIMIT and cholesky_inverse_into(
            inverse_inertia, inertia, square(work.square[2], rows), square(work.square[3], rows))
        if not ok:  # near a singularity: drop the lost directions
            trace = 0.0
            for i in range(rows):
                for j in range(uint64(J_star.shape[1])):
                    trace += work.J_star_phi[start + i, j] * J_star[i, j]
            truncated, rank = psd_pseudo_inverse(inverse_inertia.copy(), TRUNCATION * trace)
            copy_matrix(truncated, inertia)
        product_into(inertia, J_prec_phi, work.Jbar_T[start:end])  # J̄*ᵀ = Λ* J*_{k|prec(k)} Φ (Φ, Λ* symmetric)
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


@dataclass(eq=False)
class LevelStack:
    """Priority levels whose rows are kept stacked: ``levels`` are views of blocks of the arrays
    (``StackArrays``), which their tasks rewrite every tick (``Task.evaluate_into``), so that a
    tick allocates and stacks nothing. The engine takes the arrays as they are (and keeps its
    work arrays for them by the stack itself: compared by identity)."""

    levels: list[TaskLevel]
    work: WorkArrays  # ``stack_arrays``

    @property
    def arrays(self) -> StackArrays:
        return self.work.views[StackArrays]

    @property
    def jacobian(self) -> np.ndarray:
        return self.arrays.jacobian

    @property
    def level_ends(self) -> np.ndarray:
        return self.arrays.level_ends

    def stacked(self, n: int, posture_reference: np.ndarray | None) -> tuple:
        """The arrays ``stack_levels`` returns for these levels."""
        arrays = self.arrays
        return (arrays.jacobian, arrays.drift, arrays.reference, arrays.level_ends,
                arrays.force_control.astype(np.bool_), *_posture_arrays(n, posture_reference))


def level_stack(shapes: list[tuple[str, int, bool]], nv: int) -> LevelStack:
    """A zeroed ``LevelStack`` for levels of (name, rows, force control), in priority order."""
    work = stack_arrays([rows for _, rows, _ in shapes], [force for _, _, force in shapes], nv)
    arrays = work.views[StackArrays]
    levels = []
    for (name, rows, force_control), end in zip(shapes, arrays.level_ends.tolist()):
        block = slice(end - rows, end)
        levels.append(TaskLevel(arrays.jacobian[block], arrays.drift[block], arrays.reference[block],
                                force_control=force_control, name=name))
    return LevelStack(levels, work)


def stack_into(levels: list[TaskLevel], arrays: StackArrays) -> None:
    """Copy the levels' rows into ``arrays`` (``stack_arrays`` of their row counts)."""
    start = 0
    for level in levels:
        end = start + level.jacobian.shape[0]
        arrays.jacobian[start:end] = level.jacobian
        arrays.drift[start:end] = level.drift
        arrays.reference[start:end] = level.reference
        start = end


def _posture_arrays(n: int, posture_reference: np.ndarray | None) -> tuple[np.ndarray, bool]:
    """The posture reference as the kernels take it (zeros and False without a posture)."""
    if posture_reference is None:
        return np.zeros(n), False
    return np.asarray(posture_reference, dtype=float), True


def stack_levels(levels: list[TaskLevel], nv: int, n: int, posture_reference: np.ndarray | None) -> tuple:
    """The levels' stacked rows, level ends, force flags and posture reference (new arrays)."""
    jacobians, drifts, references, ends, force_control = [], [], [], [], []
    rows = 0
    for level in levels:
        jacobians.append(level.jacobian)
        drifts.append(level.drift)
        references.append(level.reference)
        rows += level.jacobian.shape[0]
        ends.append(rows)
        force_control.append(level.force_control)
    if levels:
        J_all, drift_all, reference_all = np.concatenate(jacobians), np.concatenate(drifts), np.concatenate(references)
    else:
        J_all, drift_all, reference_all = np.zeros((0, nv)), np.zeros(0), np.zeros(0)
    return (J_all, drift_all, reference_all, np.array(ends, dtype=np.int64), np.array(force_control, dtype=np.bool_),
            *_posture_arrays(n, posture_reference))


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
               ints: np.ndarray, table: np.ndarray, use_posture: bool) -> None:
    """``level_operators_into`` then ``level_torques_into`` on a buffer of a ``LevelWork`` and a
    ``_Solution`` (``prioritized_torques``)."""
    stack = stack_views(stack_floats, stack_ints, stack_table)
    work = level_views(floats, ints, table, 0)
    level_operators_into(Psi_u, upper, stack.jacobian, stack.level_ends, work)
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
) -> PrioritizedSolution:
    """Torques of Eq 35 for the levels in priority order (first = highest), at the operators of
    ``space`` (new arrays: for tests and diagnostics; the engine keeps its own)."""
    operators, solution = _solve(space, levels, posture_reference)
    return PrioritizedSolution(torques=solution.torques.copy(),
                               levels=level_results(levels, solution.forces.copy(), solution.level_torques.copy(),
                                                    operators.kappas.copy(), operators.ranks.copy()))


def _solve(space: ContactSpace, levels: list[TaskLevel],
           posture_reference: np.ndarray | None) -> tuple[LevelWork, _Solution]:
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
               *stack.arrays, *work.arrays, posture_reference is not None)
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
