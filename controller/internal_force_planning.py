"""Feasible internal-force references from the virtual linkage (seed Eq 18-30).

Before each tick's torques are computed, the internal-force references are checked against the
contacts (and chosen, for automatic tensions), with the grasp/contact matrix of Eq 18-21:

    [F_com; F_int] = G F_c,   G = [W_com; W_int]                         (Eq 18, 20)

``W_com`` sums the contact wrenches into the net force and moment about the centre of mass
(Eq 21), ``W_int`` gives the internal forces (``internal_forces.internal_rows``). The net wrench
``F_com`` is fixed by the tasks (it is whatever moves the CoM and the body as commanded); the
internal forces only move the contact wrenches inside ``null(W_com)``, so the wrenches that an
internal-force reference produces are (Eq 25, for the rectangular G of mixed contacts)

    F_c = W_com⁺ F_com + N (W_int N)⁺ (F_int,ref - W_int W_com⁺ F_com),   N = null(W_com)

— the same wrenches Eq 57 produces in the model. ``κ(W_int N)`` is the condition number of the
internal-force rows: large when the coordinates barely describe some internal wrench (four
coplanar contact points, whose out-of-plane squeeze no tension sees).

Every contact of ``F_c`` is checked (Eq 26-30): unilaterality (normal force > 0), the friction
cone (``|f_t| <= μ f_n``) and, for flat contacts, the CoP inside the sole. A request that violates
them is not applied: the tensions are pulled back towards a feasible fallback (the automatic
tensions) until every contact keeps a margin, and the violation is reported. When even the
fallback is infeasible (e.g. the net wrench needs a CoP outside a single sole), no tension can
help: the request is applied as it is and reported.

Automatic tensions (``tensions: auto``) are the minimum-norm feasible set: the tensions that
minimise the tangential forces the contacts need (so every contact sits as deep inside its cone as
the tasks allow), spread the load evenly where friction leaves it free, and keep every contact
pressed with at least a small normal force (``automatic_tensions``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from wbosc.controller.kernel_cache import njit
from wbosc.controller.linalg import (
    JACOBI_ROWS,
    cholesky_inverse_into,
    copy_matrix,
    jacobi_into,
    orthonormal_rows_into,
    product_into,
    product_transposed_into,
    solve_into,
)
from wbosc.controller.work_arrays import WorkArrays, block, matrix, square, vector

#: Eigenvalues of (W_int N)ᵀ(W_int N) below this fraction of the largest are treated as zero (κ above 1e7).
RANK_TOLERANCE = 1e-14
#: Tikhonov weight (1/N) keeping automatic tensions bounded along directions nothing else sees.
AUTO_REGULARISATION = 1e-6
#: Least normal force (N) automatic tensions leave on every contact: a contact kept pressed,
#: never pulled, so that a small disturbance does not lift it.
AUTO_MIN_NORMAL = 5.0
#: Phase-one start of the automatic-tension fit: this much (N) above the least normal force.
AUTO_START_MARGIN = 1.0
#: Weight (1/N) of the even-load term γ Σ f_n²: small, so that friction decides and only what
#: friction leaves free (e.g. how the load splits between two diagonals of four contacts) is spread.
AUTO_NORMAL_WEIGHT = 1e-4
#: Log-barrier weight (N) of the normal-force floor.
AUTO_BARRIER = 0.1
#: Newton steps per tick (warm-started from the last tick, one or two usually suffice).
AUTO_NEWTON_STEPS = 8
#: Newton decrement (N) below which the automatic tensions are converged.
AUTO_TOLERANCE = 1e-6
#: Bisection steps when pulling an infeasible request back towards the fallback.
BISECTION_STEPS = 10
#: Margins a pulled-back request keeps on every contact (when the fallback has them): a normal force
#: of at least PULLBACK_MIN_NORMAL (N, Eq 26) and a tangential force of at most PULLBACK_FRICTION_SHARE
#: of the cone's (Eq 27). Pulled back only to the edge, a contact is on the verge of lifting or
#: slipping, and a hand held there bounces on the table.
PULLBACK_MIN_NORMAL = 10.0
PULLBACK_FRICTION_SHARE = 0.5
#: Least normal force (N) the fallback of a pulled-back request leaves on every contact: its
#: automatic tensions keep the pull-back margin and more, so that the request is pulled back with
#: margins, not to the edge. (With AUTO_MIN_NORMAL's 5 N, a hand of a held-pulling request sat at
#: 6-11 N in the model and, the model's own error on it being about as large, lifted and bounced.)
FALLBACK_MIN_NORMAL = PULLBACK_MIN_NORMAL + 2.0
#: Most the applied fraction of a pulled-back request rises per tick (it falls at once when the
#: prediction needs it): 1 / 500 ticks, the whole step from the fallback in 0.5 s at 1 kHz.
FRACTION_RISE_PER_TICK = 0.002

#: Violation codes, per contact.
FEASIBLE, PULLS, OUTSIDE_CONE, COP_OUTSIDE = 0, 1, 2, 3
VIOLATION_NAMES = {PULLS: "pulls (normal force < 0)", OUTSIDE_CONE: "outside its friction cone",
                   COP_OUTSIDE: "CoP outside the contact surface"}


@njit(cache=True)
def com_rows(anchors: np.ndarray, flat: np.ndarray, row_starts: np.ndarray, ns: int, com: np.ndarray) -> np.ndarray:
    """W_com (``com_rows_into``, a new array)."""
    W = np.empty((6, ns))
    com_rows_into(anchors, flat, row_starts, com, W)
    return W


@njit(cache=True)
def com_rows_into(anchors: np.ndarray, flat: np.ndarray, row_starts: np.ndarray, com: np.ndarray,
                  W: np.ndarray) -> None:
    """W_com (6, ns): stacked contact wrenches -> net force and moment about the CoM (Eq 21)."""
    W[:] = 0.0
    for i in range(anchors.shape[0]):
        s = row_starts[i]
        rx, ry, rz = anchors[i, 0] - com[0], anchors[i, 1] - com[1], anchors[i, 2] - com[2]
        for a in range(3):
            W[a, s + a] = 1.0
        W[3, s + 1] = -rz
        W[3, s + 2] = ry
        W[4, s + 0] = rz
        W[4, s + 2] = -rx
        W[5, s + 0] = -ry
        W[5, s + 1] = rx
        if flat[i]:
            for a in range(3):
                W[3 + a, s + 3 + a] = 1.0


class LinkageWork(NamedTuple):
    """The arrays of the virtual linkage (``linkage_into``) for ``ns`` contact rows and ``rows``
    internal-force coordinates; those of varying width (the dimension of null(W_com) is at most
    ns) row-major in flat fields."""

    W_com: np.ndarray  # (6, ns) Eq 21
    gram: np.ndarray  # (3, 36) W_com W_comᵀ, its factor, work
    gram_inverse: np.ndarray  # (6, 6)
    W_com_pinv: np.ndarray  # (ns, 6)
    base: np.ndarray  # (6, 6) the first (flat) contact's columns of W_com
    others: np.ndarray  # (6 · ns,) the other columns
    parameters: np.ndarray  # (6 · ns,) base⁻¹ others
    solve_square: np.ndarray  # (6, 6) scratch
    spanning: np.ndarray  # (ns, ns) rows spanning null(W_com)
    basis: np.ndarray  # (ns, ns) N as orthonormal rows (the first ``internal``)
    M: np.ndarray  # (rows · ns,) W_int N, (rows, internal)
    normal: np.ndarray  # (2, ns²) Mᵀ M, diagonalised; its eigenvectors
    M_pinv: np.ndarray  # (ns · rows,) (W_int N)⁺, (internal, rows)
    projector: np.ndarray  # (rows, rows) (W_int N)(W_int N)⁺


#: Table rows of a ``LinkageWork``.
LINKAGE_FIELDS = len(LinkageWork._fields)


def linkage_work_shapes(rows: int, ns: int) -> dict[str, tuple[type, tuple[int, ...]]]:
    """The ``LinkageWork`` layout."""
    return {"W_com": (float, (6, ns)), "gram": (float, (3, 36)), "gram_inverse": (float, (6, 6)),
            "W_com_pinv": (float, (ns, 6)), "base": (float, (6, 6)), "others": (float, (6 * ns,)),
            "parameters": (float, (6 * ns,)), "solve_square": (float, (6, 6)), "spanning": (float, (ns, ns)),
            "basis": (float, (ns, ns)), "M": (float, (rows * ns,)), "normal": (float, (2, ns * ns)),
            "M_pinv": (float, (ns * rows,)), "projector": (float, (rows, rows))}


@njit(cache=True)
def linkage_views(floats: np.ndarray, ints: np.ndarray, table: np.ndarray, base: int) -> LinkageWork:
    """``LinkageWork`` of a buffer whose table holds it from row ``base``."""
    return LinkageWork(matrix(floats, table, base), matrix(floats, table, base + 1), matrix(floats, table, base + 2),
                       matrix(floats, table, base + 3), matrix(floats, table, base + 4),
                       vector(floats, table, base + 5), vector(floats, table, base + 6),
                       matrix(floats, table, base + 7), matrix(floats, table, base + 8),
                       matrix(floats, table, base + 9), vector(floats, table, base + 10),
                       matrix(floats, table, base + 11), vector(floats, table, base + 12),
                       matrix(floats, table, base + 13))


@njit(cache=True)
def linkage_into(W_com: np.ndarray, W_int: np.ndarray, first_is_flat: bool, work: LinkageWork) -> tuple[float, int]:
    """The pieces of Eq 25 for one contact set, into ``work``: W_com⁺, an orthonormal basis N of
    null(W_com) (its rows ``basis[:internal]``), (W_int N)⁺, the projector (W_int N)(W_int N)⁺
    onto the internal forces internal wrenches can change (with two feet, 7 coordinates of rank 6:
    one combination of the moments is the net moment's) and κ(W_int N) (1 without internal
    forces).

    W_com has full row rank whenever the contacts can support the robot (a flat contact, or three
    points not on a line): W_com⁺ = W_comᵀ (W_com W_comᵀ)⁻¹ is one 6 x 6 Cholesky. With a flat
    contact first its 6 columns B_1 are invertible and null(W_com) is spanned by the columns
    read off them (λ_1 = -B_1⁻¹ Σ_i B_i λ_i), as ``contact_space`` does for J_s, then made
    orthonormal (Gram-Schmidt); the predictions do not depend on the basis, κ needs an orthonormal
    one. (W_int N)⁺ and κ come from one symmetric eigendecomposition of (W_int N)ᵀ (W_int N)
    (Jacobi rotations up to ``JACOBI_ROWS`` rows, else LAPACK; eigenvalues below RANK_TOLERANCE of
    the largest truncated), every tick: nothing is kept from an earlier one. No SVD.

    Returns κ and the dimension of null(W_com)."""
    ns, rows = W_com.shape[1], W_int.shape[0]
    gram = square(work.gram[0], 6)
    product_transposed_into(W_com, W_com, gram)
    work.projector[:] = 0.0
    if not cholesky_inverse_into(gram, work.gram_inverse, square(work.gram[1], 6), square(work.gram[2], 6)):
        work.W_com_pinv[:] = 0.0  # contacts that cannot carry every net wrench (e.g. two points): no internal forces
        return np.inf, 0
    for j in range(ns):  # W_comᵀ (W_com W_comᵀ)⁻¹
        for a in range(6):
            total = 0.0
            for b in range(6):
                total += W_com[b, j] * work.gram_inverse[b, a]
            work.W_com_pinv[j, a] = total
    if first_is_flat:  # spanning vectors as rows: λ_1 = -B_1⁻¹ Σ_i B_i λ_i
        others = ns - 6
        spanning = work.spanning[:others]
        right, parameters = block(work.others, 6, others), block(work.parameters, 6, others)
        for a in range(6):
            for b in range(6):
                work.base[a, b] = W_com[a, b]
            for c in range(others):
                right[a, c] = W_com[a, 6 + c]
        solve_into(work.base, right, parameters, work.solve_square)
        spanning[:] = 0.0
        for c in range(others):
            for a in range(6):
                spanning[c, a] = -parameters[a, c]
            spanning[c, 6 + c] = 1.0
    else:
        spanning = work.spanning
        for i in range(ns):
            for j in range(ns):
                total = 0.0
                for a in range(6):
                    total += work.W_com_pinv[j, a] * W_com[a, i]
                spanning[i, j] = (1.0 if i == j else 0.0) - total  # (I - W_com⁺ W_com)ᵀ
    internal = orthonormal_rows_into(spanning, work.basis, 1e-9)
    if internal == 0 or rows == 0:
        return 1.0, internal
    basis = work.basis[:internal]
    M = block(work.M, rows, internal)
    product_transposed_into(W_int, basis, M)
    normal, vectors = square(work.normal[0], internal), square(work.normal[1], internal)
    for a in range(internal):
        for b in range(internal):
            total = 0.0
            for i in range(rows):
                total += M[i, a] * M[i, b]
            normal[a, b] = total
    if internal > JACOBI_ROWS:
        values, eigenvectors = np.linalg.eigh(normal.copy())
        copy_matrix(eigenvectors, vectors)
    else:
        jacobi_into(normal, vectors, True)
        values = np.empty(internal)
        for a in range(internal):
            values[a] = normal[a, a]
    low, high = values.min(), values.max()
    M_pinv = block(work.M_pinv, internal, rows)  # Σ_kept v vᵀ / λ Mᵀ
    M_pinv[:] = 0.0
    for e in range(internal):
        if values[e] > RANK_TOLERANCE * high:
            for a in range(internal):
                weight = vectors[a, e] / values[e]
                for b in range(internal):
                    factor = weight * vectors[b, e]
                    for i in range(rows):
                        M_pinv[a, i] += factor * M[i, b]
    product_into(M, M_pinv, work.projector)
    return (np.sqrt(high / low) if low > RANK_TOLERANCE * high else np.inf), internal


@njit(cache=True)
def linkage(W_com: np.ndarray, W_int: np.ndarray, first_is_flat: bool):
    """``linkage_into`` returning new arrays: W_com⁺, N (columns), (W_int N)⁺, the projector, κ."""
    ns, rows = W_com.shape[1], W_int.shape[0]
    work = LinkageWork(np.empty((6, ns)), np.empty((3, 36)), np.empty((6, 6)), np.empty((ns, 6)), np.empty((6, 6)),
                       np.empty(6 * ns), np.empty(6 * ns), np.empty((6, 6)), np.empty((ns, ns)), np.empty((ns, ns)),
                       np.empty(rows * ns), np.empty((2, ns * ns)), np.empty(ns * rows), np.empty((rows, rows)))
    kappa, internal = linkage_into(W_com, W_int, first_is_flat, work)
    N = np.ascontiguousarray(work.basis[:internal].T)
    return work.W_com_pinv, N, work.M_pinv[: internal * rows].reshape((internal, rows)), work.projector, kappa


@njit(cache=True)
def predict_wrenches(W_com_pinv, N, M_pinv, W_int, net, reference):
    """Contact wrenches the net wrench ``net`` (6,) and internal forces ``reference`` produce (Eq 25)."""
    particular = W_com_pinv @ net
    return particular + N @ (M_pinv @ (reference - W_int @ particular))


@njit(cache=True)
def violations(wrenches, rotations, flat, half_sizes, row_starts, friction, min_normal=0.0):
    """``violations_into`` returning new codes."""
    codes = np.zeros(rotations.shape[0], dtype=np.int64)
    violations_into(wrenches, rotations, flat, half_sizes, row_starts, friction, min_normal, codes)
    return codes


@njit(cache=True)
def violations_into(wrenches, rotations, flat, half_sizes, row_starts, friction, min_normal, codes) -> None:
    """Per contact: the first violated condition of Eq 26-30 (a code above, FEASIBLE if none); a
    normal force not above ``min_normal`` counts as pulling (a margin on Eq 26)."""
    for i in range(rotations.shape[0]):
        s = row_starts[i]
        R = rotations[i]
        f0, f1, f2 = wrenches[s], wrenches[s + 1], wrenches[s + 2]
        tx = R[0, 0] * f0 + R[1, 0] * f1 + R[2, 0] * f2
        ty = R[0, 1] * f0 + R[1, 1] * f1 + R[2, 1] * f2
        normal = R[0, 2] * f0 + R[1, 2] * f1 + R[2, 2] * f2
        codes[i] = FEASIBLE
        if not normal > min_normal:
            codes[i] = PULLS
        elif np.sqrt(tx * tx + ty * ty) > friction * normal:
            codes[i] = OUTSIDE_CONE
        elif flat[i]:
            m0, m1, m2 = wrenches[s + 3], wrenches[s + 4], wrenches[s + 5]
            mx = R[0, 0] * m0 + R[1, 0] * m1 + R[2, 0] * m2
            my = R[0, 1] * m0 + R[1, 1] * m1 + R[2, 1] * m2
            if abs(my) > half_sizes[i, 0] * normal or abs(mx) > half_sizes[i, 1] * normal:
                codes[i] = COP_OUTSIDE


@njit(cache=True)
def _tension_rows(flat: np.ndarray) -> np.ndarray:
    """Row of each pair's tension in W_int (``internal_rows`` order), as a (k, k) table."""
    k = flat.shape[0]
    rows = -np.ones((k, k), dtype=np.int64)
    row = 3 * int(flat.sum())
    for i in range(k):
        for j in range(i + 1, k):
            rows[i, j] = rows[j, i] = row
            row += 1
    return rows


