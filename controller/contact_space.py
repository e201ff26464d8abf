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
is read off the 6 base columns of ``J_s``; then ``Φ + Z Zᵀ`` is positive definite and
``Φ⁺ = (Φ + Z Zᵀ)⁻¹ - Z Zᵀ`` comes from one Cholesky factorisation.

What the tick computes, and what it leaves for on request: ``Ψ`` is symmetric positive
semi-definite, so ``Φ Z = 0`` implies ``Ψ Uᵀ Z = 0`` and ``UN̄_s = Ψ Uᵀ Φ⁺ = Ψ Uᵀ (Φ + Z Zᵀ)⁻¹``. The
controller therefore only needs ``Ψ Uᵀ`` (``Psi_u``), the Cholesky factor of ``Φ + Z Zᵀ`` and
``J̄_sᵀ = Λ_s J_s A⁻¹``: a task's ``J* = (J Ψ Uᵀ) (Φ + Z Zᵀ)⁻¹`` reuses ``J Ψ Uᵀ = J* Φ``, which the
recursion needs anyway. ``(Φ + Z Zᵀ)⁻¹``, ``UN̄_s``, ``Φ⁺``, ``J̄_s`` and the full ``Ψ`` are built only
when asked for (``ContactSpace``: tests, diagnostics). A frame Jacobian is zero outside the joints
that move its frame, so ``J_s A⁻¹`` and ``J_s A⁻¹ J_sᵀ`` run over the nonzero columns of ``J_s``.

The operators are written into a ``ContactWork``, preallocated per contact set (``work_arrays``).

Convention: ``J_s`` stacks, per contact, 6 rows ([linear; angular], world axes, at the nominal
CoP) for a flat contact or 3 linear rows for a point contact. Contact wrenches ``F_c`` are those
the environment applies on the robot, ``F_c = -F_r`` with the seed's ``F_r`` of Eq 3 and 6.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import uint64

from wbosc.controller.frame_kinematics import FrameArrays, frame_views
from wbosc.controller.kernel_cache import njit
from wbosc.controller.linalg import (
    FAST,
    cholesky_inverse_into,
    cholesky_upper_into,
    copy_matrix,
    copy_vector,
    inverse_from_cholesky_into,
    nonzero_columns_into,
    orthonormal_rows_into,
    product_into,
    solve_into,
    sparse_product_into,
)
from wbosc.controller.robot_description import ContactSurface
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.work_arrays import WorkArrays, cube, int_matrix, int_vector, matrix, vector


class ContactSpaceError(RuntimeError):
    """The contact constraints are degenerate (e.g. redundant contacts make Λ_s singular)."""


@dataclass
class ContactSpace:
    """Operators of Eq 5-12 and 47 for one contact set at one state (arrays of its own)."""

    contacts: tuple[ContactSurface, ...]
    row_slices: tuple[slice, ...]
    Js: np.ndarray  # (ns, nv) support Jacobian
    dJs_v: np.ndarray  # (ns,) J̇_s v
    Minv: np.ndarray  # (nv, nv) A⁻¹
    Lambda_s: np.ndarray  # (ns, ns)
    Jbar_s_T: np.ndarray  # (ns, nv) J̄_sᵀ = Λ_s J_s A⁻¹
    Psi_u: np.ndarray  # (nv, n) Ψ Uᵀ = N_s A⁻¹ Uᵀ
    Phi: np.ndarray  # (n, n) U N_s A⁻¹ (U N_s)ᵀ
    Phi_tilde_factor: np.ndarray  # (n, n) upper triangular U with Uᵀ U = Φ + Z Zᵀ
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
        out = np.empty(self.Js.shape[0])
        reaction_wrenches_into(self.Jbar_s_T, self.Lambda_s, self.dJs_v, bias, np.asarray(torques, dtype=float), out)
        return out


@njit(cache=True, fastmath=FAST)
def reaction_wrenches_into(Jbar_s_T: np.ndarray, Lambda_s: np.ndarray, dJs_v: np.ndarray, bias: np.ndarray,
                           torques: np.ndarray, out: np.ndarray) -> None:
    """F_c = -F_r = -(J̄_sᵀ (Uᵀ Γ - (b + g)) + Λ_s J̇_s v)  (Eq 6), with J̄_sᵀ given (ns, nv)."""
    n = uint64(torques.shape[0])
    for r in range(Jbar_s_T.shape[0]):
        total = 0.0
        for j in range(uint64(6)):
            total -= Jbar_s_T[r, j] * bias[j]
        for j in range(n):
            total += Jbar_s_T[r, uint64(6) + j] * (torques[j] - bias[uint64(6) + j])
        for c in range(Lambda_s.shape[1]):
            total += Lambda_s[r, c] * dJs_v[c]
        out[r] = -total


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

    @property
    def first_is_flat(self) -> bool:
        return bool(self.contacts) and self.contacts[0].kind == "flat"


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


