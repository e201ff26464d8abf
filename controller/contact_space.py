"""Contact-consistent dynamics of the free-floating robot (seed Eq 3-12, 46-47).

For the active contact set this module computes, once per tick, every operator that the
prioritized controller and the internal-force controller share:

* ``J_s``, ``Λ_s = (J_s A⁻¹ J_sᵀ)⁻¹`` and ``J̄_s = A⁻¹ J_sᵀ Λ_s`` (Eq 5-7);
* ``Ψ = N_s A⁻¹ = A⁻¹ N_sᵀ`` and ``Φ = U N_s A⁻¹ (U N_s)ᵀ = U Ψ Uᵀ`` (Eq 12);
* ``Φ⁺`` and ``UN̄_s = A⁻¹ (U N_s)ᵀ Φ⁺`` (Eq 12), the dynamically consistent inverse;
* ``Z``, an orthonormal basis of the null space of ``Φ``, so that ``L* = I - UN_s UN̄_s = Z Zᵀ``
  (Eq 47): the torques that only change internal forces.

Why ``Φ⁺`` needs no SVD: ``Φ`` is singular exactly along the joint torques that contact forces
can absorb, ``null(Φ) = {J_s,jᵀ λ : J_s,bᵀ λ = 0}`` (``b``/``j``: base/joint columns). That space
is read off a small SVD of the 6 base columns of ``J_s``; then ``Φ + Z Zᵀ`` is positive definite
and ``Φ⁺ = (Φ + Z Zᵀ)⁻¹ - Z Zᵀ`` comes from one Cholesky factorisation.

What the tick computes, and what it leaves for on request: ``Ψ`` is symmetric positive
semi-definite, so ``Φ Z = 0`` implies ``Ψ Uᵀ Z = 0`` and ``UN̄_s = Ψ Uᵀ Φ⁺ = Ψ Uᵀ (Φ + Z Zᵀ)⁻¹``. The
controller therefore only needs ``Ψ Uᵀ`` (``Psi_u``), ``(Φ + Z Zᵀ)⁻¹`` and ``J̄_sᵀ = Λ_s J_s A⁻¹``:
a task's ``J* = (J Ψ Uᵀ) (Φ + Z Zᵀ)⁻¹`` reuses ``J Ψ Uᵀ = J* Φ``, which the recursion needs anyway.
``UN̄_s``, ``Φ⁺``, ``J̄_s`` and the full ``Ψ`` are built only when asked for (tests, diagnostics).

Convention: ``J_s`` stacks, per contact, 6 rows ([linear; angular], world axes, at the nominal
CoP) for a flat contact or 3 linear rows for a point contact. Contact wrenches ``F_c`` are those
the environment applies on the robot, ``F_c = -F_r`` with the seed's ``F_r`` of Eq 3 and 6.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numba import njit

from wbosc.controller.linalg import cholesky_inverse, orthonormal_columns
from wbosc.controller.robot_description import ContactSurface
from wbosc.controller.robot_model import RobotModel


class ContactSpaceError(RuntimeError):
    """The contact constraints are degenerate (e.g. redundant contacts make Λ_s singular)."""


@dataclass
class ContactSpace:
    """Operators of Eq 5-12 and 47 for one contact set at one state."""

    contacts: tuple[ContactSurface, ...]
    row_slices: tuple[slice, ...]
    Js: np.ndarray  # (ns, nv) support Jacobian
    dJs_v: np.ndarray  # (ns,) J̇_s v
    Minv: np.ndarray  # (nv, nv) A⁻¹
    Lambda_s: np.ndarray  # (ns, ns)
    Jbar_s_T: np.ndarray  # (ns, nv) J̄_sᵀ = Λ_s J_s A⁻¹
    Psi_u: np.ndarray  # (nv, n) Ψ Uᵀ = N_s A⁻¹ Uᵀ
    Phi: np.ndarray  # (n, n) U N_s A⁻¹ (U N_s)ᵀ
    Phi_tilde_inv: np.ndarray  # (n, n) (Φ + Z Zᵀ)⁻¹
    Z: np.ndarray  # (n, nz) orthonormal basis of null(Φ): internal-force torque directions
    free_acceleration: np.ndarray  # (nv,) generalized acceleration at Γ = 0 under the contacts

    @property
    def n_constraints(self) -> int:
        return self.Js.shape[0]

    @property
    def Jbar_s(self) -> np.ndarray:
        """J̄_s = A⁻¹ J_sᵀ Λ_s (Eq 5)."""
        return self.Jbar_s_T.T

    @property
    def Psi(self) -> np.ndarray:
        """Ψ = N_s A⁻¹ = A⁻¹ - J̄_s J_s A⁻¹ (Eq 12), all nv columns."""
        return self.Minv - self.Jbar_s @ (self.Js @ self.Minv)

    @property
    def Phi_pinv(self) -> np.ndarray:
        """Φ⁺ = (Φ + Z Zᵀ)⁻¹ - Z Zᵀ (Eq 12)."""
        return self.Phi_tilde_inv - self.Z @ self.Z.T

    @property
    def UNs_bar(self) -> np.ndarray:
        """UN̄_s = A⁻¹ (U N_s)ᵀ Φ⁺ (Eq 12), the dynamically consistent inverse of U N_s."""
        return self.Psi_u @ self.Phi_tilde_inv

    def null_space(self) -> np.ndarray:
        """N_s = I - J̄_s J_s (Eq 7); built on demand, the controller never needs it."""
        return np.eye(self.Js.shape[1]) - self.Jbar_s @ self.Js

    def internal_projector(self) -> np.ndarray:
        """L* = I - U N_s UN̄_s (Eq 47), equal to Z Zᵀ."""
        return self.Z @ self.Z.T

    def reaction_wrenches(self, torques: np.ndarray, bias: np.ndarray) -> np.ndarray:
        """Contact wrenches on the robot caused by joint torques Γ (Eq 6, sign flipped)."""
        return reaction_wrenches(self.Jbar_s_T, self.Lambda_s, self.dJs_v, bias, torques)


@njit(cache=True)
def reaction_wrenches(Jbar_s_T: np.ndarray, Lambda_s: np.ndarray, dJs_v: np.ndarray, bias: np.ndarray,
                      torques: np.ndarray) -> np.ndarray:
    """F_c = -F_r = -(J̄_sᵀ (Uᵀ Γ - (b + g)) + Λ_s J̇_s v)  (Eq 6), with J̄_sᵀ given (ns, nv)."""
    generalized = -bias
    generalized[6:] += torques
    return -(Jbar_s_T @ generalized + Lambda_s @ dJs_v)


@dataclass
class ContactGeometry:
    """Where the active contacts are this tick: the stacked support Jacobian and, per contact,
    its anchor (nominal CoP), surface rotation (z along the normal) and rows in J_s."""

    contacts: tuple[ContactSurface, ...]
    names: tuple[str, ...]  # the contacts' names: the key of per-contact-set state
    row_slices: tuple[slice, ...]
    Js: np.ndarray  # (ns, nv)
    dJs_v: np.ndarray  # (ns,)
    anchors: np.ndarray  # (k, 3)
    rotations: np.ndarray  # (k, 3, 3)
    flat: np.ndarray  # (k,) bool
    row_starts: np.ndarray  # (k,) int
    half_sizes: np.ndarray  # (k, 2) half extents of flat soles (0 for points)

    @property
    def first_is_flat(self) -> bool:
        return bool(self.contacts) and self.contacts[0].kind == "flat"


def contact_geometry(robot: RobotModel, contacts: Sequence[ContactSurface],
                     layout: ContactLayout | None = None) -> ContactGeometry:
    """Gather J_s, J̇_s v (6 rows per flat, 3 per point contact) and the contact placements;
    ``layout`` (from ``contact_layout``) may be reused while the contact set is unchanged."""
    layout = layout or contact_layout(robot, contacts)
    Js, dJs_v = _stack_rows(robot.frame_jacobians, robot.frame_drifts, layout.slots, layout.row_starts, layout.ns)
    k = len(layout.contacts)
    anchors = np.empty((k, 3))
    rotations = np.empty((k, 3, 3))
    for i, slot in enumerate(layout.slot_list):
        anchors[i], rotations[i] = robot.tracked_pose(slot)
    return ContactGeometry(
        contacts=layout.contacts,
        names=layout.names,
        row_slices=layout.row_slices,
        Js=Js,
        dJs_v=dJs_v,
        anchors=anchors,
        rotations=rotations,
        flat=layout.flat,
        row_starts=layout.row_starts,
        half_sizes=layout.half_sizes,
    )


@njit(cache=True)
def _stack_rows(jacobians: np.ndarray, drifts: np.ndarray, slots: np.ndarray, row_starts: np.ndarray, ns: int):
    """J_s and J̇_s v from the tracked frames' buffers: the first ``dim`` rows of each contact's."""
    Js = np.empty((ns, jacobians.shape[2]))
    dJs_v = np.empty(ns)
    for i in range(slots.shape[0]):
        end = row_starts[i + 1] if i + 1 < slots.shape[0] else ns
        for row in range(end - row_starts[i]):
            Js[row_starts[i] + row] = jacobians[slots[i], row]
            dJs_v[row_starts[i] + row] = drifts[slots[i], row]
    return Js, dJs_v


@dataclass(frozen=True)
class ContactLayout:
    """What does not change while the contact set does not: frames, rows, sole sizes."""

    contacts: tuple[ContactSurface, ...]
    names: tuple[str, ...]
    frames: tuple[str, ...]
    slots: np.ndarray  # the frames' indices in the robot model's tracked-frame buffers
    slot_list: tuple[int, ...]  # the same, as Python ints (indexing lists without numpy scalars)
    dims: tuple[int, ...]
    row_slices: tuple[slice, ...]
    ns: int
    flat: np.ndarray
    all_flat: bool
    row_starts: np.ndarray
    half_sizes: np.ndarray


def contact_layout(robot: RobotModel, contacts: Sequence[ContactSurface]) -> ContactLayout:
    """Frame ids, J_s rows and sole sizes of a contact set."""
    contacts = tuple(contacts)
    frames = tuple(f"contact:{contact.name}" for contact in contacts)
    dims = tuple(contact.dim for contact in contacts)
    starts = np.concatenate([[0], np.cumsum(dims)]).astype(np.int64)
    slots = tuple(robot.frame_slot(frame) for frame in frames)
    return ContactLayout(
        contacts=contacts,
        names=tuple(contact.name for contact in contacts),
        frames=frames,
        slots=np.array(slots, dtype=np.int64),
        slot_list=slots,
        dims=dims,
        row_slices=tuple(slice(int(a), int(b)) for a, b in zip(starts[:-1], starts[1:])),
        ns=int(starts[-1]),
        flat=np.array([contact.kind == "flat" for contact in contacts], dtype=np.bool_),
        all_flat=all(contact.kind == "flat" for contact in contacts),
        row_starts=starts[:-1].copy(),
        half_sizes=np.array([0.5 * contact.size if contact.size is not None else np.zeros(2)
                             for contact in contacts]).reshape(len(contacts), 2),
    )


@njit(cache=True)
def _constraint_multipliers(Js: np.ndarray, first_is_flat: bool) -> np.ndarray:
    """Columns spanning {λ : J_s,bᵀ λ = 0}: contact wrenches with no net effect on the base.

    With a flat contact first, its 6 x 6 base block B_1 is invertible and the space is
    parameterised by the other contacts' wrenches: λ_1 = -B_1⁻ᵀ Σ_i B_iᵀ λ_i. Otherwise (point
    contacts only) an SVD of the base columns gives it.
    """
    ns = Js.shape[0]
    if first_is_flat and ns > 6:
        multipliers = np.zeros((ns, ns - 6))
        multipliers[:6] = -np.linalg.solve(np.ascontiguousarray(Js[:6, :6].T), np.ascontiguousarray(Js[6:, :6].T))
        multipliers[6:] = np.eye(ns - 6)
        return multipliers
    u, s, _ = np.linalg.svd(np.ascontiguousarray(Js[:, :6]), full_matrices=True)
    rank = 0
    for value in s:
        if value > 1e-10 * max(s[0], 1.0):
            rank += 1
    return np.ascontiguousarray(u[:, rank:])


@njit(cache=True)
def contact_operator_kernel(Minv: np.ndarray, h: np.ndarray, Js: np.ndarray, dJs_v: np.ndarray, first_is_flat: bool):
    """Λ_s, J̄_sᵀ, Ψ Uᵀ, Φ, (Φ + Z Zᵀ)⁻¹, Z and the free acceleration (Eq 5-12, 47); status 0 when
    fine, 1 when J_s is rank deficient, 2 when Φ + Z Zᵀ is not positive definite."""
    nv = Minv.shape[0]
    n = nv - 6
    ns = Js.shape[0]
    if ns > 0:
        X = Js @ Minv  # J_s A⁻¹
        Lambda_s, ok = cholesky_inverse(X @ Js.T)
        if not ok:
            return 1, Lambda_s, X, np.ascontiguousarray(Minv[:, 6:]), np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, 0)), -(Minv @ h)
        Jbar_s_T = Lambda_s @ X
        Psi_u = np.ascontiguousarray(Minv[:, 6:]) - X.T @ np.ascontiguousarray(Jbar_s_T[:, 6:])  # (A⁻¹ - J̄_s J_s A⁻¹) Uᵀ
        free_acceleration = Jbar_s_T.T @ (X @ h - dJs_v) - Minv @ h  # -(Ψ h) - J̄_s J̇_s v
        joint_torques = np.ascontiguousarray(Js[:, 6:].T) @ _constraint_multipliers(Js, first_is_flat)
        Z = orthonormal_columns(joint_torques, 1e-10)
    else:
        Lambda_s = np.zeros((0, 0))
        Jbar_s_T = np.zeros((0, nv))
        Psi_u = np.ascontiguousarray(Minv[:, 6:])
        free_acceleration = -(Minv @ h)
        Z = np.zeros((n, 0))
    Phi = np.ascontiguousarray(Psi_u[6:])
    inverse, ok = cholesky_inverse(Phi + Z @ Z.T)
    return (0 if ok else 2), Lambda_s, Jbar_s_T, Psi_u, Phi, inverse, Z, free_acceleration


def compute_contact_space(robot: RobotModel, contacts: Sequence[ContactSurface]) -> ContactSpace:
    """Build the contact-consistent operators at the state of the last ``robot.update``."""
    geometry = contact_geometry(robot, contacts)
    results = contact_operator_kernel(
        robot.mass_matrix_inverse, robot.bias, geometry.Js, geometry.dJs_v, geometry.first_is_flat
    )
    return contact_space_from_kernel(geometry, robot.mass_matrix_inverse, results)


#: Why ``contact_operator_kernel`` failed, by its status (0: it did not).
CONTACT_SPACE_FAILURES = {
    1: "support Jacobian is rank deficient (redundant contacts)",
    2: "Φ + Z Zᵀ is not positive definite: contact model inconsistent",
}


def contact_space_from_kernel(geometry: ContactGeometry, Minv: np.ndarray, results: tuple) -> ContactSpace:
    """Package the outputs of ``contact_operator_kernel``; raise on a degenerate contact set."""
    status, Lambda_s, Jbar_s_T, Psi_u, Phi, Phi_tilde_inv, Z, free_acceleration = results
    if status != 0:
        raise ContactSpaceError(CONTACT_SPACE_FAILURES[status])
    return ContactSpace(
        contacts=geometry.contacts,
        row_slices=geometry.row_slices,
        Js=geometry.Js,
        dJs_v=geometry.dJs_v,
        Minv=Minv.copy(),  # the robot's A⁻¹ changes at the next update
        Lambda_s=Lambda_s,
        Jbar_s_T=Jbar_s_T,
        Psi_u=Psi_u,
        Phi=Phi,
        Phi_tilde_inv=Phi_tilde_inv,
        Z=Z,
        free_acceleration=free_acceleration,
    )
