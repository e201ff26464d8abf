"""Small dense linear algebra for the servo loop, compiled with numba, writing into given arrays.

A control tick performs dozens of small factorisations and products (12 x 12 contact inertia,
29 x 29 joint operators, 2..6-row task levels). Through numpy each costs microseconds of call and
allocation overhead, far more than its arithmetic; here every kernel writes into arrays its caller
preallocated (``work_arrays``), so a tick allocates nothing on its common path. Functions report
failure with a flag instead of raising, so kernels can fall back (e.g. to a truncated
pseudo-inverse) without leaving compiled code.

Speed notes (measured on the 2-core development machine): the inner loops run over unsigned
indices from zero, which lets LLVM vectorise them (a signed index needs numba's negative-index
wrap-around, which keeps the loop scalar), and ``fastmath={"contract"}`` lets it fuse multiply-adds;
neither changes what is computed beyond rounding. Products are written as row updates (``axpy``),
which vectorise, rather than as dot products, whose serial sums run at a quarter of the speed.
All matrices are C-contiguous float64.
"""

from __future__ import annotations

import math

import numpy as np
from numba import uint64

from wbosc.controller.kernel_cache import njit
from wbosc.controller.work_arrays import block as carray_block

#: Multiply-add contraction only: no reassociation, no assumption about NaN or infinity (the
#: engine checks its torques for both).
FAST = {"contract"}


@njit(cache=True)
def copy_vector(source: np.ndarray, target: np.ndarray) -> None:
    """target = source, elementwise (no shape check: the callers' shapes agree). An array slice
    assignment in compiled code carries numba's shape-mismatch error, whose message formatting
    is most of the machine code of a small kernel: kernels copy with these instead."""
    for i in range(uint64(target.shape[0])):
        target[i] = source[i]


@njit(cache=True)
def copy_matrix(source: np.ndarray, target: np.ndarray) -> None:
    """target = source for 2-d arrays (``copy_vector``)."""
    for i in range(target.shape[0]):
        for j in range(uint64(target.shape[1])):
            target[i, j] = source[i, j]


@njit(cache=True, fastmath=FAST)
def cholesky_upper_into(matrix: np.ndarray, upper: np.ndarray) -> bool:
    """``upper`` (n x n) such that ``upperᵀ upper = matrix``, from the lower triangle of
    ``matrix`` (outer-product form: row updates); False when a pivot is not positive (the matrix
    is not numerically positive definite), ``upper`` then holds garbage."""
    n = matrix.shape[0]
    for i in range(n):
        for j in range(n):
            upper[i, j] = matrix[j, i] if j >= i else 0.0
    for k in range(n):
        pivot = upper[k, k]
        if not pivot > 0.0:
            return False
        pivot = math.sqrt(pivot)
        upper[k, k] = pivot
        scale = 1.0 / pivot
        for j in range(uint64(k + 1), uint64(n)):
            upper[k, j] *= scale
        for i in range(k + 1, n):
            factor = upper[k, i]
            if factor != 0.0:
                for j in range(uint64(i), uint64(n)):
                    upper[i, j] -= factor * upper[k, j]
    return True


@njit(cache=True, fastmath=FAST)
def cholesky_solve_rows_into(upper: np.ndarray, rows: np.ndarray, out: np.ndarray, scratch: np.ndarray) -> None:
    """``out[r] = A⁻¹ rows[r]`` for every row, with A = upperᵀ upper (``cholesky_upper_into``): a
    forward then a backward substitution on all rows at once, as updates of the (n x m) block of
    right-hand sides (``scratch``, n · m entries at least), which vectorise across the rows."""
    n, m = upper.shape[0], rows.shape[0]
    width = uint64(m)
    block = carray_block(scratch, n, m)
    for i in range(n):
        for r in range(width):
            block[i, r] = rows[r, i]
    for k in range(n):  # upperᵀ y = b
        diagonal = upper[k, k]
        for r in range(width):
            block[k, r] /= diagonal  # a division, as a solve by rows did: the same numbers
        for i in range(k + 1, n):
            factor = upper[k, i]
            if factor != 0.0:
                for r in range(width):
                    block[i, r] -= factor * block[k, r]
    for k in range(n - 1, -1, -1):  # upper x = y
        diagonal = upper[k, k]
        for r in range(width):
            block[k, r] /= diagonal
        for i in range(k):
            factor = upper[i, k]
            if factor != 0.0:
                for r in range(width):
                    block[i, r] -= factor * block[k, r]
    for r in range(m):
        for i in range(uint64(n)):
            out[r, i] = block[i, r]


