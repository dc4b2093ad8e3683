"""Dense linear algebra of the bound and the posterior, by LAPACK and BLAS through SciPy.

Cholesky factors are lower triangular and in Fortran order, so that the triangular solves
(``dtrsm``) take them and their right-hand sides without copies; symmetric results of
``dsyrk`` / ``dpotri`` hold only their lower triangle until ``_symmetric`` fills the matrix.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import blas, lapack


def _frobenius(x: np.ndarray, y: np.ndarray) -> float:
    """sum(x * y) of two matrices, without the product's temporary where both share a layout."""
    if x.flags.f_contiguous and y.flags.f_contiguous:
        x, y = x.T, y.T  # C-ordered views of the same values
    if x.flags.c_contiguous and y.flags.c_contiguous:
        return float(np.vdot(x, y))
    return float(np.sum(x * y))


def _cholesky(a: np.ndarray) -> np.ndarray:
    """The lower Cholesky factor of the symmetric ``a`` (its lower triangle is read), in
    Fortran order for the solves; LinAlgError where ``a`` is not positive definite."""
    factor, info = lapack.dpotrf(a, lower=1, clean=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"Cholesky failed (LAPACK info {info})")
    return factor


def _solve_lower(factor: np.ndarray, b: np.ndarray, transpose: bool = False) -> np.ndarray:
    """L^-1 b, or L^-T b with ``transpose``, for the lower triangular L = ``factor``
    (b (m, k); in Fortran order it is not copied on the way in)."""
    return blas.dtrsm(1.0, factor, b, lower=1, trans_a=int(transpose))


def _symmetric(lower: np.ndarray) -> np.ndarray:
    """The symmetric matrix whose lower triangle ``lower`` holds (its upper triangle is 0)."""
    full = lower + lower.T
    full[np.diag_indices(len(full))] *= 0.5
    return full
