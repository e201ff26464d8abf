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


@njit(cache=True)
def condition_number(jacobian: np.ndarray, lost: float) -> float:
    """κ = σ_1 / σ_m of an (m, n) matrix, m <= n, from the eigenvalues of J Jᵀ (Eq 45);
    infinite when σ_m² falls below ``lost`` (absolute: a projected Jacobian whose every
    direction was taken by higher levels is all round-off, and σ_1 / σ_m of round-off means
    nothing)."""
    values = np.linalg.eigvalsh(jacobian @ jacobian.T)
    if values[-1] <= lost or values[0] <= lost:
        return np.inf
    return math.sqrt(values[-1] / values[0])


@njit(cache=True)
def orthonormal_columns(matrix: np.ndarray, tolerance: float) -> np.ndarray:
    """Orthonormal basis of the column space of a tall matrix (Gram-Schmidt, applied twice for
    numerical orthogonality); columns dependent on earlier ones are dropped."""
    columns = np.ascontiguousarray(matrix.T)  # one row per column: contiguous vectors
    count, size = columns.shape
    basis = np.zeros((count, size))
    scale = max(1.0, np.abs(matrix).max()) if count > 0 else 1.0
    kept = 0
    for j in range(count):
        vector = columns[j].copy()
        for _ in range(2):
            for k in range(kept):
                vector -= (basis[k] @ vector) * basis[k]
        norm = math.sqrt(vector @ vector)
        if norm > tolerance * scale:
            basis[kept] = vector / norm
            kept += 1
    return np.ascontiguousarray(basis[:kept].T)
