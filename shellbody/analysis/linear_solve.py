"""Sparse symmetric solves with SuperLU in symmetric mode, with clear failures."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from ..errors import SolveError


def factorize_symmetric(A: sp.spmatrix, what: str):
    """LU of a symmetric matrix with a symmetric ordering (fast for SPD stiffness)."""
    try:
        return sla.splu(sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                        options={"SymmetricMode": True})
    except RuntimeError as exc:
        raise SolveError(f"{what}: the matrix is singular ({exc}); check supports and mesh") from None


def solve_symmetric(A: sp.spmatrix, b: np.ndarray, what: str) -> np.ndarray:
    """Solve A x = b, with one step of iterative refinement.

    Shell stiffness mixes membrane (E t), bending (E t^3) and drilling terms;
    the refinement step removes the factorisation's round-off on the softest
    (rotational) DOFs, typically from 1e-10 to 1e-15 relative.
    """
    lu = factorize_symmetric(A, what)
    x = lu.solve(b)
    x += lu.solve(b - A @ x)
    if not np.all(np.isfinite(x)):
        raise SolveError(f"{what}: the solve produced non-finite values; the matrix is singular or ill-posed")
    res = np.linalg.norm(A @ x - b)
    if res > 1e-6 * max(np.linalg.norm(b), 1e-300):
        raise SolveError(f"{what}: the solve did not converge (relative residual {res / np.linalg.norm(b):.1e}); "
                         "the problem is nearly singular")
    return x
