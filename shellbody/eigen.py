"""The lowest eigenpairs of K x = omega^2 M x, rigid-body modes included, by shift-invert Lanczos."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from .errors import SolveError
from .linalg import factorize_symmetric

SHIFT_FRACTION = 1e-6  # sigma = -SHIFT_FRACTION * median(K_ii / M_ii) over translational DOFs


def lowest_modes(K: sp.spmatrix, M: sp.spmatrix, count: int, what: str) -> tuple[np.ndarray, np.ndarray]:
    """``count`` lowest eigenvalues (ascending) and M-orthonormal vectors.

    The shift sigma < 0 keeps K - sigma M definite when K has rigid modes. It
    is a small fraction of the typical translational K_ii / M_ii, large
    enough that K - sigma M is far from singular (a shift very close to zero
    costs the factorisation its accuracy on the rigid modes).  The relative
    residual of every pair is checked.
    """
    K, M = sp.csr_matrix(K), sp.csr_matrix(M)
    diag_k, diag_m = K.diagonal(), M.diagonal()
    heavy = diag_m > 1e-12 * diag_m.max()
    sigma = -SHIFT_FRACTION * float(np.median(diag_k[heavy] / diag_m[heavy]))
    lu = factorize_symmetric(K - sigma * M, what)
    op = sla.LinearOperator(K.shape, matvec=lu.solve, dtype=float)
    try:
        vals, vecs = sla.eigsh(K, k=count, M=M, sigma=sigma, which="LM", OPinv=op)
    except sla.ArpackNoConvergence as exc:
        raise SolveError(f"{what}: the eigen-solver did not converge ({exc})") from None
    order = np.argsort(vals)
    vals, vecs = vals[order], vecs[:, order]
    Kv, Mv = K @ vecs, M @ vecs
    scale = np.maximum(np.linalg.norm(Kv, axis=0), np.abs(sigma) * np.linalg.norm(Mv, axis=0))
    residual = np.linalg.norm(Kv - Mv * vals, axis=0) / scale
    if residual.max() > 1e-6:
        raise SolveError(f"{what}: eigenpairs are inaccurate (relative residual {residual.max():.1e})")
    return vals, vecs