@njit(cache=True)
def _surface_maps(W_com_pinv, N, M_pinv, W_int, net, reference, columns, rotations, row_starts):
    """The affine maps from the tensions in ``columns`` to each contact's surface-frame force
    (Eq 22, 25): tangential ``T x + τ`` (k, 2, m) / (k, 2) and normal ``ν·x + η`` (k, m) / (k,)."""
    base = reference.copy()
    base[columns] = 0.0
    F0 = predict_wrenches(W_com_pinv, N, M_pinv, W_int, net, base)
    NM = N @ M_pinv
    m = columns.size
    B = np.zeros((F0.shape[0], m))
    for c in range(m):
        B[:, c] = NM[:, columns[c]]
    k = rotations.shape[0]
    T = np.zeros((k, 2, m))
    tau = np.zeros((k, 2))
    nu = np.zeros((k, m))
    eta = np.zeros(k)
    for i in range(k):
        s = row_starts[i]
        for axis in range(3):
            direction = np.ascontiguousarray(rotations[i][:, axis])
            row = direction @ B[s : s + 3]
            value = direction @ F0[s : s + 3]
            if axis < 2:
                T[i, axis] = row
                tau[i, axis] = value
            else:
                nu[i] = row
                eta[i] = value
    return T, tau, nu, eta


