"""Modal bases of a free flexible body, with the rigid-body motion removed.

Reference conditions (how the floating frame is tied to the body): for both
bases the elastic deformation u = Phi q is M-orthogonal to the six rigid
motions, R^T M Phi = 0, i.e. the linearised Tisserand (mean-axis) conditions
int rho u dV = 0 and int rho x x u dV = 0.  The frame origin is the
undeformed centre of mass, its axes the global axes at t = 0.

- ``free`` (paper Appendix B): the lowest M elastic free-free modes.
- ``craig-bampton``: the fixed-interface modes (all rigid interfaces held)
  and the static constraint modes of the rigid interfaces, projected onto the
  M-orthogonal complement of the rigid motions (which the constraint modes
  contain) and re-diagonalised; M fixed-interface modes and F interfaces give
  M + 6F - 6 elastic vectors.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..eigen import lowest_modes
from ..errors import SolveError
from ..linalg import factorize_symmetric


def remove_rigid(basis: np.ndarray, rigid: np.ndarray, K: sp.spmatrix, M: sp.spmatrix,
                 expected_rank: int) -> tuple[np.ndarray, np.ndarray]:
    """Project ``basis`` onto the M-complement of ``rigid`` and re-diagonalise.

    Returns an M-orthonormal, K-diagonal basis of rank ``expected_rank`` and its
    eigenvalues; the directions the projection annihilates are dropped.
    """
    MR = M @ rigid
    projected = basis - rigid @ np.linalg.solve(rigid.T @ MR, MR.T @ basis)
    m_hat = projected.T @ (M @ projected)
    k_hat = projected.T @ (K @ projected)
    s, v = np.linalg.eigh(0.5 * (m_hat + m_hat.T))
    keep = s > 1e-10 * s.max()
    if keep.sum() != expected_rank:
        raise SolveError(f"modal basis has rank {keep.sum()} after removing rigid motion, expected {expected_rank}; "
                         "a vector without mass (such as a constraint mode of an interface on one node) "
                         "cannot be kept: tie each interface to several nodes")
    z = v[:, keep] / np.sqrt(s[keep])
    w2, q = np.linalg.eigh(z.T @ k_hat @ z)
    return projected @ (z @ q), w2


def free_basis(K: sp.spmatrix, M: sp.spmatrix, rigid: np.ndarray, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
    """The lowest ``n_modes`` elastic free-free modes (6 rigid ones computed and dropped)."""
    if n_modes == 0:
        return np.zeros((K.shape[0], 0)), np.zeros(0)
    vals, vecs = lowest_modes(K, M, n_modes + 6, "free-free modes", null_space=rigid)
    return remove_rigid(vecs[:, 6:], rigid, K, M, n_modes)


def craig_bampton_basis(K: sp.spmatrix, M: sp.spmatrix, rigid: np.ndarray, boundary: np.ndarray,
                        n_modes: int) -> tuple[np.ndarray, np.ndarray]:
    """Fixed-interface modes plus constraint modes of the ``boundary`` DOFs, rigid motion removed."""
    n = K.shape[0]
    interior = np.setdiff1d(np.arange(n), boundary)
    K = sp.csr_matrix(K)
    Kii, Kib = K[interior][:, interior], K[interior][:, boundary]
    lu = factorize_symmetric(Kii, "Craig-Bampton constraint modes")
    psi = -lu.solve(Kib.toarray())
    basis = np.zeros((n, n_modes + len(boundary)))
    if n_modes:
        _, fixed = lowest_modes(Kii, sp.csr_matrix(M)[interior][:, interior], n_modes, "fixed-interface modes")
        basis[interior, :n_modes] = fixed
    basis[interior, n_modes:] = psi
    basis[boundary, n_modes:] = np.eye(len(boundary))
    return remove_rigid(basis, rigid, K, M, n_modes + len(boundary) - 6)
