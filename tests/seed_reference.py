"""A dense reference of the prioritized whole-body torques, written straight from the seed.

Independent of ``wbosc.controller`` on purpose: its own Pinocchio data (``crba`` for A, ``nle``
for b + g), dense numpy inverses, SVD pseudo-inverses (``np.linalg.pinv``) and a KKT solve for
the contact-constrained accelerations. Nothing here is fast or clever; it is what the equations
say, so that the engine (compiled kernels, Cholesky, eigenvalue truncation, Φ⁺ from the base
columns of J_s) can be compared with it at random states.

* contact dynamics (Eq 3-7, 12): Λ_s = (J_s A⁻¹ J_sᵀ)⁺, J̄_s = A⁻¹ J_sᵀ Λ_s, N_s = I - J̄_s J_s,
  Φ = U N_s A⁻¹ (U N_s)ᵀ, UN̄_s = A⁻¹ (U N_s)ᵀ Φ⁺;
* per level (Eq 15, 36-40, 43): J* = J UN̄_s, J*_{k|prec} = J* N*_prec,
  Λ* = (J*_{k|prec} Φ J*_{k|prec}ᵀ)⁺, μ* + p* = Λ* (J A⁻¹ N_sᵀ (b + g) - J̇ v + J A⁻¹ J_sᵀ Λ_s J̇_s v),
  F = Λ* a_ref + μ* + p* - Λ* J A⁻¹ (U N_s)ᵀ Σ_{i<k} Γ_i (or F = the commanded force, Eq 42),
  Γ_k = J*_{k|prec}ᵀ F, N*_prec(k+1) = I - Σ_{i<=k} J̄*_i J*_i with J̄* = Φ J*ᵀ Λ*;
* posture (Eq 35): the joint-space task J = U by the same Eq 38, projected by N*_tᵀ;
* accelerations: [A J_sᵀ; J_s 0] [ϑ̇; F_r] = [Uᵀ Γ - (b + g); -J̇_s v] (Eq 3 and 5).

``lexicographic_accelerations`` is a second, metric-free reference for the levels: strict
priorities make each level's task acceleration the least-squares optimum over all contact-
consistent accelerations that keep the higher levels at theirs (a hierarchical least-squares
problem solved with SVD null spaces). It does not depend on the torque recursion at all.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Singular values below this fraction of a level's own scale count as lost (absorbed by higher
#: levels or the contacts). Test states must have a clear gap around it (see ``gaps``).
RCOND = 1e-8


@dataclass
class Dynamics:
    """Everything the reference needs at one state, from its own Pinocchio data."""

    A: np.ndarray
    h: np.ndarray  # b + g
    Js: np.ndarray
    dJs_v: np.ndarray
    v: np.ndarray


@dataclass
class Level:
    jacobian: np.ndarray
    drift: np.ndarray
    reference: np.ndarray
    force_control: bool = False


@dataclass
class ReferenceSolution:
    torques: np.ndarray
    level_torques: list[np.ndarray] = field(default_factory=list)
    ranks: list[int] = field(default_factory=list)
    kappas: list[float] = field(default_factory=list)
    #: per level, the singular values of J*_{k|prec} relative to the level's own scale σ(J*_k)_max
    relative_singular_values: list[np.ndarray] = field(default_factory=list)


def dynamics(model: pin.Model, q: np.ndarray, v: np.ndarray, contact_frames: list[tuple[str, int]]) -> Dynamics:
    """A, b + g, J_s and J̇_s v at (q, v); ``contact_frames`` = (frame name, rows 6 or 3)."""
    data = model.createData()
    A = pin.crba(model, data, q)
    A = np.triu(A) + np.triu(A, 1).T
    h = pin.nonLinearEffects(model, data, q, v).copy()
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    rows, drifts = [], []
    for name, dim in contact_frames:
        frame = model.getFrameId(name)
        rows.append(pin.getFrameJacobian(model, data, frame, _LWA)[:dim])
        drifts.append(pin.getFrameClassicalAcceleration(model, data, frame, _LWA).vector[:dim])
    return Dynamics(A, h, np.vstack(rows), np.concatenate(drifts), v.copy())


def _pinv(matrix: np.ndarray, scale: float) -> np.ndarray:
    """SVD pseudo-inverse dropping singular values below RCOND · scale."""
    u, s, vt = np.linalg.svd(matrix, full_matrices=False)
    keep = s > RCOND * scale
    return (vt[keep].T / s[keep]) @ u[:, keep].T


def contact_operators(d: Dynamics) -> dict[str, np.ndarray]:
    Ainv = np.linalg.inv(d.A)
    nv = d.A.shape[0]
    Lambda_s = np.linalg.pinv(d.Js @ Ainv @ d.Js.T)
    Jbar_s = Ainv @ d.Js.T @ Lambda_s
    Ns = np.eye(nv) - Jbar_s @ d.Js
    UNs = Ns[6:]
    Phi = UNs @ Ainv @ UNs.T
    Phi_pinv = np.linalg.pinv(Phi, rcond=1e-10, hermitian=False)
    return {"Ainv": Ainv, "Lambda_s": Lambda_s, "Jbar_s": Jbar_s, "Ns": Ns, "UNs": UNs, "Phi": Phi,
            "Phi_pinv": Phi_pinv, "UNs_bar": Ainv @ UNs.T @ Phi_pinv}


def constrained_acceleration(d: Dynamics, torques: np.ndarray) -> np.ndarray:
    """ϑ̇ from the KKT system of Eq 3 with the contact constraint of Eq 5."""
    nv, ns = d.A.shape[0], d.Js.shape[0]
    kkt = np.block([[d.A, d.Js.T], [d.Js, np.zeros((ns, ns))]])
    generalized = -d.h.copy()
    generalized[6:] += torques
    solution = np.linalg.lstsq(kkt, np.concatenate([generalized, -d.dJs_v]), rcond=None)[0]
    return solution[:nv]


def prioritized_torques(d: Dynamics, levels: list[Level], posture_reference: np.ndarray | None) -> ReferenceSolution:
    """Eq 33-43 and 35, level by level, as written in the seed (see the module docstring)."""
    ops = contact_operators(d)
    Ainv, Ns, UNs, Phi, UNs_bar = ops["Ainv"], ops["Ns"], ops["UNs"], ops["Phi"], ops["UNs_bar"]
    n = Phi.shape[0]
    # μ* + p* of Eq 39-40 without the Λ* in front: J A⁻¹ N_sᵀ (b + g) - J̇ v + J A⁻¹ J_sᵀ Λ_s J̇_s v
    contact_term = Ainv @ d.Js.T @ ops["Lambda_s"] @ d.dJs_v
    torques = np.zeros(n)
    inverses: list[tuple[np.ndarray, np.ndarray]] = []  # (J̄*_i, J*_i|prec) for Eq 43
    solution = ReferenceSolution(torques)
    for level in levels:
        null_space = np.eye(n) - sum((Jbar @ Jp for Jbar, Jp in inverses), np.zeros((n, n)))  # Eq 43
        J_star = level.jacobian @ UNs_bar  # Eq 15
        J_prec = J_star @ null_space  # Eq 36
        scale = np.linalg.norm(J_star, 2)
        singular = np.linalg.svd(J_prec, compute_uv=False)
        kept = singular > np.sqrt(RCOND) * scale  # σ of J*, so the square root of Λ*⁻¹'s cutoff
        Lambda = _pinv(J_prec @ Phi @ J_prec.T, np.linalg.norm(J_star @ Phi @ J_star.T, 2))
        if level.force_control:
            force = level.reference.copy()  # Eq 42
        else:
            mu_p = Lambda @ (level.jacobian @ Ainv @ Ns.T @ d.h - level.drift + level.jacobian @ contact_term)
            coupling = Lambda @ level.jacobian @ Ainv @ UNs.T @ torques
            force = Lambda @ level.reference + mu_p - coupling  # Eq 38
        level_torque = J_prec.T @ force  # Eq 37
        torques = torques + level_torque
        inverses.append((Phi @ J_prec.T @ Lambda, J_prec))
        rank = int(kept.sum())
        solution.level_torques.append(level_torque)
        solution.ranks.append(rank)
        solution.kappas.append(float(singular[0] / singular[-1]) if rank == len(singular) else float("inf"))
        solution.relative_singular_values.append(singular / scale)
    if posture_reference is not None:  # Eq 35 with Γ_posture from Eq 38 for J = U
        null_space = np.eye(n) - sum((Jbar @ Jp for Jbar, Jp in inverses), np.zeros((n, n)))
        U = np.hstack([np.zeros((n, 6)), np.eye(n)])
        J_star = U @ UNs_bar
        Lambda = _pinv(J_star @ Phi @ J_star.T, np.linalg.norm(Phi, 2))
        mu_p = Lambda @ (U @ Ainv @ Ns.T @ d.h + U @ contact_term)
        force = Lambda @ posture_reference + mu_p - Lambda @ U @ Ainv @ UNs.T @ torques
        torques = torques + null_space.T @ (J_star.T @ force)
    solution.torques = torques
    return solution


def lexicographic_accelerations(d: Dynamics, levels: list[Level]) -> list[np.ndarray]:
    """Task accelerations of strict priorities, by hierarchical least squares over ϑ̇.

    Contact-consistent accelerations are ϑ̇ = ϑ̇_p + Z y (J_s Z = 0, J_s ϑ̇_p = -J̇_s v); every
    such ϑ̇ is produced by some torque when a flat contact balances the base rows of Eq 3. Each
    level minimises |J ϑ̇ + J̇ v - a_ref| over what the levels above left free."""
    _, s, vt = np.linalg.svd(d.Js)
    Z = vt[int((s > 1e-10 * s[0]).sum()):].T
    particular = -np.linalg.pinv(d.Js) @ d.dJs_v
    y = np.zeros(Z.shape[1])
    free = np.eye(Z.shape[1])
    for level in levels:
        if level.force_control:
            raise ValueError("a force-controlled level has no acceleration objective")
        B = level.jacobian @ Z @ free
        residual = level.reference - level.drift - level.jacobian @ (particular + Z @ y)
        B_pinv = _pinv(B, np.linalg.norm(level.jacobian @ Z, 2))
        y = y + free @ (B_pinv @ residual)
        free = free @ (np.eye(free.shape[1]) - B_pinv @ B)
    acceleration = particular + Z @ y
    return [level.jacobian @ acceleration + level.drift for level in levels]