@njit(cache=True, fastmath=FAST)
def inverse_from_cholesky_into(upper: np.ndarray, inverse: np.ndarray, work: np.ndarray) -> None:
    """A⁻¹ = upper⁻¹ upper⁻ᵀ for A = upperᵀ upper (small matrices: the contact inertia, a
    level's); ``work`` (n x n) receives upper⁻¹."""
    n = upper.shape[0]
    for i in range(n - 1, -1, -1):  # row i of upper⁻¹ from the rows below it
        for j in range(n):
            work[i, j] = 0.0
        work[i, i] = 1.0
        for k in range(i + 1, n):
            factor = upper[i, k]
            if factor != 0.0:
                for j in range(uint64(k), uint64(n)):
                    work[i, j] -= factor * work[k, j]
        scale = 1.0 / upper[i, i]
        for j in range(uint64(i), uint64(n)):
            work[i, j] *= scale
    for i in range(n):  # (upper⁻¹)(upper⁻¹)ᵀ, symmetric
        for j in range(i + 1):
            total = 0.0
            for k in range(uint64(i), uint64(n)):
                total += work[i, k] * work[j, k]
            inverse[i, j] = total
            inverse[j, i] = total


@njit(cache=True)
def cholesky_inverse_into(matrix: np.ndarray, inverse: np.ndarray, upper: np.ndarray, work: np.ndarray) -> bool:
    """Inverse of a small symmetric positive-definite matrix (its lower triangle read) through its
    Cholesky factor (``upper``, ``work``: n x n scratch); False when it is not positive definite."""
    if not cholesky_upper_into(matrix, upper):
        return False
    inverse_from_cholesky_into(upper, inverse, work)
    return True


@njit(cache=True, fastmath=FAST)
def product_into(left: np.ndarray, right: np.ndarray, out: np.ndarray) -> None:
    """out = left @ right, as row updates (zeros of ``left`` skipped)."""
    columns = uint64(right.shape[1])
    for i in range(left.shape[0]):
        for j in range(columns):
            out[i, j] = 0.0
        for k in range(left.shape[1]):
            factor = left[i, k]
            if factor != 0.0:
                for j in range(columns):
                    out[i, j] += factor * right[k, j]


@njit(cache=True, fastmath=FAST)
def frobenius_product(left: np.ndarray, right: np.ndarray) -> float:
    """Σ_ij left_ij right_ij (= trace(left rightᵀ)), over the rows of ``left``."""
    total = 0.0
    for i in range(left.shape[0]):
        for j in range(uint64(left.shape[1])):
            total += left[i, j] * right[i, j]
    return total


@njit(cache=True, fastmath=FAST)
def product_transposed_into(left: np.ndarray, right: np.ndarray, out: np.ndarray) -> None:
    """out = left @ rightᵀ (dot products of rows: for few, short rows)."""
    for i in range(left.shape[0]):
        for j in range(right.shape[0]):
            total = 0.0
            for k in range(uint64(left.shape[1])):
                total += left[i, k] * right[j, k]
            out[i, j] = total


@njit(cache=True)
def nonzero_columns_into(matrix: np.ndarray, columns: np.ndarray, counts: np.ndarray) -> None:
    """Per row of ``matrix``, the indices of its nonzero entries (``columns[r, :counts[r]]``): a
    frame Jacobian is zero outside the joints that move the frame."""
    for r in range(matrix.shape[0]):
        count = 0
        for j in range(matrix.shape[1]):
            if matrix[r, j] != 0.0:
                columns[r, count] = j
                count += 1
        counts[r] = count


