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
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from wbosc.controller.contact_space import ContactSpace
from wbosc.controller.linalg import cholesky_inverse, condition_number, psd_pseudo_inverse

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


@njit(cache=True)
def level_operators(Psi_u, Phi, Phi_tilde_inv, J_all, level_ends):
    """The model part of Eq 33-45: what depends on the state but not on the references.

    Per level k (rows ``level_ends[k-1]:level_ends[k]`` of the outputs): ``J*_k Φ = J_k Ψ Uᵀ``,
    ``J*_{k|prec(k)}`` (Eq 36), ``Λ*_{k|prec(k)}`` (in ``inertias[k]``, top-left block), κ (Eq 45),
    the rank kept and ``J̄*_{k|prec(k)}ᵀ = Λ* J*_{k|prec(k)} Φ``.
    ``J*_k = (J_k Ψ Uᵀ)(Φ + Z Zᵀ)⁻¹`` because ``Ψ Uᵀ Z = 0`` (see ``contact_space``).
    ``N*_prec(k) = I - Σ_{i<k} J̄*_i J*_{i|prec(i)}`` (Eq 43) is never formed: ``J*_k N*_prec(k)``
    is ``J*_k - (J*_k J̄*_{<k}) J*_{<k|prec}`` over the rows above, so a level costs products with
    its own rows and those above it, not with n x n matrices.
    """
    levels = level_ends.shape[0]
    J_star_phi_all = J_all @ Psi_u  # J*_k Φ = J_k A⁻¹ (U N_s)ᵀ = J_k Ψ Uᵀ
    J_star_all = J_star_phi_all @ Phi_tilde_inv  # Eq 15: J_k UN̄_s
    J_prec_all = np.empty_like(J_star_all)
    Jbar_T_all = np.zeros_like(J_star_all)  # J̄*_{k|prec(k)}ᵀ, rows as J_all's
    widest = 0
    start = 0
    for k in range(levels):
        widest = max(widest, level_ends[k] - start)
        start = level_ends[k]
    inertias = np.zeros((levels, widest, widest))
    kappas = np.zeros(levels)
    ranks = np.zeros(levels, dtype=np.int64)
    start = 0
    for k in range(levels):
        end = level_ends[k]
        J_star = J_star_all[start:end]
        if k == 0:
            J_prec = J_star.copy()  # N*_prec(0) = I
        else:  # Eq 36 with Eq 43
            J_prec = J_star - (J_star @ Jbar_T_all[:start].T) @ J_prec_all[:start]
        J_prec_phi = J_prec @ Phi
        kappa = condition_number(J_prec, SINGULAR_CUTOFF * np.sum(J_star * J_star))  # Eq 45
        inverse_inertia = J_prec_phi @ J_prec.T
        ok = False
        if kappa < CHOLESKY_CONDITION_LIMIT:
            Lambda, ok = cholesky_inverse(inverse_inertia)
            rank = end - start
        if not ok:  # near a singularity: drop the lost directions
            Lambda, rank = psd_pseudo_inverse(inverse_inertia, TRUNCATION * np.sum(J_star_phi_all[start:end] * J_star))
        J_prec_all[start:end] = J_prec
        Jbar_T_all[start:end] = Lambda @ J_prec_phi  # J̄*ᵀ = Λ* J*_{k|prec(k)} Φ (Φ, Λ* symmetric)
        inertias[k, : end - start, : end - start] = Lambda
        kappas[k] = kappa
        ranks[k] = rank
        start = end
    return J_star_phi_all, J_prec_all, inertias, kappas, ranks, Jbar_T_all


@njit(cache=True)
def level_torques(operators, Phi, Phi_tilde_inv, Z, acc0, J_all, drift_all, reference_all, level_ends, force_control,
                  posture_reference, use_posture):
    """The reference part of Eq 33-43 given ``level_operators``: forces, torques per level and
    in total, then the residual posture (Eq 35); returns torques, forces, per-level torques."""
    J_star_phi_all, J_prec_all, inertias, _, _, Jbar_T_all = operators
    n = Phi.shape[0]
    levels = level_ends.shape[0]
    free_acc_all = J_all @ acc0 + drift_all  # ẍ_{k,0} = J_k ϑ̇_0 + J̇_k v
    torques = np.zeros(n)
    forces = np.zeros(J_all.shape[0])
    level_torques = np.zeros((levels, n))
    start = 0
    for k in range(levels):
        end = level_ends[k]
        if force_control[k]:
            force = reference_all[start:end].copy()  # Eq 42
        else:  # Eq 38-40
            m = end - start
            force = np.ascontiguousarray(inertias[k, :m, :m]) @ (
                reference_all[start:end] - free_acc_all[start:end] - J_star_phi_all[start:end] @ torques)
        level_torque = J_prec_all[start:end].T @ force  # Eq 37
        torques += level_torque
        forces[start:end] = force
        level_torques[k] = level_torque
        start = end
    if use_posture:  # Eq 35: N*_tᵀ Γ_posture with Γ_posture = Φ⁺ (a - q̈_0 - Φ Γ), Φ⁺ = (Φ + Z Zᵀ)⁻¹ - Z Zᵀ
        residual = posture_reference - acc0[6:] - Phi @ torques
        posture = Phi_tilde_inv @ residual - Z @ (Z.T @ residual)
        torques += posture - J_prec_all.T @ (Jbar_T_all @ posture)  # N*_tᵀ = I - Σ_k J*_{k|prec(k)}ᵀ J̄*ᵀ (Eq 43)
    return torques, forces, level_torques