@njit(cache=True)
def _floored_least_squares(T, tau, nu, eta, min_normal):
    """Phase one: the tensions with the least tangential force (and spread load) that keep every
    normal force above ``min_normal + AUTO_START_MARGIN`` (a one-sided active set grown over a
    few least-squares passes)."""
    k, _, m = T.shape
    rows = 3 * k
    A = np.zeros((rows, m))
    b = np.zeros(rows)
    weights = np.ones(rows)
    targets = np.zeros(rows)
    for i in range(k):
        A[3 * i] = T[i, 0]
        A[3 * i + 1] = T[i, 1]
        A[3 * i + 2] = nu[i]
        b[3 * i], b[3 * i + 1], b[3 * i + 2] = tau[i, 0], tau[i, 1], eta[i]
        weights[3 * i + 2] = 0.1
    floor = min_normal + AUTO_START_MARGIN
    x = np.zeros(m)
    for _ in range(k + 1):
        Aw = A * weights.reshape(-1, 1)
        normal = Aw.T @ Aw
        scale = max(np.trace(normal), 1e-12)
        for c in range(m):
            normal[c, c] += 1e-9 * scale
        x = -np.linalg.solve(normal, Aw.T @ ((b - targets) * weights))
        grown = False
        for i in range(k):
            if targets[3 * i + 2] == 0.0 and nu[i] @ x + eta[i] < floor:
                weights[3 * i + 2], targets[3 * i + 2] = 1e3, floor + 1e-3
                grown = True
        if not grown:
            break
    return x


