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

import numpy as np
from numba import njit

from wbosc.controller.contact_space import ContactSpace, contact_geometry
from wbosc.controller.linalg import cholesky_inverse
from wbosc.controller.robot_description import ContactSurface
from wbosc.controller.robot_model import RobotModel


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


@njit(cache=True)
def internal_rows(anchors: np.ndarray, rotations: np.ndarray, flat: np.ndarray, row_starts: np.ndarray,
                  ns: int) -> np.ndarray:
    """W_int: per flat contact the surface-frame moments (rows m·x, m·y, m·z with the columns of
    its rotation, Eq 22), then one tension row per pair of contacts."""
    k = anchors.shape[0]
    rows = 3 * int(flat.sum()) + k * (k - 1) // 2
    W = np.zeros((rows, ns))
    row = 0
    for i in range(k):
        if flat[i]:
            start = row_starts[i] + 3
            for axis in range(3):
                W[row + axis, start : start + 3] = rotations[i][:, axis]
            row += 3
    for i in range(k):
        for j in range(i + 1, k):
            direction = anchors[j] - anchors[i]
            direction = direction * (0.5 / np.sqrt(direction @ direction))
            W[row, row_starts[j] : row_starts[j] + 3] = direction
            W[row, row_starts[i] : row_starts[i] + 3] = -direction
            row += 1
    return W


@njit(cache=True)
def internal_reference(flat: np.ndarray, normal_moments: np.ndarray, tensions: np.ndarray) -> np.ndarray:
    """The constant part of F_int,ref (Eq 51) in ``internal_rows`` order: the normal moments and
    tensions asked for, tangential moments 0 (CoPs at the anchors); ``cop_rows`` adds the part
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


@njit(cache=True)
def regulated_rows(anchors: np.ndarray, rotations: np.ndarray, flat: np.ndarray, row_starts: np.ndarray, ns: int,
                   cop: np.ndarray, has_cop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """W_int (``internal_rows``) and the rows Eq 57 regulates, W_int - C (``cop_rows``), at this
    tick's contact placements, in one call."""
    W = internal_rows(anchors, rotations, flat, row_starts, ns)
    return W, W - cop_rows(rotations, flat, row_starts, cop, has_cop, W.shape[0], ns)


def stack_sensed(contacts: tuple[ContactSurface, ...], wrenches: np.ndarray) -> np.ndarray:
    """Sensed (k, 6) wrenches at the anchors stacked like ``F_c``: 6 rows per flat, 3 (the force)
    per point contact."""
    return np.concatenate([w[: c.dim] for c, w in zip(contacts, wrenches)]) if contacts else np.zeros(0)


@njit(cache=True)
def cop_rows(rotations: np.ndarray, flat: np.ndarray, row_starts: np.ndarray, cop: np.ndarray, has_cop: np.ndarray,
             rows: int, ns: int) -> np.ndarray:
    """C with F_int,ref = ``internal_reference`` + C F_c. A CoP target p (surface frame, from the
    anchor) asks the tangential moments m_x = p_y f_n, m_y = -p_x f_n (Eq 16-17 solved for the
    moments) of the normal force f_n = n·f the contact carries *with* the internal-force
    torques, which move normal forces between contacts: as rows linear in the wrenches, Eq 57
    solved with W_int - C reaches the targets at the final normal forces, not at a prediction."""
    C = np.zeros((rows, ns))
    row = 0
    for i in range(flat.shape[0]):
        if flat[i]:
            if has_cop[i]:
                start = row_starts[i]
                normal = rotations[i][:, 2]
                C[row, start : start + 3] = cop[i, 1] * normal
                C[row + 1, start : start + 3] = -cop[i, 0] * normal
            row += 3
    return C


def internal_force_model(robot: RobotModel, space: ContactSpace) -> InternalForceModel:
    """W_int for the contact set of ``space`` (virtual linkage anchored at the CoPs)."""
    geometry = contact_geometry(robot, space.contacts)
    W = internal_rows(geometry.anchors, geometry.rotations, geometry.flat, geometry.row_starts, space.n_constraints)
    return InternalForceModel(W=W, labels=list(internal_force_labels(space.contacts)))


@njit(cache=True)
def internal_force_kernel(W, Jbar_s_joints, Z, task_wrenches, reference):
    """γ of Eq 57 by the left pseudo-inverse of D = W_int (-J̄_s[6:]ᵀ Z), with the torques Z γ,
    the contact wrench change they cause and the resulting internal forces."""
    current = W @ task_wrenches
    if Z.shape[1] == 0 or W.shape[0] == 0:
        return np.zeros(Z.shape[0]), np.zeros(task_wrenches.shape[0]), current
    wrench_map = -(Jbar_s_joints.T @ Z)  # F_c = -(J̄_sᵀ(UᵀΓ - h) + Λ_s J̇_s v)
    D = W @ wrench_map
    residual = reference - current
    normal, ok = cholesky_inverse(D.T @ D)
    if ok:
        gamma = normal @ (D.T @ residual)
    else:
        gamma = np.linalg.lstsq(D, residual, rcond=1e-10)[0]
    return Z @ gamma, wrench_map @ gamma, current + D @ gamma