@njit(cache=True)
def recursion_kernel(Psi_u, Phi, Phi_tilde_inv, Z, acc0, J_all, drift_all, reference_all, level_ends, force_control,
               posture_reference, use_posture):
    """Eq 33-45 over stacked level rows; returns torques, forces, per-level torques, κ, ranks."""
    operators = level_operators(Psi_u, Phi, Phi_tilde_inv, J_all, level_ends)
    torques, forces, per_level = level_torques(operators, Phi, Phi_tilde_inv, Z, acc0, J_all, drift_all, reference_all,
                                               level_ends, force_control, posture_reference, use_posture)
    return torques, forces, per_level, operators[3], operators[4]


@dataclass
class LevelStack:
    """Priority levels whose rows are kept stacked: ``levels`` are views of blocks of the arrays,
    which their tasks rewrite every tick (``Task.evaluate_into``), so that a tick allocates and
    stacks nothing. The engine takes the arrays as ``stack_levels`` would have built them."""

    levels: list[TaskLevel]
    jacobian: np.ndarray  # (m, nv): every level's rows, in priority order
    drift: np.ndarray  # (m,)
    reference: np.ndarray  # (m,)
    level_ends: np.ndarray  # (levels,) int64: one past each level's last row
    force_control: np.ndarray  # (levels,) bool

    def stacked(self, n: int, posture_reference: np.ndarray | None) -> tuple:
        """The arrays ``stack_levels`` returns for these levels."""
        return (self.jacobian, self.drift, self.reference, self.level_ends, self.force_control,
                *_posture_arrays(n, posture_reference))


def level_stack(shapes: list[tuple[str, int, bool]], nv: int) -> LevelStack:
    """A zeroed ``LevelStack`` for levels of (name, rows, force control), in priority order."""
    rows = [count for _, count, _ in shapes]
    ends = np.cumsum(rows, dtype=np.int64) if rows else np.zeros(0, dtype=np.int64)
    m = int(ends[-1]) if rows else 0
    jacobian, drift, reference = np.zeros((m, nv)), np.zeros(m), np.zeros(m)
    levels = []
    for (name, _, force_control), end, count in zip(shapes, ends.tolist(), rows):
        block = slice(end - count, end)
        levels.append(TaskLevel(jacobian[block], drift[block], reference[block], force_control=force_control,
                                name=name))
    return LevelStack(levels, jacobian, drift, reference, ends,
                      np.array([force_control for _, _, force_control in shapes], dtype=np.bool_))


def _posture_arrays(n: int, posture_reference: np.ndarray | None) -> tuple[np.ndarray, bool]:
    """The posture reference as the kernels take it (zeros and False without a posture)."""
    if posture_reference is None:
        return np.zeros(n), False
    return np.asarray(posture_reference, dtype=float), True


def stack_levels(levels: list[TaskLevel], nv: int, n: int, posture_reference: np.ndarray | None) -> tuple:
    """The arrays ``recursion_kernel`` takes after ``Psi``: stacked rows, level ends, force flags, posture."""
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


def level_results(levels: list[TaskLevel], recursion: tuple) -> list[LevelResult]:
    """Per-level diagnostics from the outputs of ``recursion_kernel``."""
    _, forces, level_torques, kappas, ranks = recursion
    results = []
    start = 0
    for level, torque, kappa, rank in zip(levels, level_torques, kappas.tolist(), ranks.tolist()):
        end = start + level.jacobian.shape[0]
        results.append(LevelResult(level.name, end - start, kappa, rank, forces[start:end], torque))
        start = end
    return results


def prioritized_torques(
    space: ContactSpace,
    levels: list[TaskLevel],
    posture_reference: np.ndarray | None = None,
) -> PrioritizedSolution:
    """Torques of Eq 35 for the levels in priority order (first = highest)."""
    stacked = stack_levels(levels, space.Psi_u.shape[0], space.Phi.shape[0], posture_reference)
    recursion = recursion_kernel(space.Psi_u, space.Phi, space.Phi_tilde_inv, space.Z, space.free_acceleration, *stacked)
    return PrioritizedSolution(torques=recursion[0], levels=level_results(levels, recursion))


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
    J_all, _, _, level_ends, _, _, _ = stack_levels(levels[: index + 1], space.Psi_u.shape[0], space.Phi.shape[0], None)
    prioritized = level_operators(space.Psi_u, space.Phi, space.Phi_tilde_inv, J_all, level_ends)[1]
    start = int(level_ends[index - 1]) if index else 0
    directions, values, _ = np.linalg.svd(prioritized[start:], full_matrices=False)
    return values, directions