@njit(cache=True, fastmath=FAST)
def sparse_product_into(left: np.ndarray, columns: np.ndarray, counts: np.ndarray, right: np.ndarray,
                        column_offset: int, out: np.ndarray) -> None:
    """out = left @ right[:, column_offset:] over the nonzero entries of each row of ``left``
    (``nonzero_columns_into``)."""
    width = uint64(out.shape[1])
    offset = uint64(column_offset)
    for r in range(left.shape[0]):
        for j in range(width):
            out[r, j] = 0.0
        for t in range(counts[r]):
            k = columns[r, t]
            factor = left[r, k]
            for j in range(width):
                out[r, j] += factor * right[k, offset + j]


@njit(cache=True, fastmath=FAST)
def symmetric_product_vector_into(matrix: np.ndarray, vector: np.ndarray, out: np.ndarray) -> None:
    """out = matrix @ vector for a symmetric matrix, as row updates (``matrixᵀ vector``)."""
    n = uint64(matrix.shape[1])
    for j in range(n):
        out[j] = 0.0
    for k in range(matrix.shape[0]):
        factor = vector[k]
        if factor != 0.0:
            for j in range(n):
                out[j] += factor * matrix[k, j]


@njit(cache=True)
def solve_into(matrix: np.ndarray, right: np.ndarray, out: np.ndarray, work: np.ndarray) -> bool:
    """out = matrix⁻¹ right (n x n, n x r) by Gaussian elimination with partial pivoting, for the
    small (6 x 6) blocks whose inverse parameterises a null space; ``work`` (n x n) scratch.
    False when a pivot vanishes."""
    n, width = matrix.shape[0], right.shape[1]
    copy_matrix(matrix, work)
    copy_matrix(right, out)
    for c in range(n):
        pivot = c
        for i in range(c + 1, n):
            if abs(work[i, c]) > abs(work[pivot, c]):
                pivot = i
        if work[pivot, c] == 0.0:
            return False
        if pivot != c:
            for j in range(n):
                work[c, j], work[pivot, j] = work[pivot, j], work[c, j]
            for j in range(width):
                out[c, j], out[pivot, j] = out[pivot, j], out[c, j]
        for i in range(c + 1, n):
            factor = work[i, c] / work[c, c]
            if factor != 0.0:
                for j in range(c, n):
                    work[i, j] -= factor * work[c, j]
                for j in range(width):
                    out[i, j] -= factor * out[c, j]
    for c in range(n - 1, -1, -1):
        for j in range(width):
            total = out[c, j]
            for k in range(c + 1, n):
                total -= work[c, k] * out[k, j]
            out[c, j] = total / work[c, c]
    return True


@njit(cache=True, fastmath=FAST)
def orthonormal_rows_into(rows: np.ndarray, out: np.ndarray, tolerance: float) -> int:
    """An orthonormal basis of the span of ``rows`` (Gram-Schmidt, applied twice for numerical
    orthogonality) in the first rows of ``out``; rows dependent on earlier ones (norm below
    ``tolerance`` times the largest entry, at least 1) are dropped. Returns the number kept."""
    count = rows.shape[0]
    size = uint64(rows.shape[1])
    scale = 1.0
    for r in range(count):
        for i in range(size):
            scale = max(scale, abs(rows[r, i]))
    kept = 0
    for r in range(count):
        for i in range(size):
            out[kept, i] = rows[r, i]
        for _ in range(2):
            for k in range(kept):
                projection = 0.0
                for i in range(size):
                    projection += out[k, i] * out[kept, i]
                for i in range(size):
                    out[kept, i] -= projection * out[k, i]
        squared = 0.0
        for i in range(size):
            squared += out[kept, i] * out[kept, i]
        norm = math.sqrt(squared)
        if norm > tolerance * scale:
            for i in range(size):
                out[kept, i] /= norm
            kept += 1
    return kept


