"""The least-squares rigid fit of nodes' translations: how an RBE3-like interface or a point mass
follows the shell (a module of its own so that :mod:`.rigid_motion`, which the FMU slave loads,
needs no scipy.sparse)."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .rigid_motion import rigid_link


def rigid_fit(points: np.ndarray, origin: np.ndarray, index: np.ndarray,
              n_nodes: int) -> tuple[sp.csr_matrix, np.ndarray]:
    """(6, 6n) the motion (u_f, theta_f) of a frame at ``origin`` as the least-squares rigid fit to the
    translations of the nodes ``index`` at ``points``: min sum_n |u_n - (u_f + theta_f x d_n)|^2;
    and (6, k) the motions the nodes cannot tell from rest (one node: its three rotations; nodes on
    one line: the rotation about it), which the fit leaves out (its minimum-norm solution)."""
    L = rigid_link(points, origin).reshape(len(index), 6, 6)[:, :3, :]   # (k, 3, 6)
    A = L.reshape(-1, 6)
    gram = A.T @ A
    values, vectors = np.linalg.eigh(gram)
    free = values <= 1e-10 * values.max()
    if free.any():
        kept = vectors[:, ~free]
        fit = kept @ ((kept.T @ A.T) / values[~free, None])
    else:
        fit = np.linalg.solve(gram, A.T)                                   # (6, 3k)
    cols = (6 * index[:, None] + np.arange(3)).ravel()
    rows = np.repeat(np.arange(6)[:, None], len(cols), axis=1)
    return sp.csr_matrix((fit.ravel(), (rows.ravel(), np.tile(cols, 6))), shape=(6, 6 * n_nodes)), vectors[:, free]
