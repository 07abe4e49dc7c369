"""The lowest eigenpairs of K x = omega^2 M x, rigid-body modes included, by shift-invert Lanczos."""
from __future__ import annotations

import logging

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from .errors import SolveError
from .linalg import factorize_symmetric

LOG = logging.getLogger(__name__)

SHIFT_FRACTION = 1e-6  # sigma = -SHIFT_FRACTION * median(K_ii / M_ii) over translational DOFs
# Lanczos vectors 2k + EXTRA_LANCZOS for k wanted pairs: SciPy's default, at least 20 vectors, made a
# 2-mode Craig-Bampton reduction of 16 384 triangles take 21 solves where 10 vectors took 11 (5
# modes: 16 vectors, 17 solves against 21), with the same eigenvalues to 1e-16; from k = 7 up the
# two agree
EXTRA_LANCZOS = 6
ACCURATE = 1e-6   # the largest relative residual of an eigenpair accepted
# The largest |K v - omega^2 M v| / |K v| of an elastic pair: the relative residual above lets a pair
# with omega^2 far below the shift's scale pass on |M v| alone.  NAFEMS FV12 at t = 5e-8 m came out
# 4-11 times too high with residuals of 0.3-1 here; resolved thin plates and shells (FV12 at
# t = 5e-4, N = 16 and 64; the free cylinder at t/L = 1e-4) reach 5e-4 at most, and an eigenvalue's
# error is about the square of this residual over its relative gap.
RESOLVED = 1e-2


def lowest_modes(K: sp.spmatrix, M: sp.spmatrix, count: int, what: str,
                 null_space: np.ndarray | None = None, factor=None,
                 nodes: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``count`` lowest eigenvalues (ascending) and M-orthonormal vectors.

    The shift sigma < 0 keeps K - sigma M definite when K has rigid modes. It
    is a small fraction of the typical translational K_ii / M_ii, large
    enough that K - sigma M is far from singular (a shift very close to zero
    costs the factorisation its accuracy on the rigid modes).

    ``null_space`` (columns, e.g. the unrestrained rigid-body motions) is
    used when K maps it to zero: its M-orthonormalised columns are the lowest
    eigenvectors (omega^2 = 0 up to round-off), and Lanczos runs on the
    M-orthogonal complement, with every solve projected (the projector
    commutes with (K - sigma M)^-1 M, so the operator stays M-symmetric).
    That needs only count - rank solves' worth of Lanczos vectors: 6 fewer
    wanted pairs for a free shell, about 30% fewer solves (docs/performance.md).
    The relative residual of every pair is checked.

    ``factor`` (with a ``solve(b)``) replaces the factorisation of K - sigma M, with the shift zero:
    K's own factorisation where K is positive definite (a body's interior with its interfaces
    held), or, where K is singular on ``null_space`` (a free body), a generalised inverse such as K
    with a statically determinate support clamped.  The solves see balanced loads only (each input
    is projected, Z^T b = 0), so every generalised inverse gives the same deflated operator.
    ``nodes``, the node of each unknown, is for the ordering of the factorisation
    (:func:`.linalg.factorize_symmetric`).
    """
    K, M = sp.csr_matrix(K), sp.csr_matrix(M)
    Z = _exact_null_space(K, M, null_space)
    if factor is not None and null_space is not None and Z.shape[1] < null_space.shape[1]:
        raise SolveError(f"{what}: K does not vanish on the given null space, so a generalised inverse cannot "
                         "stand in for K - sigma M")
    diag_k, diag_m = K.diagonal(), M.diagonal()
    heavy = diag_m > 1e-12 * diag_m.max()
    # also the scale of the residual check, which rigid modes (K v = 0) need whatever the shift
    typical = SHIFT_FRACTION * float(np.median(diag_k[heavy] / diag_m[heavy]))
    sigma = 0.0 if factor is not None else -typical
    MZ = M @ Z
    rigid_vals = np.einsum("ij,ij->j", Z, K @ Z)
    wanted = count - Z.shape[1]
    if wanted <= 0:
        vals, vecs, elastic = rigid_vals[:count], Z[:, :count], np.zeros(count, bool)
    else:
        lu = factor if factor is not None else factorize_symmetric(K - sigma * M, what, nodes)
        LOG.info("Lanczos (%s): %d modes%s", what, wanted, f" and {Z.shape[1]} rigid" if Z.shape[1] else "")
        op = sla.LinearOperator(K.shape, matvec=lambda x: _deflate(lu.solve(x - MZ @ (Z.T @ x)), Z, MZ),
                                dtype=float)
        try:
            # a fixed start vector: ARPACK's random one made the modes' signs differ from run to run
            v0 = np.random.default_rng(0).standard_normal(K.shape[0])
            ncv = min(K.shape[0], max(2 * wanted + 1, min(2 * wanted + EXTRA_LANCZOS, 20)))
            vals, vecs = sla.eigsh(K, k=wanted, M=M, sigma=sigma, which="LM", OPinv=op, v0=v0, ncv=ncv)
        except sla.ArpackNoConvergence as exc:
            raise SolveError(f"{what}: the eigen-solver did not converge ({exc})") from None
        elastic = np.arange(count) >= Z.shape[1]
        vals, vecs = np.concatenate([rigid_vals, vals]), np.hstack([Z, vecs])
    vals, vecs, elastic = _ordered(vals, vecs, elastic)
    residual, against_kv = _residuals(K, M, vals, vecs, typical)
    if residual > ACCURATE and factor is not None and Z.shape[1] == 0:
        # K is definite (an interior with its interfaces held): Lanczos on M x = (1/omega^2) K x in K's
        # inner product, which M's null space (rotations without inertia) cannot upset.  Shift-invert in
        # M's inner product broke down there from about 190 of 2508 interior DOFs' modes on the double
        # pendulum's shell (relative residual 1), and this gave 200 and 400 modes to 3e-11.
        try:
            mu, vecs = sla.eigsh(M, k=count, M=K, Minv=sla.LinearOperator(K.shape, matvec=factor.solve, dtype=float),
                                 which="LA", v0=np.random.default_rng(0).standard_normal(K.shape[0]),
                                 ncv=min(K.shape[0], 2 * count + 1))
        except sla.ArpackNoConvergence as exc:
            raise SolveError(f"{what}: the eigen-solver did not converge ({exc}); ask for fewer modes than "
                             f"{count}") from None
        vecs = vecs / np.sqrt(np.einsum("ij,ij->j", vecs, M @ vecs))
        vals, vecs, elastic = _ordered(1.0 / mu, vecs, np.ones(count, bool))
        residual, against_kv = _residuals(K, M, vals, vecs, typical)
    if residual > ACCURATE:
        raise SolveError(f"{what}: eigenpairs are inaccurate (relative residual {residual:.1e}); ask for fewer "
                         f"modes than {count}")
    # Lanczos's pairs are all elastic where every rigid mode is deflated, or where K is definite (a
    # factor and no null space); elsewhere its own rigid pairs have no |K v| to be measured against
    rigid_deflated = Z.shape[1] == null_space.shape[1] if null_space is not None else factor is not None
    if rigid_deflated and elastic.any() and against_kv[elastic].max() > RESOLVED:
        raise SolveError(f"{what}: the elastic modes are not resolved (relative residual "
                         f"{against_kv[elastic].max():.1e} of |K v|, above {RESOLVED:.0e}): the stiffness cannot "
                         "separate them from round-off in double precision, as for a shell too thin for its size "
                         "(make it thicker or coarser, or check its units)")
    return vals, vecs


def _ordered(vals: np.ndarray, vecs: np.ndarray, elastic: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ascending, with :func:`signed` vectors (``elastic`` marks the pairs that are not rigid modes)."""
    order = np.argsort(vals)
    return vals[order], signed(vecs[:, order]), elastic[order]