@njit(cache=True)
def _objective(x, T, tau, nu, eta, min_normal):
    """Σ |f_t,i|² / f_n,i + γ Σ f_n,i² + ε |x|² - μ Σ log(f_n,i - f_min), with its gradient and
    Hessian; infinite outside the feasible set (some f_n,i <= f_min = ``min_normal``)."""
    k, _, m = T.shape
    value = AUTO_REGULARISATION * (x @ x)
    gradient = 2.0 * AUTO_REGULARISATION * x
    hessian = 2.0 * AUTO_REGULARISATION * np.eye(m)
    for i in range(k):
        n = nu[i] @ x + eta[i]
        slack = n - min_normal
        if slack <= 0.0:
            return np.inf, gradient, hessian
        t = T[i] @ x + tau[i]
        value += (t @ t) / n + AUTO_NORMAL_WEIGHT * n * n - AUTO_BARRIER * np.log(slack)
        gradient += 2.0 * (T[i].T @ t) / n - (t @ t) / (n * n) * nu[i] + 2.0 * AUTO_NORMAL_WEIGHT * n * nu[i] \
            - AUTO_BARRIER / slack * nu[i]
        D = T[i] - np.outer(t, nu[i]) / n  # Hessian of |t|²/n = (2/n) Dᵀ D
        hessian += (2.0 / n) * (D.T @ D) + (2.0 * AUTO_NORMAL_WEIGHT + AUTO_BARRIER / (slack * slack)) \
            * np.outer(nu[i], nu[i])
    return value, gradient, hessian