class ContactWork(NamedTuple):
    """One contact set's arrays: this tick's placements (``gather_geometry_into``), the operators
    of Eq 5-12 and 47 (``contact_operators_into``), their scratch and the set's layout."""

    Js: np.ndarray  # (ns, nv) support Jacobian
    dJs_v: np.ndarray  # (ns,) J̇_s v (minus the supports' accelerations, ``contact_supports``)
    anchors: np.ndarray  # (k, 3) nominal CoPs
    rotations: np.ndarray  # (k, 3, 3) surface frames, z along the normal
    X: np.ndarray  # (ns, nv) J_s A⁻¹
    gram: np.ndarray  # (ns, ns) Λ_s⁻¹ = J_s A⁻¹ J_sᵀ (lower triangle)
    factor: np.ndarray  # (ns, ns) its Cholesky factor
    Lambda_s: np.ndarray  # (ns, ns)
    Jbar_s_T: np.ndarray  # (ns, nv) J̄_sᵀ = Λ_s J_s A⁻¹
    Psi_u: np.ndarray  # (nv, n) Ψ Uᵀ
    free_acceleration: np.ndarray  # (nv,) ϑ̇ at Γ = 0 (Eq 7)
    Z: np.ndarray  # (ns, n) rows 0..internal-1: orthonormal basis of null(Φ), as rows
    Phi_tilde: np.ndarray  # (n, n) Φ + Z Zᵀ (lower triangle)
    upper: np.ndarray  # (n, n) its Cholesky factor U, Uᵀ U = Φ + Z Zᵀ
    square: np.ndarray  # (ns, ns) scratch
    projected_drift: np.ndarray  # (ns,) scratch: J_s A⁻¹ (b + g) - J̇_s v
    base_block: np.ndarray  # (6, 6) scratch: the first (flat) contact's base columns, transposed
    base_rows: np.ndarray  # (6, ns) scratch: the other contacts' base columns, transposed
    multipliers: np.ndarray  # (6, ns) scratch
    solve_square: np.ndarray  # (6, 6) scratch
    torque_rows: np.ndarray  # (ns, n) scratch: the joint torques the contact forces absorb
    half_sizes: np.ndarray  # (k, 2) half extents of flat soles (0 for points)
    friction: np.ndarray  # (1,) the friction coefficient of every contact (Eq 26-28)
    columns: np.ndarray  # (ns, nv) int: nonzero columns of J_s's rows
    counts: np.ndarray  # (ns,) int
    status: np.ndarray  # (1,) int: 0 fine, else a key of CONTACT_SPACE_FAILURES
    internal: np.ndarray  # (1,) int: rows of Z (the internal-force dimension)
    slots: np.ndarray  # (k,) int: tracked-frame slot of each contact (``RobotModel.frame_slot``)
    row_starts: np.ndarray  # (k,) int: first row of each contact in J_s
    dims: np.ndarray  # (k,) int: 6 for flat, 3 for point contacts
    flat: np.ndarray  # (k,) int: 1 for flat contacts
    first_is_flat: np.ndarray  # (1,) int


#: Table rows of a ``ContactWork``.
CONTACT_FIELDS = len(ContactWork._fields)


@njit(cache=True)
def contact_views(floats: np.ndarray, ints: np.ndarray, table: np.ndarray) -> ContactWork:
    """``ContactWork`` of a ``contact_work`` buffer."""
    return ContactWork(matrix(floats, table, 0), vector(floats, table, 1), matrix(floats, table, 2),
                       cube(floats, table, 3), matrix(floats, table, 4), matrix(floats, table, 5),
                       matrix(floats, table, 6), matrix(floats, table, 7), matrix(floats, table, 8),
                       matrix(floats, table, 9), vector(floats, table, 10), matrix(floats, table, 11),
                       matrix(floats, table, 12), matrix(floats, table, 13), matrix(floats, table, 14),
                       vector(floats, table, 15), matrix(floats, table, 16),
                       matrix(floats, table, 17), matrix(floats, table, 18), matrix(floats, table, 19),
                       matrix(floats, table, 20), matrix(floats, table, 21), vector(floats, table, 22),
                       int_matrix(ints, table, 23), int_vector(ints, table, 24), int_vector(ints, table, 25),
                       int_vector(ints, table, 26), int_vector(ints, table, 27), int_vector(ints, table, 28),
                       int_vector(ints, table, 29), int_vector(ints, table, 30), int_vector(ints, table, 31))


