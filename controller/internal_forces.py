"""Internal forces and contact CoPs through the virtual linkage model (seed Eq 18-21, 46-58).

Internal quantities are linear functions ``F_int = W_int F_c`` of the stacked contact wrenches
(world axes, each taken at its contact's nominal CoP anchor):

* for every flat contact, the two tangential moments at the anchor (``m_cop``; zero means the CoP
  sits at the anchor, Eq 51) and the normal moment ``m_n``, both in the surface frame (Eq 22);
* for every pair of contacts (i, j), the tension ``t_ij = ½ e_ijᵀ (f_j - f_i)`` along the unit
  vector ``e_ij`` from anchor i to anchor j. With contact wrenches exerted by the environment on
  the robot, ``t_ij > 0`` when the robot squeezes the contacts towards each other (as a two-hand
  grasp squeezes a box) and ``t_ij < 0`` when it pushes them apart.

These rows span the 6(n_s - 1) internal directions; with two flat feet there are 7 rows of rank 6
(the moments along the line between the feet are tied by the CoM's moment balance), so the
controller of Eq 57 uses the Moore-Penrose left pseudo-inverse: a least-squares fit.

Torques that change only internal forces are ``L*ᵀ Γ_int = Z γ`` (Eq 47-48) with ``Z`` from
``ContactSpace``. The map from ``γ`` to internal forces is ``D = W_int J̄_s[6:]ᵀ Z`` (the transpose of
Eq 53 restricted to range(L*)), so Eq 57 becomes ``γ = D⁺ (F_int,ref - F_int(Γ_tasks))``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations
from typing import NamedTuple

import numpy as np
from numba import uint64

from wbosc.controller.contact_space import ContactSpace, contact_geometry
from wbosc.controller.kernel_cache import njit
from wbosc.controller.linalg import FAST, cholesky_inverse_into, copy_matrix, copy_vector, product_into
from wbosc.controller.robot_description import ContactSurface
from wbosc.controller.robot_model import RobotModel
from wbosc.controller.work_arrays import block, matrix, square, vector


@dataclass
class InternalForceReference:
    """Desired internal forces (Eq 51): tensions by contact pair, normal moments by contact, and
    optional CoP targets ``(x, y)`` in the surface frame relative to a flat contact's anchor.

    Unlisted quantities are regulated to zero, so by default every CoP is held at its anchor.
    Pairs are named ``"a-b"`` with contact names a, b in either order.

    Automatic tensions (``internal_force_planning``): with ``auto_all`` every tension is chosen
    automatically and a listed tension is an offset from its automatic value; otherwise the pairs
    in ``auto_pairs`` are automatic (their listed value, if any, an offset) and the others fixed.
    ``shift`` (one value per internal-force row, ``internal_force_labels`` order) is added to the
    request before it is checked for feasibility (a blend from where the robot is), ``correction``
    to the checked reference: the closed-loop term of a force feedback on sensed wrenches.
    """

    tensions: dict[str, float] = field(default_factory=dict)
    normal_moments: dict[str, float] = field(default_factory=dict)
    cop: dict[str, tuple[float, float]] = field(default_factory=dict)
    auto_all: bool = False
    auto_pairs: frozenset[str] = frozenset()
    shift: np.ndarray | None = None
    correction: np.ndarray | None = None
    #: the last ``prepared`` call: (contacts, request key) and its result; the request fields are
    #: mutated in place (a runner samples a tension track every tick), so the key is their content
    _arrays_memo: tuple | None = field(default=None, init=False, repr=False, compare=False)

    def arrays(self, contacts: tuple[ContactSurface, ...]) -> tuple[np.ndarray, ...]:
        """Per contact: CoP targets (k, 2), whether set (k,), normal moments (k,); per pair (k, k):
        tensions, whether automatic, and whether an automatic tension has an offset (shared
        arrays, see ``prepared``)."""
        return self.prepared(contacts)[0]

    def prepared(self, contacts: tuple[ContactSurface, ...]) -> tuple[tuple[np.ndarray, ...], tuple]:
        """``arrays`` and the request in ``internal_rows`` order (``request_rows``: what does not
        depend on the state), built together.

        Rebuilt only when ``contacts`` (by identity: a contact set's layout keeps its tuple) or
        the request's content changed since the last call: the arrays returned are shared, so they
        are not to be written to."""
        cop = tuple((name, tuple(target)) for name, target in self.cop.items()) if self.cop else ()
        key = (tuple(self.tensions.items()), tuple(self.normal_moments.items()), cop, self.auto_all, self.auto_pairs)
        memo = self._arrays_memo
        if memo is not None and memo[0] is contacts and memo[1] == key:
            return memo[2]
        arrays = self._build_arrays(contacts)
        flat = np.array([contact.kind == "flat" for contact in contacts], dtype=np.bool_)
        prepared = arrays, request_rows(flat, *arrays[2:])
        self._arrays_memo = (contacts, key, prepared)
        return prepared

    def _build_arrays(self, contacts: tuple[ContactSurface, ...]) -> tuple[np.ndarray, ...]:
        names = [c.name for c in contacts]
        k = len(names)
        cop = np.zeros((k, 2))
        has_cop = np.zeros(k, dtype=np.bool_)
        moments = np.zeros(k)
        tensions = np.zeros((k, k))
        listed = np.zeros((k, k), dtype=np.bool_)
        auto = ~np.eye(k, dtype=np.bool_) if self.auto_all else np.zeros((k, k), dtype=np.bool_)
        for i, name in enumerate(names):
            if name in self.cop:
                cop[i] = self.cop[name]
                has_cop[i] = True
            moments[i] = self.normal_moments.get(name, 0.0)
        pairs = {}
        for key in set(self.tensions) | set(self.auto_pairs):
            a, _, b = key.partition("-")
            if a in names and b in names:
                pairs[key] = names.index(a), names.index(b)
        for key, (i, j) in pairs.items():
            if key in self.tensions:
                tensions[i, j] = tensions[j, i] = self.tensions[key]
                listed[i, j] = listed[j, i] = True
            if key in self.auto_pairs:
                auto[i, j] = auto[j, i] = True
        return cop, has_cop, moments, tensions, auto, auto & listed


@dataclass
class InternalForceModel:
    """W_int rows for one contact set at one state, with a label per row."""

    W: np.ndarray  # (n_int, ns)
    labels: list[str]


def internal_force_labels(contacts: tuple[ContactSurface, ...]) -> tuple[str, ...]:
    """Row labels of W_int, in the order ``internal_rows`` builds them (the engine keeps them per
    contact set: ``WholeBodyController.internal_labels``)."""
    labels = []
    for contact in contacts:
        if contact.kind == "flat":
            name = contact.name
            labels += [f"cop_moment_x:{name}", f"cop_moment_y:{name}", f"normal_moment:{name}"]
    labels += [f"tension:{a.name}-{b.name}" for a, b in combinations(contacts, 2)]
    return tuple(labels)


def internal_rows(anchors: np.ndarray, rotations: np.ndarray, flat: np.ndarray, row_starts: np.ndarray,
                  ns: int) -> np.ndarray:
    """W_int (``internal_rows_into``, a new array)."""
    k = anchors.shape[0]
    W = np.zeros((3 * int(np.count_nonzero(flat)) + k * (k - 1) // 2, ns))
    internal_rows_into(anchors, rotations, flat.astype(np.int64), row_starts, W)
    return W


@njit(cache=True)
def internal_rows_into(anchors: np.ndarray, rotations: np.ndarray, flat: np.ndarray, row_starts: np.ndarray,
                       W: np.ndarray) -> None:
    """W_int: per flat contact the surface-frame moments (rows m·x, m·y, m·z with the columns of
    its rotation, Eq 22), then one tension row per pair of contacts (``flat``: 1 for flat)."""
    k = anchors.shape[0]
    W[:] = 0.0
    row = 0
    for i in range(k):
        if flat[i]:
            start = row_starts[i] + 3
            for axis in range(3):
                for a in range(3):
                    W[row + axis, start + a] = rotations[i, a, axis]
            row += 3
    for i in range(k):
        for j in range(i + 1, k):
            dx, dy, dz = anchors[j, 0] - anchors[i, 0], anchors[j, 1] - anchors[i, 1], anchors[j, 2] - anchors[i, 2]
            scale = 0.5 / np.sqrt(dx * dx + dy * dy + dz * dz)
            for a, value in ((0, dx), (1, dy), (2, dz)):
                W[row, row_starts[j] + a] = value * scale
                W[row, row_starts[i] + a] = -value * scale
            row += 1


@njit(cache=True)
def internal_reference(flat: np.ndarray, normal_moments: np.ndarray, tensions: np.ndarray) -> np.ndarray:
    """The constant part of F_int,ref (Eq 51) in ``internal_rows`` order: the normal moments and
    tensions asked for, tangential moments 0 (CoPs at the anchors); ``regulated_rows_into`` adds the part
    that CoP targets make proportional to the normal forces."""
    k = flat.shape[0]
    reference = np.zeros(3 * int(flat.sum()) + k * (k - 1) // 2)
    row = 0
    for i in range(k):
        if flat[i]:
            reference[row + 2] = normal_moments[i]
            row += 3
    for i in range(k):
        for j in range(i + 1, k):
            reference[row] = tensions[i, j]
            row += 1
    return reference


@njit(cache=True)
def automatic_rows(flat: np.ndarray, auto: np.ndarray) -> np.ndarray:
    """Bool per ``internal_rows`` row: the tension rows whose pair is automatic in ``auto`` (k, k)."""
    k = flat.shape[0]
    row = 3 * int(flat.sum())
    rows = np.zeros(row + k * (k - 1) // 2, dtype=np.bool_)
    for i in range(k):
        for j in range(i + 1, k):
            rows[row] = auto[i, j]
            row += 1
    return rows


@njit(cache=True)
def request_rows(flat: np.ndarray, normal_moments: np.ndarray, tensions: np.ndarray, auto: np.ndarray,
                 offset: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """The state-independent part of a request, in ``internal_rows`` order: the constant
    reference (``internal_reference``), the automatic and offset tension rows (``automatic_rows``)
    and whether any row is automatic."""
    automatic = automatic_rows(flat, auto)
    return (internal_reference(flat, normal_moments, tensions), automatic, automatic_rows(flat, offset),
            bool(automatic.any()))


def regulated_rows(anchors: np.ndarray, rotations: np.ndarray, flat: np.ndarray, row_starts: np.ndarray, ns: int,
                   cop: np.ndarray, has_cop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """W_int and W_int - C (``regulated_rows_into``, new arrays)."""
    k = anchors.shape[0]
    rows = 3 * int(np.count_nonzero(flat)) + k * (k - 1) // 2
    W, W_regulated = np.zeros((rows, ns)), np.zeros((rows, ns))
    regulated_rows_into(anchors, rotations, flat.astype(np.int64), row_starts, cop, has_cop, W, W_regulated)
    return W, W_regulated


@njit(cache=True)
def regulated_rows_into(anchors: np.ndarray, rotations: np.ndarray, flat: np.ndarray, row_starts: np.ndarray,
                        cop: np.ndarray, has_cop: np.ndarray, W: np.ndarray, W_regulated: np.ndarray) -> None:
    """W_int (``internal_rows_into``) and the rows Eq 57 regulates, W_int - C: a
    CoP target p (surface frame, from the anchor) asks the tangential moments m_x = p_y f_n,
    m_y = -p_x f_n (Eq 16-17 solved for the moments) of the normal force f_n = n·f the contact
    carries *with* the internal-force torques, which move normal forces between contacts: as
    rows linear in the wrenches, Eq 57 solved with W_int - C reaches the targets at the final
    normal forces, not at a prediction."""
    internal_rows_into(anchors, rotations, flat, row_starts, W)
    copy_matrix(W, W_regulated)
    row = 0
    for i in range(flat.shape[0]):
        if flat[i]:
            if has_cop[i]:
                start = row_starts[i]
                for a in range(3):
                    normal = rotations[i, a, 2]
                    W_regulated[row, start + a] -= cop[i, 1] * normal
                    W_regulated[row + 1, start + a] += cop[i, 0] * normal
            row += 3


def stack_sensed(contacts: tuple[ContactSurface, ...], wrenches: np.ndarray) -> np.ndarray:
    """Sensed (k, 6) wrenches at the anchors stacked like ``F_c``: 6 rows per flat, 3 (the force)
    per point contact."""
    return np.concatenate([w[: c.dim] for c, w in zip(contacts, wrenches)]) if contacts else np.zeros(0)


def internal_force_model(robot: RobotModel, space: ContactSpace) -> InternalForceModel:
    """W_int for the contact set of ``space`` (virtual linkage anchored at the CoPs)."""
    geometry = contact_geometry(robot, space.contacts)
    W = internal_rows(geometry.anchors, geometry.rotations, geometry.flat, geometry.row_starts, space.n_constraints)
    return InternalForceModel(W=W, labels=list(internal_force_labels(space.contacts)))


class InternalWork(NamedTuple):
    """A tick's internal-force arrays (Eq 53-57) for one contact set and its internal-force rows;
    ``internal``: at most the rows of J_s (the dimension of null(Φ) is at most that)."""

    W: np.ndarray  # (n_int, ns) W_int
    W_regulated: np.ndarray  # (n_int, ns) W_int - C
    task_wrenches: np.ndarray  # (ns,) Eq 6 for the task torques
    wrench_change: np.ndarray  # (ns,) what the internal-force torques add
    torques: np.ndarray  # (n,) L*ᵀ Γ_int = Z γ
    residual: np.ndarray  # (n_int,) reference - current
    wrench_map: np.ndarray  # (ns · internal,) -J̄_s[6:]ᵀ Z, row-major (ns, nz)
    D: np.ndarray  # (n_int · internal,) W_int (-J̄_s[6:]ᵀ Z), row-major (n_int, nz)
    normal: np.ndarray  # (4, internal²) scratch: Dᵀ D, (Dᵀ D)⁻¹, its factor and work
    gamma: np.ndarray  # (2, internal) γ and Dᵀ residual


#: Table rows of an ``InternalWork``.
INTERNAL_FIELDS = len(InternalWork._fields)


def internal_work_shapes(rows: int, ns: int, n: int) -> dict[str, tuple[type, tuple[int, ...]]]:
    """The ``InternalWork`` layout of ``rows`` internal-force coordinates on ``ns`` contact rows."""
    return {"W": (float, (rows, ns)), "W_regulated": (float, (rows, ns)), "task_wrenches": (float, (ns,)),
            "wrench_change": (float, (ns,)), "torques": (float, (n,)), "residual": (float, (rows,)),
            "wrench_map": (float, (ns * ns,)), "D": (float, (rows * ns,)), "normal": (float, (4, ns * ns)),
            "gamma": (float, (2, ns))}


@njit(cache=True)
def internal_views(floats: np.ndarray, ints: np.ndarray, table: np.ndarray, base: int) -> InternalWork:
    """``InternalWork`` of a buffer whose table holds it from row ``base``."""
    return InternalWork(matrix(floats, table, base), matrix(floats, table, base + 1), vector(floats, table, base + 2),
                        vector(floats, table, base + 3), vector(floats, table, base + 4),
                        vector(floats, table, base + 5), vector(floats, table, base + 6),
                        vector(floats, table, base + 7), matrix(floats, table, base + 8),
                        matrix(floats, table, base + 9))


@njit(cache=True, fastmath=FAST)
def internal_force_into(Jbar_s_T: np.ndarray, Z: np.ndarray, reference: np.ndarray, work: InternalWork) -> None:
    """γ of Eq 57 by the left pseudo-inverse of D = W (-J̄_s[6:]ᵀ Z) (``W``: the regulated rows
    ``work.W_regulated``; ``Z``: rows spanning null(Φ)), for the wrenches ``work.task_wrenches``:
    writes the torques Z γ and the contact wrench change they cause."""
    W, wrenches = work.W_regulated, work.task_wrenches
    rows, ns = W.shape
    nz = Z.shape[0]
    n = uint64(Z.shape[1])
    residual = work.residual
    for i in range(rows):
        total = 0.0
        for j in range(ns):
            total += W[i, j] * wrenches[j]
        residual[i] = reference[i] - total
    work.torques[:] = 0.0
    work.wrench_change[:] = 0.0
    if nz == 0 or rows == 0:
        return
    wrench_map = block(work.wrench_map, ns, nz)  # F_c = -(J̄_sᵀ(UᵀΓ - h) + Λ_s J̇_s v)
    for r in range(ns):
        for c in range(nz):
            total = 0.0
            for j in range(n):
                total += Jbar_s_T[r, uint64(6) + j] * Z[c, j]
            wrench_map[r, c] = -total
    D = block(work.D, rows, nz)
    product_into(W, wrench_map, D)
    gram, normal = square(work.normal[0], nz), square(work.normal[1], nz)
    gamma, projected = work.gamma[0, :nz], work.gamma[1, :nz]
    for c in range(nz):
        total = 0.0
        for i in range(rows):
            total += D[i, c] * residual[i]
        projected[c] = total
        for d in range(c + 1):
            total = 0.0
            for i in range(rows):
                total += D[i, c] * D[i, d]
            gram[c, d] = total
    if cholesky_inverse_into(gram, normal, square(work.normal[2], nz), square(work.normal[3], nz)):
        for c in range(nz):
            total = 0.0
            for d in range(nz):
                total += normal[c, d] * projected[d]
            gamma[c] = total
    else:  # D rank deficient (its Cholesky failed): least squares by SVD (allocates; rare)
        copy_vector(np.linalg.lstsq(D.copy(), residual.copy(), rcond=1e-10)[0], gamma)
    for c in range(nz):
        value = gamma[c]
        for j in range(n):
            work.torques[j] += value * Z[c, j]
        for r in range(ns):
            work.wrench_change[r] += value * wrench_map[r, c]