@njit(cache=True)
def automatic_tensions(W_com_pinv, N, M_pinv, W_int, net, reference, auto, rotations, row_starts, warm, min_normal):
    """``reference`` with the tension rows marked in ``auto`` (bool per row) replaced by the
    tensions that keep the contacts deepest inside their friction cones, the other rows held; and
    those tensions (to warm-start the next tick).

    Minimises the convex ``Σ_i |f_t,i|² / f_n,i`` (tangential force squared over normal force:
    friction goes to the contacts loaded most) plus a small even-load term ``γ Σ f_n,i²`` that
    decides what friction leaves free, with every normal force kept above ``min_normal`` by a
    log barrier (``AUTO_MIN_NORMAL`` for a plan, ``FALLBACK_MIN_NORMAL`` for a pull-back's
    fallback): a few damped Newton steps from ``warm`` (the last tick's tensions, when still
    feasible) or from a floored least-squares start. If no tensions keep every contact pressed,
    the least-squares start is returned (the feasibility check then reports it)."""
    columns = np.flatnonzero(auto)
    result = reference.copy()
    if columns.size == 0:
        return result, np.zeros(0)
    T, tau, nu, eta = _surface_maps(W_com_pinv, N, M_pinv, W_int, net, reference, columns, rotations, row_starts)
    x = warm.copy() if warm.shape == (columns.size,) else np.zeros(columns.size)
    value, gradient, hessian = _objective(x, T, tau, nu, eta, min_normal)
    if not np.isfinite(value):
        x = _floored_least_squares(T, tau, nu, eta, min_normal)
        value, gradient, hessian = _objective(x, T, tau, nu, eta, min_normal)
        if not np.isfinite(value):
            result[columns] = x
            return result, x
    for _ in range(AUTO_NEWTON_STEPS):
        try:
            step = -np.linalg.solve(hessian, gradient)
        except Exception:  # singular to machine precision: a barrier term near a contact's floor swamps
            break  # the rest (seen while a robot fell off a table moving ±7 cm); keep the tensions so far
        decrement = -(gradient @ step)
        if decrement < AUTO_TOLERANCE:
            break
        length = 1.0
        while length > 1e-4:
            candidate = x + length * step
            new_value, new_gradient, new_hessian = _objective(candidate, T, tau, nu, eta, min_normal)
            if new_value <= value - 0.25 * length * decrement:
                x, value, gradient, hessian = candidate, new_value, new_gradient, new_hessian
                break
            length *= 0.5
        else:
            break
    result[columns] = x
    return result, x


@njit(cache=True)
def _first_feasible_fraction(W_com_pinv, N, M_pinv, W_int, net, safe, requested, rotations, flat, half_sizes,
                             row_starts, friction, min_normal):
    """Largest s in [0, 1] (bisection) with safe + s (requested - safe) feasible (with friction
    ``friction`` and every normal force above ``min_normal``: margins), assuming s = 0 is. Eq 26-30
    are convex in the wrenches and the wrenches affine in s (Eq 25): every smaller s is feasible too."""
    low, high = 0.0, 1.0
    for _ in range(BISECTION_STEPS):
        middle = 0.5 * (low + high)
        wrenches = predict_wrenches(W_com_pinv, N, M_pinv, W_int, net, safe + middle * (requested - safe))
        if np.any(violations(wrenches, rotations, flat, half_sizes, row_starts, friction, min_normal)):
            high = middle
        else:
            low = middle
    return low