def contact_work(layout: ContactLayout, nv: int, friction: float = 0.0) -> WorkArrays:
    """A ``ContactWork`` for a contact set, its layout and friction coefficient filled in."""
    ns, k, n = layout.ns, len(layout.contacts), nv - 6
    work = WorkArrays((ContactWork, {
        "Js": (float, (ns, nv)), "dJs_v": (float, (ns,)), "anchors": (float, (k, 3)), "rotations": (float, (k, 3, 3)),
        "X": (float, (ns, nv)), "gram": (float, (ns, ns)), "factor": (float, (ns, ns)),
        "Lambda_s": (float, (ns, ns)), "Jbar_s_T": (float, (ns, nv)), "Psi_u": (float, (nv, n)),
        "free_acceleration": (float, (nv,)), "Z": (float, (ns, n)), "Phi_tilde": (float, (n, n)),
        "upper": (float, (n, n)), "square": (float, (ns, ns)),
        "projected_drift": (float, (ns,)), "base_block": (float, (6, 6)), "base_rows": (float, (6, ns)),
        "multipliers": (float, (6, ns)), "solve_square": (float, (6, 6)), "torque_rows": (float, (ns, n)),
        "half_sizes": (float, (k, 2)), "friction": (float, (1,)), "columns": (int, (ns, nv)), "counts": (int, (ns,)),
        "status": (int, (1,)),
        "internal": (int, (1,)), "slots": (int, (k,)), "row_starts": (int, (k,)), "dims": (int, (k,)),
        "flat": (int, (k,)), "first_is_flat": (int, (1,))}))
    views = work.views[ContactWork]
    views.half_sizes[:] = layout.half_sizes
    views.friction[0] = friction
    views.slots[:] = layout.slots
    views.row_starts[:] = layout.row_starts
    views.dims[:] = layout.dims
    views.flat[:] = layout.flat
    views.first_is_flat[0] = layout.first_is_flat
    return work


@dataclass
class ContactGeometry:
    """Where the active contacts are this tick: the stacked support Jacobian and, per contact,
    its anchor (nominal CoP), surface rotation (z along the normal) and rows in J_s.

    The arrays are views of the contact set's ``ContactWork``: the next tick rewrites them (copy
    to keep)."""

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
    first_is_flat: bool


def work_geometry(layout: ContactLayout, work: WorkArrays) -> ContactGeometry:
    """The ``ContactGeometry`` whose arrays are those of ``work`` (``contact_work`` of ``layout``)."""
    views = work.views[ContactWork]
    return ContactGeometry(contacts=layout.contacts, names=layout.names, row_slices=layout.row_slices, Js=views.Js,
                           dJs_v=views.dJs_v, anchors=views.anchors, rotations=views.rotations, flat=layout.flat,
                           row_starts=layout.row_starts, half_sizes=layout.half_sizes,
                           first_is_flat=layout.first_is_flat)


@njit(cache=True)
def gather_geometry_into(frames: FrameArrays, work: ContactWork) -> None:
    """J_s, J̇_s v (the first ``dims`` rows of each contact frame's Jacobian and drift) and the
    contacts' anchors and rotations, from the robot model's tracked frames."""
    for i in range(work.slots.shape[0]):
        slot, start = work.slots[i], work.row_starts[i]
        for row in range(work.dims[i]):
            copy_vector(frames.jacobians[slot, row], work.Js[start + row])
            work.dJs_v[start + row] = frames.drifts[slot, row]
        copy_vector(frames.positions[slot], work.anchors[i])
        copy_matrix(frames.rotations[slot], work.rotations[i])


@njit(cache=True)
def gather_geometry(frame_floats: np.ndarray, frame_ints: np.ndarray, frame_table: np.ndarray, floats: np.ndarray,
                    ints: np.ndarray, table: np.ndarray) -> None:
    """``gather_geometry_into`` on the buffers of a ``FrameArrays`` and a ``ContactWork``."""
    gather_geometry_into(frame_views(frame_floats, frame_ints, frame_table), contact_views(floats, ints, table))


