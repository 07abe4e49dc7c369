"""An independent solve of F^T F y = b, to check the static solve's refinement against."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla


def augmented_solve(F: sp.spmatrix, b: np.ndarray) -> np.ndarray:
    """y with F^T F y = b through the augmented system [[a I, F S], [S F^T, 0]] [r; z] = [0; -S b / a],
    y = S z (S scales F's columns to unit norm, a = max |F S|): its condition is about F's, the square
    root of F^T F's, so refinement in double makes it accurate to about eps cond(F).  Its sparse LU
    grows fast: 2 s for a 32 x 32 cylinder octant, 84 s at 64 x 64."""
    m = F.shape[0]
    S = 1.0 / np.sqrt(np.asarray(sp.csc_matrix(F).multiply(F).sum(axis=0)).ravel())
    FS = sp.csc_matrix(F) @ sp.diags(S)
    a = abs(FS).max()
    system = sp.bmat([[a * sp.identity(m), FS], [FS.T, None]], format="csc")
    rhs = np.concatenate([np.zeros(m), -S * b / a])
    lu = sla.splu(system, permc_spec="MMD_AT_PLUS_A")
    z = lu.solve(rhs)
    for _ in range(10):
        z += lu.solve(rhs - system @ z)
    return S * z[m:]