@dataclass
class InternalForcePlan:
    """What this tick's internal-force references are, and whether the request was feasible."""

    reference: np.ndarray  # (n_int,) applied reference, ``internal_rows`` order
    requested: np.ndarray  # (n_int,) what the state asked for (automatic tensions resolved)
    predicted: np.ndarray  # (ns,) contact wrenches the applied reference produces (Eq 25)
    automatic: np.ndarray  # (n_int,) the request with every automatic tension at its automatic value
    controllable: np.ndarray  # (n_int, n_int) projector onto what internal wrenches can change
    violations: dict[str, str] = field(default_factory=dict)  # contact -> what the request violates
    applied_fraction: float = 1.0  # of the step from the fallback to the request that is applied
    condition_number: float = 1.0  # κ(W_int N)
    fallback_feasible: bool = True
    #: contact -> what the wrenches of the final torques violate (Eq 26-30 on what is applied: the
    #: reference with the closed-loop correction, after saturation); empty when they are feasible
    applied_violations: dict[str, str] = field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        return not self.violations


def plan_internal_forces(geometry, W_int: np.ndarray, com: np.ndarray, net: np.ndarray, requested: np.ndarray,
                         auto: np.ndarray, offset: np.ndarray, friction: float, shift: np.ndarray | None = None,
                         warm: dict[str, np.ndarray] | None = None, ceiling: float = 1.0) -> InternalForcePlan:
    """Resolve automatic tensions, check the request (Eq 25-30) and pull an infeasible one back.

    ``requested``: internal-force reference in ``internal_rows`` order, an automatic tension row
    holding its offset; ``auto``: bool per row, automatic tensions; ``offset``: bool per row, the
    automatic tensions whose reference is their automatic value plus the offset (the others are then
    chosen again with those held); ``net``: the net contact wrench about the CoM the tasks need
    (from the last tick). The fallback for an infeasible request is every tension automatic, the
    moments as requested, its automatic tensions leaving ``FALLBACK_MIN_NORMAL`` on every contact
    (``AUTO_MIN_NORMAL`` where no tensions leave that much); the request is pulled back to the
    largest fraction of the step from the fallback that keeps the margins ``PULLBACK_MIN_NORMAL``
    and ``PULLBACK_FRICTION_SHARE``, to the edge of Eq 26-30 if the fallback has no such margin.
    ``ceiling``: the most of that step that may be applied (below 1, a feasible request is applied
    only that far too). ``shift`` is added to the resolved request: an entry blend, itself the
    smooth path from the forces the robot has, pulled back only to the edge (a margin there jumps
    away from those forces: at lean_on_table's touch-down they seated the hands so that the moving
    table's tension error later reached 1.08 N, 0.38 N without; ``InternalForcePlanner`` gives a
    blend no rate limit either). ``warm`` keeps the last automatic solutions between calls (for the
    same contact set), so each tick takes a step or two.
    """
    warm = {} if warm is None else warm
    W_com = com_rows(geometry.anchors, geometry.flat, geometry.row_starts, geometry.Js.shape[0], com)
    W_com_pinv, N, M_pinv, controllable, kappa = linkage(W_com, W_int, geometry.first_is_flat)
    args = (W_com_pinv, N, M_pinv, W_int, net)
    checks = (geometry.rotations, geometry.flat, geometry.half_sizes, geometry.row_starts, friction)
    frame = (geometry.rotations, geometry.row_starts)

    def solve(reference: np.ndarray, rows: np.ndarray, key: str,
              min_normal: float = AUTO_MIN_NORMAL) -> np.ndarray:
        solution, warm[key] = automatic_tensions(*args, reference, rows, *frame, warm.get(key, np.zeros(0)),
                                                 min_normal)
        return solution

    plain = np.where(auto, 0.0, requested)
    resolved = solve(plain, auto, "auto")
    automatic = resolved.copy()
    if offset.any():  # automatic value + offset, the other automatic tensions chosen again around it
        resolved[offset] += requested[offset]
        resolved = solve(resolved, auto & ~offset, "around offsets")
    if shift is not None:
        resolved = resolved + shift
    predicted = predict_wrenches(*args, resolved)
    codes = violations(predicted, *checks)
    plan = InternalForcePlan(resolved, resolved.copy(), predicted, automatic, controllable,
                             condition_number=float(kappa))
    if not codes.any() and ceiling >= 1.0:
        return plan
    names = geometry.names
    plan.violations = _named(names, codes)
    every_tension = np.zeros_like(auto)
    every_tension[_tension_rows(geometry.flat)[np.triu_indices(len(names), 1)]] = True
    if np.array_equal(every_tension, auto) and not offset.any():
        safe = resolved - (shift if shift is not None else 0.0)
    else:
        safe = solve(plain, every_tension, "fallback", FALLBACK_MIN_NORMAL)
        if violations(predict_wrenches(*args, safe), *checks).any():  # no tensions leave that much: a plan's floor
            safe = solve(plain, every_tension, "fallback at a plan's floor")
    if np.array_equal(safe, resolved):  # every tension automatic, nothing added: the request is its fallback
        return plan
    fallback = predict_wrenches(*args, safe)
    if violations(fallback, *checks).any():  # nothing is feasible: keep the request
        plan.fallback_feasible = False
        return plan
    fraction = 1.0
    if codes.any():
        margins = (*checks[:-1], PULLBACK_FRICTION_SHARE * friction, PULLBACK_MIN_NORMAL)
        if shift is not None or violations(fallback, *margins).any():  # to the edge (see the docstring)
            margins = (*checks, 0.0)
        fraction = _first_feasible_fraction(*args, safe, resolved, *margins)
    plan.applied_fraction = min(fraction, max(ceiling, 0.0))
    plan.reference = safe + plan.applied_fraction * (resolved - safe)
    plan.predicted = predict_wrenches(*args, plan.reference)
    return plan