@njit(cache=True, fastmath=FAST)
def _internal_torque_rows(work: ContactWork) -> int:
    """Rows spanning {J_s,jᵀ λ : J_s,bᵀ λ = 0}: the joint torques of contact wrenches with no net
    effect on the base, orthonormalised into ``work.Z``; returns how many.

    With a flat contact first, its 6 x 6 base block B_1 is invertible and the wrenches are
    parameterised by the other contacts': λ_1 = -B_1⁻ᵀ Σ_i B_iᵀ λ_i. Otherwise (point contacts
    only) an SVD of the base columns gives them (it allocates: that case is rare).
    """
    Js = work.Js
    ns = Js.shape[0]
    n = uint64(Js.shape[1] - 6)
    others = ns - 6
    if work.first_is_flat[0] and others > 0:
        for i in range(6):
            for j in range(6):
                work.base_block[i, j] = Js[j, i]
            for c in range(others):
                work.base_rows[i, c] = Js[6 + c, i]
        multipliers = work.multipliers[:, :others]
        if not solve_into(work.base_block, work.base_rows[:, :others], multipliers, work.solve_square):
            return 0
        rows = work.torque_rows[:others]
        for c in range(others):
            for j in range(n):
                rows[c, j] = Js[6 + c, uint64(6) + j]
            for r in range(6):
                factor = multipliers[r, c]
                if factor != 0.0:
                    for j in range(n):
                        rows[c, j] -= factor * Js[r, uint64(6) + j]
        return orthonormal_rows_into(rows, work.Z, 1e-10)
    u, s, _ = np.linalg.svd(np.ascontiguousarray(Js[:, :6]), full_matrices=True)
    rank = 0
    for value in s:
        if value > 1e-10 * max(s[0], 1.0):
            rank += 1
    rows = work.torque_rows[: ns - rank]
    product_into(np.ascontiguousarray(u[:, rank:].T), np.ascontiguousarray(Js[:, 6:]), rows)
    return orthonormal_rows_into(rows, work.Z, 1e-10)


@njit(cache=True, fastmath=FAST)
def _unconstrained_acceleration_into(Minv: np.ndarray, h: np.ndarray, acc: np.ndarray) -> None:
    """``acc = -A⁻¹ (b + g)``: the acceleration with no torque and no contact (Eq 7's last term)."""
    nv = Minv.shape[0]
    for a in range(nv):
        total = 0.0
        for j in range(uint64(nv)):
            total += Minv[a, j] * h[j]
        acc[a] = -total


@njit(cache=True, fastmath=FAST)
def contact_operators_into(Minv: np.ndarray, h: np.ndarray, work: ContactWork) -> int:
    """Λ_s, J̄_sᵀ, Ψ Uᵀ, Z, the factor of Φ + Z Zᵀ and the free acceleration (Eq 5-12, 47) of the
    contacts in ``work`` (``gather_geometry_into``), at A⁻¹ and b + g (``h``). Returns (and writes
    into ``work.status``) 0 when fine, 1 when J_s is rank deficient, 2 when Φ + Z Zᵀ is not
    positive definite."""
    Js = work.Js
    ns, nv = Js.shape
    n = uint64(nv - 6)
    Psi_u, acc = work.Psi_u, work.free_acceleration
    internal = 0
    if ns > 0:
        nonzero_columns_into(Js, work.columns, work.counts)
        X = work.X
        sparse_product_into(Js, work.columns, work.counts, Minv, 0, X)  # J_s A⁻¹
        for r in range(ns):  # J_s A⁻¹ J_sᵀ, lower triangle
            for c in range(r + 1):
                total = 0.0
                for t in range(work.counts[c]):
                    j = work.columns[c, t]
                    total += X[r, j] * Js[c, j]
                work.gram[r, c] = total
        if not cholesky_inverse_into(work.gram, work.Lambda_s, work.factor, work.square):
            work.status[0] = 1
            return 1
        Jbar_s_T = work.Jbar_s_T
        product_into(work.Lambda_s, X, Jbar_s_T)
        for a in range(nv):  # Ψ Uᵀ = (A⁻¹ - J̄_s J_s A⁻¹) Uᵀ
            for j in range(n):
                Psi_u[a, j] = Minv[a, uint64(6) + j]
            for r in range(ns):
                factor = X[r, a]
                if factor != 0.0:
                    for j in range(n):
                        Psi_u[a, j] -= factor * Jbar_s_T[r, uint64(6) + j]
        for r in range(ns):  # ϑ̇_0 = J̄_s (J_s A⁻¹ (b + g) - J̇_s v) - A⁻¹ (b + g)  (Eq 7)
            total = 0.0
            for j in range(uint64(nv)):
                total += X[r, j] * h[j]
            work.projected_drift[r] = total - work.dJs_v[r]
        _unconstrained_acceleration_into(Minv, h, acc)
        for r in range(ns):
            factor = work.projected_drift[r]
            for a in range(uint64(nv)):
                acc[a] += factor * Jbar_s_T[r, a]
        internal = _internal_torque_rows(work)
    else:
        _unconstrained_acceleration_into(Minv, h, acc)
        for a in range(nv):
            for j in range(n):
                Psi_u[a, j] = Minv[a, uint64(6) + j]
    work.internal[0] = internal
    Phi_tilde = work.Phi_tilde
    for a in range(int(n)):  # Φ + Z Zᵀ, lower triangle (Φ = Ψ Uᵀ's joint rows)
        for b in range(uint64(a + 1)):
            Phi_tilde[a, b] = Psi_u[6 + a, b]
        for c in range(internal):
            factor = work.Z[c, a]
            for b in range(uint64(a + 1)):
                Phi_tilde[a, b] += factor * work.Z[c, b]
    if not cholesky_upper_into(Phi_tilde, work.upper):
        work.status[0] = 2
        return 2
    work.status[0] = 0
    return 0


