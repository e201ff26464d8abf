"""Small dense linear algebra for the servo loop, compiled with numba.

A control tick performs dozens of small factorisations (12 x 12 contact inertia, 29 x 29 joint
operators, 2..6-row task levels). Through numpy each costs microseconds of Python and dispatch
overhead, far more than its arithmetic; compiled, the whole engine kernel runs without returning
to the interpreter. Functions report failure with a flag instead of raising, so kernels can fall
back (e.g. to a truncated pseudo-inverse) without leaving compiled code.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def cholesky_inverse(matrix: np.ndarray) -> tuple[np.ndarray, bool]:
    """Inverse of a symmetric positive-definite matrix from its Cholesky factor, A⁻¹ = L⁻ᵀ L⁻¹.

    Reads the lower triangle only. Returns ``(inverse, True)``, or ``(garbage, False)`` when a
    pivot is not positive (the matrix is not numerically positive definite).
    """
    n = matrix.shape[0]
    lower = np.zeros((n, n))
    for j in range(n):
        pivot = matrix[j, j]
        for k in range(j):
            pivot -= lower[j, k] * lower[j, k]
        if not pivot > 0.0:
            return lower, False
        diagonal = math.sqrt(pivot)
        lower[j, j] = diagonal
        scale = 1.0 / diagonal
        for i in range(j + 1, n):
            value = matrix[i, j]
            for k in range(j):
                value -= lower[i, k] * lower[j, k]
            lower[i, j] = value * scale
    inverse_factor = np.zeros((n, n))  # L⁻¹, row by row: row i = (e_i - Σ_{k<i} L[i, k] row k) / L[i, i]
    for i in range(n):
        for k in range(i):
            factor = lower[i, k]
            if factor != 0.0:
                for j in range(k + 1):
                    inverse_factor[i, j] -= factor * inverse_factor[k, j]
        inverse_factor[i, i] = 1.0
        scale = 1.0 / lower[i, i]
        for j in range(i + 1):
            inverse_factor[i, j] *= scale
    return inverse_factor.T @ inverse_factor, True


@njit(cache=True)
def psd_pseudo_inverse(matrix: np.ndarray, threshold: float) -> tuple[np.ndarray, int]:
    """Pseudo-inverse of a symmetric PSD matrix dropping eigenvalues below ``threshold`` (an
    absolute value: callers scale it to what the matrix would be without projection), and the
    number of directions kept."""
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


#: Symmetric matrices up to this size get their eigenvalues by Jacobi rotations (``_jacobi``),
#: larger ones from LAPACK: for a handful of rows a library call costs more than the arithmetic.
JACOBI_ROWS = 6


@njit(cache=True)
def _jacobi(matrix: np.ndarray, with_vectors: bool) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (unsorted) of a small symmetric matrix by cyclic Jacobi rotations (Golub &
    Van Loan, Alg. 8.5.3) and, ``with_vectors``, the orthonormal eigenvectors (columns; else an
    empty array); an off-diagonal entry at round-off of its diagonal pair is zeroed."""
    a = matrix.copy()
    m = a.shape[0]
    vectors = np.eye(m) if with_vectors else np.zeros((0, 0))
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
    return np.diag(a).copy(), vectors


@njit(cache=True)
def symmetric_eigen(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.linalg.eigh``: ascending eigenvalues and orthonormal eigenvectors (columns) of a
    symmetric matrix, by Jacobi rotations up to ``JACOBI_ROWS`` rows."""
    if matrix.shape[0] > JACOBI_ROWS:
        values, vectors = np.linalg.eigh(matrix)
        return values, np.ascontiguousarray(vectors)
    values, vectors = _jacobi(matrix, True)
    order = np.argsort(values)
    return values[order], np.ascontiguousarray(vectors[:, order])


@njit(cache=True)
def condition_number(jacobian: np.ndarray, lost: float) -> float:
    """κ = σ_1 / σ_m of an (m, n) matrix, m <= n, from the eigenvalues of J Jᵀ (Eq 45);
    infinite when σ_m² falls below ``lost`` (absolute: a projected Jacobian whose every
    direction was taken by higher levels is all round-off, and σ_1 / σ_m of round-off means
    nothing)."""
    gram = jacobian @ jacobian.T
    values = _jacobi(gram, False)[0] if gram.shape[0] <= JACOBI_ROWS else np.linalg.eigvalsh(gram)
    low, high = values.min(), values.max()
    if high <= lost or low <= lost:
        return np.inf
    return math.sqrt(high / low)


@njit(cache=True)
def orthonormal_columns(matrix: np.ndarray, tolerance: float) -> np.ndarray:
    """Orthonormal basis of the column space of a tall matrix (Gram-Schmidt, applied twice for
    numerical orthogonality); columns dependent on earlier ones are dropped. Plain loops: the
    vectors are short (n joints), so a library call per dot product would cost more than it does."""
    columns = np.ascontiguousarray(matrix.T)  # one row per column: contiguous vectors
    count, size = columns.shape
    basis = np.zeros((count, size))
    scale = max(1.0, np.abs(matrix).max()) if count > 0 else 1.0
    vector = np.empty(size)
    kept = 0
    for j in range(count):
        vector[:] = columns[j]
        for _ in range(2):
            for k in range(kept):
                projection = 0.0
                for i in range(size):
                    projection += basis[k, i] * vector[i]
                for i in range(size):
                    vector[i] -= projection * basis[k, i]
        squared = 0.0
        for i in range(size):
            squared += vector[i] * vector[i]
        norm = math.sqrt(squared)
        if norm > tolerance * scale:
            for i in range(size):
                basis[kept, i] = vector[i] / norm
            kept += 1
    return np.ascontiguousarray(basis[:kept].T)