class InternalForcePlanner:
    """The controller's side of this module, tick by tick, for whatever contact set is active.

    With automatic tensions the plan is made before the torques (for the net wrench of the last
    tick, which the tasks change slowly). Without, the request goes to Eq 57 as it is and the
    wrenches it produces are checked after (Eq 26-30 on the engine's own prediction, nearly free);
    only an infeasible request costs a plan, whose pulled-back reference the engine then applies.
    ``W`` is the rows Eq 57 regulates (W_int - C: CoP targets are rows linear in the wrenches,
    ``internal_forces.regulated_rows_into``), so the predictions (Eq 25) put the CoPs where Eq 57 does.

    A pulled-back request is held with margins (``plan_internal_forces``: held at the edge of its
    friction cone, a hand bounced on the table between 0 and 15 N and the robot fell) and applied
    continuously: its fraction falls at once to what this tick's prediction allows but rises by at
    most ``FRACTION_RISE_PER_TICK`` a tick (also while a request that became feasible again is taken
    back up to 1), so the applied reference never jumps towards the request (an entry blend is
    exempt: it is a smooth path already). Every tick still checks
    Eq 26-30 on its prediction and on the wrenches of the final torques (``applied_violations``).

    Keeps what must persist between ticks, all state of this policy, no operator: warm starts of
    the automatic tensions, the last net wrench and the last applied fraction (of the contact set
    of the last tick; a new contact set starts at 1).
    The virtual linkage (N, (W_int N)⁺, κ) is computed afresh every tick.
    """

    def __init__(self, weight: float, friction: float) -> None:
        self.friction = friction
        self._net = np.array([0.0, 0.0, weight, 0.0, 0.0, 0.0])  # before any tick: the robot's weight
        self._warm: dict[tuple[str, ...], dict[str, np.ndarray]] = {}
        self._applied: tuple[tuple[str, ...], float] = ((), 1.0)  # contact set, fraction applied last tick

    def plan(self, geometry, W: np.ndarray, requested: np.ndarray, rows: np.ndarray, offset_rows: np.ndarray,
             shift: np.ndarray | None, net: np.ndarray | None = None, ceiling: float = 1.0) -> InternalForcePlan:
        """The full plan (``plan_internal_forces``) for the last (or the given) net wrench."""
        return plan_internal_forces(geometry, W, self._com, self._net if net is None else net, requested, rows,
                                    offset_rows, self.friction, shift, self._warm.setdefault(geometry.names, {}),
                                    ceiling)

    def preview(self, geometry, W: np.ndarray, request: tuple, shift: np.ndarray | None,
                com: np.ndarray) -> InternalForcePlan:
        """The full plan for ``request`` now, outside the tick sequence (no rate limit)."""
        self._com = com
        requested, rows, offset_rows, _ = request
        return self.plan(geometry, W, requested, rows, offset_rows, _shift(shift, requested))

    def before(self, geometry, W: np.ndarray, request: tuple, shift: np.ndarray | None,
               com: np.ndarray) -> tuple[np.ndarray, InternalForcePlan | None]:
        """The reference to send to Eq 57 this tick and, with automatic tensions, its plan.
        ``request``: this tick's requested internal forces (``internal_rows`` order, the constant
        part of Eq 51, automatic rows holding their offsets), the automatic / offset row masks and
        whether any row is automatic (``internal_forces.request_rows``); ``shift`` (or None)
        is added to the request (``InternalForceReference.shift``)."""
        self._com = com
        requested, rows, offset_rows, automatic = request
        shift = _shift(shift, requested)
        self._pending = (requested, rows, offset_rows, shift)
        if automatic:
            plan = self.plan(geometry, W, requested, rows, offset_rows, shift, ceiling=self._ceiling(geometry, shift))
            return plan.reference, plan
        return (requested + shift if shift is not None else requested), None

    def after(self, geometry, W: np.ndarray, wrenches: np.ndarray, plan: InternalForcePlan | None,
              summary: tuple) -> tuple[InternalForcePlan, bool]:
        """The plan of the tick whose predicted wrenches are ``wrenches``, and whether its reference
        differs from the one they were computed for (the engine must solve again, then
        ``check_applied`` the new wrenches). ``summary``: ``plan_summary`` of the tick (about the CoM
        given to ``before``), with the linkage when ``plan`` is None. The net wrench the next
        plans use is that of the task torques' wrenches (Eq 6 for the task torques alone):
        saturated torques would give another one, and planning tensions for it runs away."""
        net, codes, controllable, kappa, violated = summary
        self._net = net
        again = False  # with automatic tensions the plan was made (and applied) before the torques
        if plan is None:
            requested, rows, offset_rows, shift = self._pending
            ceiling = self._ceiling(geometry, shift)
            if violated or ceiling < 1.0:
                plan = self.plan(geometry, W, requested, rows, offset_rows, shift, net, ceiling)
                again = plan.applied_fraction < 1.0
            else:
                reference = requested + shift if shift is not None else requested
                plan = InternalForcePlan(reference, reference, wrenches, requested, controllable,
                                         condition_number=float(kappa))
        self._applied = (geometry.names, plan.applied_fraction)
        if not again:
            plan.applied_violations = _named(geometry.names, codes) if violated else {}
        return plan, again

    def check_applied(self, geometry, plan: InternalForcePlan, codes: np.ndarray) -> None:
        """Eq 26-30 on the wrenches of the torques solved again for the plan's reference: the
        violation codes of their ``plan_summary``."""
        plan.applied_violations = _named(geometry.names, codes)

    def _ceiling(self, geometry, shift: np.ndarray | None) -> float:
        """The most of the step from the fallback this tick may apply: the rate limit, except for a
        new contact set and during an entry blend (``shift``: a smooth path from the forces the
        robot has, which a rate limit would jump away from, see ``plan_internal_forces``)."""
        contacts, fraction = self._applied
        if shift is not None or contacts != geometry.names:
            return 1.0
        return min(1.0, fraction + FRACTION_RISE_PER_TICK)