@njit(cache=True)
def contact_operators(Minv: np.ndarray, h: np.ndarray, floats: np.ndarray, ints: np.ndarray,
                      table: np.ndarray) -> int:
    """``contact_operators_into`` on a ``contact_work`` buffer."""
    return contact_operators_into(Minv, h, contact_views(floats, ints, table))


def contact_geometry(robot: RobotModel, contacts: Sequence[ContactSurface],
                     layout: ContactLayout | None = None) -> ContactGeometry:
    """J_s, J̇_s v (6 rows per flat, 3 per point contact) and the contact placements at the state of
    the last ``robot.update``, in arrays of their own; ``layout`` (``contact_layout``) may be
    given when it is at hand."""
    layout = layout or contact_layout(robot, contacts)
    work = contact_work(layout, robot.nv)
    gather_geometry(*robot.frame_work.arrays, *work.arrays)
    return work_geometry(layout, work)


def compute_contact_space(robot: RobotModel, contacts: Sequence[ContactSurface]) -> ContactSpace:
    """Build the contact-consistent operators at the state of the last ``robot.update``."""
    layout = contact_layout(robot, contacts)
    work = contact_work(layout, robot.nv)
    gather_geometry(*robot.frame_work.arrays, *work.arrays)
    contact_operators(robot.mass_matrix_inverse, robot.bias, *work.arrays)
    return contact_space_from_work(layout, work, robot.mass_matrix_inverse)


#: Why ``contact_operators_into`` failed, by its status (0: it did not).
CONTACT_SPACE_FAILURES = {
    1: "support Jacobian is rank deficient (redundant contacts)",
    2: "Φ + Z Zᵀ is not positive definite: contact model inconsistent",
}


def contact_space_from_work(layout: ContactLayout, work: WorkArrays, Minv: np.ndarray) -> ContactSpace:
    """Package (copy) the operators of a ``ContactWork``; raise on a degenerate contact set."""
    views = work.views[ContactWork]
    status = int(views.status[0])
    if status != 0:
        raise ContactSpaceError(CONTACT_SPACE_FAILURES[status])
    n = views.upper.shape[0]
    inverse = np.empty((n, n))
    inverse_from_cholesky_into(views.upper, inverse, np.empty((n, n)))
    return ContactSpace(
        contacts=layout.contacts,
        row_slices=layout.row_slices,
        Js=views.Js.copy(),
        dJs_v=views.dJs_v.copy(),
        Minv=Minv.copy(),  # the robot's A⁻¹ changes at the next update
        Lambda_s=views.Lambda_s.copy(),
        Jbar_s_T=views.Jbar_s_T.copy(),
        Psi_u=views.Psi_u.copy(),
        Phi=views.Psi_u[6:].copy(),
        Phi_tilde_factor=views.upper.copy(),
        Phi_tilde_inv=inverse,
        Z=views.Z[: int(views.internal[0])].T.copy(),
        free_acceleration=views.free_acceleration.copy(),
    )
