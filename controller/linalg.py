"""Small dense linear algebra for the servo loop, on LAPACK directly.

numpy's ``linalg`` wrappers cost several microseconds of Python overhead per call, which adds
up over the dozens of small factorisations in one tick; these helpers call LAPACK through
SciPy's thin bindings instead.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack


class NotPositiveDefinite(np.linalg.LinAlgError):
    """Cholesky factorisation failed: the matrix is not (numerically) positive definite."""


def spd_inverse(matrix: np.ndarray) -> np.ndarray:
    """Inverse of a symmetric positive-definite matrix via Cholesky: A⁻¹ = L⁻ᵀ L⁻¹."""
    factor, info = lapack.dpotrf(matrix, lower=1, clean=1)
    if info != 0:
        raise NotPositiveDefinite(f"matrix is not positive definite (dpotrf info={info})")
    inverse_factor, info = lapack.dtrtri(factor, lower=1)
    if info != 0:
        raise NotPositiveDefinite(f"singular Cholesky factor (dtrtri info={info})")
    return inverse_factor.T @ inverse_factor


def symmetric_eigenvalues(matrix: np.ndarray) -> np.ndarray:
    """Ascending eigenvalues of a symmetric matrix."""
    values, _, info = lapack.dsyev(matrix, compute_v=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"eigenvalue solver failed (dsyev info={info})")
    return values


def psd_pseudo_inverse(matrix: np.ndarray, cutoff: float) -> tuple[np.ndarray, int]:
    """Pseudo-inverse of a symmetric PSD matrix dropping eigenvalues below cutoff * max."""
    values, vectors = np.linalg.eigh(matrix)
    keep = values > cutoff * max(values[-1], 0.0)
    kept = vectors[:, keep]
    return (kept / values[keep]) @ kept.T, int(keep.sum())


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """3-vector cross product without ``np.cross``'s per-call axis handling."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def orthonormal_columns(matrix: np.ndarray, tolerance: float = 1e-10) -> np.ndarray:
    """Orthonormal basis of the column space of a tall matrix (Householder QR)."""
    if matrix.shape[1] == 0:
        return matrix
    qr, tau, _, info = lapack.dgeqrf(matrix)
    keep = np.abs(np.diag(qr)) > tolerance * max(1.0, np.abs(qr).max())
    q, _, info = lapack.dorgqr(qr, tau)
    return q[:, : matrix.shape[1]][:, keep]