def signed(vecs: np.ndarray) -> np.ndarray:
    """Each column with its entry of largest magnitude positive (the modes' sign convention)."""
    return vecs * np.sign(vecs[np.abs(vecs).argmax(axis=0), np.arange(vecs.shape[1])])


def _residuals(K, M, vals: np.ndarray, vecs: np.ndarray, typical: float) -> tuple[float, np.ndarray]:
    """The largest |K v - omega^2 M v| over the pairs, each relative to |K v| (at least typical |M v|,
    for the rigid modes); and each pair's relative to |K v| alone."""
    Kv, Mv = K @ vecs, M @ vecs
    r, kv = np.linalg.norm(Kv - Mv * vals, axis=0), np.linalg.norm(Kv, axis=0)
    floored = r / np.maximum(kv, typical * np.linalg.norm(Mv, axis=0))
    return float(floored.max()), r / np.maximum(kv, np.finfo(float).tiny)


def _deflate(y: np.ndarray, Z: np.ndarray, MZ: np.ndarray) -> np.ndarray:
    """y without its components along Z (M-orthogonal projection; Z is M-orthonormal)."""
    return y - Z @ (MZ.T @ y)


def _exact_null_space(K: sp.csr_matrix, M: sp.csr_matrix, Z: np.ndarray | None) -> np.ndarray:
    """Z M-orthonormalised if K Z vanishes to round-off, else an empty basis."""
    n = K.shape[0]
    if Z is None or Z.shape[1] == 0:
        return np.zeros((n, 0))
    scale = float(abs(K).sum(axis=1).max()) * float(np.abs(Z).max())
    if np.abs(K @ Z).max() > 1e-9 * scale:
        return np.zeros((n, 0))
    L = np.linalg.cholesky(Z.T @ (M @ Z))
    return np.linalg.solve(L, Z.T).T