@njit(cache=True)
def psd_pseudo_inverse(matrix: np.ndarray, threshold: float) -> tuple[np.ndarray, int]:
    """Pseudo-inverse of a symmetric PSD matrix dropping eigenvalues below ``threshold`` (an
    absolute value: callers scale it to what the matrix would be without projection), and the
    number of directions kept (near singularities only: it allocates)."""
    values, vectors = np.linalg.eigh(matrix)
    n = matrix.shape[0]
    result = np.zeros((n, n))
    kept = 0
    for i in range(n):
        if values[i] > threshold and values[i] > 0.0:
            column = vectors[:, i]
            result += np.outer(column, column) / values[i]
            kept += 1
    return result, kept


#: Symmetric matrices up to this size get their eigenvalues by Jacobi rotations (``jacobi_into``),
#: larger ones from LAPACK: for a handful of rows a library call costs more than the arithmetic.
JACOBI_ROWS = 6


@njit(cache=True)
def jacobi_into(a: np.ndarray, vectors: np.ndarray, with_vectors: bool) -> None:
    """Diagonalise a small symmetric matrix in place by cyclic Jacobi rotations (Golub & Van Loan,
    Alg. 8.5.3): afterwards its diagonal holds the eigenvalues (unsorted) and, ``with_vectors``,
    ``vectors`` (m x m) the orthonormal eigenvectors (columns); an off-diagonal entry at round-off
    of its diagonal pair is zeroed."""
    m = a.shape[0]
    if with_vectors:
        for i in range(m):
            for j in range(m):
                vectors[i, j] = 1.0 if i == j else 0.0
    for _ in range(64):  # converges quadratically: a few sweeps
        rotated = False
        for p in range(m - 1):
            for q in range(p + 1, m):
                apq = a[p, q]
                if apq == 0.0:
                    continue
                app, aqq = a[p, p], a[q, q]
                if abs(apq) <= 2.2e-16 * math.sqrt(abs(app * aqq)):
                    a[p, q] = a[q, p] = 0.0
                    continue
                rotated = True
                theta = (aqq - app) / (2.0 * apq)
                if abs(theta) > 1e150:
                    t = 0.5 / theta
                else:
                    t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                    if theta < 0.0:
                        t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for r in range(m):
                    if r != p and r != q:
                        arp, arq = a[r, p], a[r, q]
                        a[r, p] = a[p, r] = c * arp - s * arq
                        a[r, q] = a[q, r] = s * arp + c * arq
                a[p, p] = app - t * apq
                a[q, q] = aqq + t * apq
                a[p, q] = a[q, p] = 0.0
                if with_vectors:
                    for r in range(m):
                        vrp, vrq = vectors[r, p], vectors[r, q]
                        vectors[r, p] = c * vrp - s * vrq
                        vectors[r, q] = s * vrp + c * vrq
        if not rotated:
            break


@njit(cache=True)
def condition_number(jacobian: np.ndarray, lost: float, gram: np.ndarray) -> float:
    """κ = σ_1 / σ_m of an (m, n) matrix, m <= n, from the eigenvalues of J Jᵀ (Eq 45, written
    into ``gram``, m x m, and diagonalised there up to ``JACOBI_ROWS`` rows); infinite when σ_m²
    falls below ``lost`` (absolute: a projected Jacobian whose every direction was taken by higher
    levels is all round-off, and σ_1 / σ_m of round-off means nothing)."""
    product_transposed_into(jacobian, jacobian, gram)
    m = gram.shape[0]
    if m > JACOBI_ROWS:
        values = np.linalg.eigvalsh(gram)
        low, high = values.min(), values.max()
    else:
        jacobi_into(gram, gram, False)
        low = high = gram[0, 0]
        for i in range(1, m):
            low, high = min(low, gram[i, i]), max(high, gram[i, i])
    if high <= lost or low <= lost:
        return np.inf
    return math.sqrt(high / low)
