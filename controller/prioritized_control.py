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
* feasibility ``κ(J*_{k|prec(k)}) = σ_max / σ_min`` (Eq 45).

The residual posture is ``N*_tᵀ Γ_posture`` (Eq 35) with ``Γ_posture = Φ⁺ (a_posture - q̈_0 - Φ Γ)``:
the joint-space analogue of Eq 38 (joint "task" Jacobian U, so ``J* Φ = Φ`` and ``Λ* = Φ⁺``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from controller.contact_space import ContactSpace
from controller.linalg import NotPositiveDefinite, psd_pseudo_inverse, spd_inverse, symmetric_eigenvalues

#: Eigenvalues of Λ*⁻¹ below this fraction of the largest are treated as lost directions.
SINGULAR_CUTOFF = 1e-9
#: Above this κ (Eq 45) a level is inverted with eigenvalue truncation instead of Cholesky.
CHOLESKY_CONDITION_LIMIT = 1e4


@dataclass
class TaskLevel:
    """One priority level: stacked task rows and what to do with them."""

    jacobian: np.ndarray  # (m, nv)
    drift: np.ndarray  # (m,) J̇ v
    reference: np.ndarray  # (m,) a_ref, or the operational force when ``force_control``
    force_control: bool = False
    name: str = ""


@dataclass
class LevelResult:
    """Diagnostics of one level after the recursion."""

    name: str
    dim: int
    condition_number: float  # κ(J*_{k|prec(k)}), Eq 45; inf when a direction is lost
    rank: int
    force: np.ndarray  # F_{k|prec(k)}
    torque: np.ndarray  # Γ_{k|prec(k)}


@dataclass
class PrioritizedSolution:
    torques: np.ndarray  # Σ_k Γ_{k|prec(k)} + N*_tᵀ Γ_posture (Eq 35)
    levels: list[LevelResult] = field(default_factory=list)
    residual_null_space: np.ndarray | None = None  # N*_t
    posture_torque: np.ndarray | None = None


def condition_number(jacobian: np.ndarray) -> float:
    """κ = σ_1 / σ_dim of a (m, n) Jacobian with m <= n (Eq 45), from its m x m Gram matrix."""
    eig = symmetric_eigenvalues(jacobian @ jacobian.T)
    if eig[-1] <= 0.0 or eig[0] <= SINGULAR_CUTOFF * eig[-1]:
        return float("inf")
    return float(np.sqrt(eig[-1] / eig[0]))


def level_inertia(inverse_inertia: np.ndarray, kappa: float) -> tuple[np.ndarray, int]:
    """Λ* from Λ*⁻¹: Cholesky when well conditioned, eigenvalue truncation near singularity."""
    if kappa < CHOLESKY_CONDITION_LIMIT:
        try:
            return spd_inverse(inverse_inertia), inverse_inertia.shape[0]
        except NotPositiveDefinite:
            pass
    return psd_pseudo_inverse(inverse_inertia, SINGULAR_CUTOFF)


def prioritized_torques(
    space: ContactSpace,
    levels: list[TaskLevel],
    posture_reference: np.ndarray | None = None,
) -> PrioritizedSolution:
    """Torques of Eq 35 for the levels in priority order (first = highest)."""
    Phi = space.Phi
    n = Phi.shape[0]
    torques = np.zeros(n)
    solution = PrioritizedSolution(torques=torques)
    null_space: np.ndarray | None = None  # N*_prec(k); None stands for the identity
    acc0 = space.free_acceleration
    if levels:  # all levels' products at once: fewer, larger matrix products
        J_all = np.vstack([level.jacobian for level in levels])
        J_star_all = J_all @ space.UNs_bar  # Eq 15
        J_star_phi_all = J_all @ space.Psi[:, 6:]  # J*_k Φ = J_k A⁻¹ (U N_s)ᵀ
        free_acc_all = J_all @ acc0
    row = 0

    for level in levels:
        J = level.jacobian
        rows = slice(row, row + J.shape[0])
        row += J.shape[0]
        J_star = J_star_all[rows]
        J_star_phi = J_star_phi_all[rows]
        J_prec = J_star if null_space is None else J_star @ null_space  # Eq 36
        J_prec_phi = J_prec @ Phi
        kappa = condition_number(J_prec)  # Eq 45
        Lambda, rank = level_inertia(J_prec_phi @ J_prec.T, kappa)
        if level.force_control:
            force = level.reference  # Eq 42
        else:
            free_task_acc = free_acc_all[rows] + level.drift
            force = Lambda @ (level.reference - free_task_acc - J_star_phi @ torques)  # Eq 38
        level_torque = J_prec.T @ force  # Eq 37
        torques += level_torque
        Jbar = J_prec_phi.T @ Lambda
        null_space = (np.eye(n) - Jbar @ J_prec) if null_space is None else null_space - Jbar @ J_prec  # Eq 43
        solution.levels.append(
            LevelResult(
                name=level.name,
                dim=J.shape[0],
                condition_number=kappa,
                rank=rank,
                force=force,
                torque=level_torque,
            )
        )

    residual = np.eye(n) if null_space is None else null_space
    solution.residual_null_space = residual
    if posture_reference is not None:
        posture_force = space.Phi_pinv @ (posture_reference - acc0[6:] - Phi @ torques)
        posture_torque = residual.T @ posture_force
        torques += posture_torque
        solution.posture_torque = posture_torque
    return solution