def _named(names, codes: np.ndarray) -> dict[str, str]:
    """Contact name -> what it violates, for the contacts with a violation code."""
    if not codes.any():  # the common case: nothing to name
        return {}
    return {names[i]: VIOLATION_NAMES[int(code)] for i, code in enumerate(codes) if code}


def plan_summary(anchors, flat, row_starts, com, wrenches, task_wrenches, rotations, half_sizes, friction, W,
                 first_is_flat, with_linkage):
    """``plan_summary_into`` returning new arrays: (net wrench, violation codes, controllable
    projector, κ, violated)."""
    rows, ns = W.shape
    net, codes = np.zeros(6), np.zeros(rotations.shape[0], dtype=np.int64)
    work = WorkArrays((LinkageWork, linkage_work_shapes(rows, ns)))
    kappa, violated = plan_summary_into(anchors, flat.astype(np.int64), row_starts, com, wrenches, task_wrenches,
                                        rotations, half_sizes, friction, W, first_is_flat, with_linkage, net, codes,
                                        *work.arrays, 0)
    return net, codes, work.views[LinkageWork].projector.copy(), kappa, violated


@njit(cache=True)
def plan_summary_into(anchors, flat, row_starts, com, wrenches, task_wrenches, rotations, half_sizes, friction, W,
                      first_is_flat, with_linkage, net, codes, floats, ints, table, base) -> tuple[float, bool]:
    """What ``InternalForcePlanner.after`` needs of a tick's wrenches, computed inside the
    engine's tick: the net wrench about the CoM (W_com, Eq 21) of ``task_wrenches`` (into
    ``net``), what each contact of ``wrenches`` violates (Eq 26-30, ``violations_into``; into
    ``codes``), what ``linkage_into`` gives the plan of a feasible request when ``with_linkage``
    and none does (the controllable projector, ``projector`` of the ``LinkageWork`` from table row
    ``base``, and κ(W_int N); else zeros and 1). Returns κ and whether any contact violates
    something."""
    work = linkage_views(floats, ints, table, base)
    com_rows_into(anchors, flat, row_starts, com, work.W_com)
    violations_into(wrenches, rotations, flat, half_sizes, row_starts, friction, 0.0, codes)
    violated = False
    for i in range(codes.shape[0]):
        violated |= codes[i] != FEASIBLE
    kappa = 1.0
    work.projector[:] = 0.0
    if with_linkage and not violated:
        kappa, _ = linkage_into(work.W_com, W, first_is_flat, work)
    for a in range(6):
        total = 0.0
        for r in range(task_wrenches.shape[0]):
            total += work.W_com[a, r] * task_wrenches[r]
        net[a] = total
    return kappa, violated


def _shift(shift: np.ndarray | None, requested: np.ndarray) -> np.ndarray | None:
    return shift if shift is not None and shift.shape == requested.shape else None
