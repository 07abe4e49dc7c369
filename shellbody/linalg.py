"""Sparse symmetric factorisations with clear failures.

Two backends: Intel MKL PARDISO through ``pypardiso`` (the ``fast`` extra;
about 15x faster on 3e5 DOFs, docs/performance.md) when it is installed, and
SciPy's SuperLU in symmetric mode otherwise.  ``SHELLBODY_SOLVER=superlu``
or ``=pardiso`` forces one; otherwise PARDISO is used from 20 000 DOFs up.  PARDISO is used for
positive-definite matrices only (supported stiffness, a free body's K with a determinate support
clamped, or K - sigma M with sigma < 0).

SuperLU orders the matrix with METIS's nested dissection when ``pymetis`` is installed (the
``fast`` extra) and the matrix has at least 20 000 rows, and with its own minimum degree otherwise;
``SHELLBODY_ORDERING=mmd`` or ``=metis`` forces one.  Nested dissection's factorisation time follows
its fill; the minimum degree's sometimes does not: from 2e4 DOFs, with METIS ordering the nodes'
graph, it took 1.3-7.3 times METIS's time on square cylinder octants, and 0.76-0.98 times on long
strips (docs/performance.md).
"""
from __future__ import annotations

import importlib.util
import logging
import os
import warnings
from typing import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from .errors import ShellbodyWarning, SolveError

LOG = logging.getLogger(__name__)


# Conditioning of the Jacobi-scaled matrix beyond which no solution is returned: refinement
# converges only below about 1/eps (a shell of thickness/size 5e-7 reached 1.3e17 and once gave a
# wrong deflection with exit 0; the roof at 5.8e15 refined to 8e-5 of an independent solve, at
# 4.8e14 to 7e-13; docs/limits.md)
REFUSED_CONDITION = 1e15
# Refinement's estimate of the relative error beyond which a solution is warned of
WARNED_ERROR = 1e-6

# Below this size SuperLU wins: PARDISO's set-up and threads cost more than they save.
PARDISO_MIN_SIZE = 20_000
# Below this size SuperLU's own minimum degree is the better bet: it was as fast as METIS on square
# shells (0.90-1.00 of the time at 5e3-1.3e4 DOFs) and faster on strips (0.70 at 1.1e4), while its
# occasional stalls (2.9 s against 0.6 s at 2e4 DOFs, 34 s against 4.6 s at 8e4) grow with the size
# (docs/performance.md)
METIS_MIN_SIZE = 20_000


def solver_backend(size: int) -> str:
    choice = os.environ.get("SHELLBODY_SOLVER", "").lower()
    if choice in ("superlu", "pardiso"):
        return choice
    return "pardiso" if size >= PARDISO_MIN_SIZE and importlib.util.find_spec("pypardiso") else "superlu"


def superlu_ordering(size: int) -> str:
    """``"metis"`` (nested dissection by ``pymetis``) or ``"mmd"`` (SuperLU's minimum degree on A^T + A)."""
    choice = os.environ.get("SHELLBODY_ORDERING", "").lower()
    if choice in ("mmd", "metis"):
        return choice
    return "metis" if size >= METIS_MIN_SIZE and importlib.util.find_spec("pymetis") else "mmd"


def _superlu(A: sp.csc_matrix, ordering: str):
    return sla.splu(A, permc_spec=ordering, diag_pivot_thresh=0.0, options={"SymmetricMode": True})


class _NestedDissectionFactor:
    """SuperLU of P A P^T, P METIS's nested-dissection ordering of A's graph (A symmetric).

    With ``groups`` (each unknown's node, numbered from 0) METIS orders the graph of the nodes, each
    weighted by its count of unknowns, and each node's unknowns stay together.  For a shell that graph has a
    fifth of the vertices and a 26th of the edges: the ordering took a sixth of the time, the fill
    stayed within 1%, and the factorisation with it took 0.65-0.86 of the time (docs/performance.md)."""

    def __init__(self, A: sp.spmatrix, groups: np.ndarray | None = None):
        import pymetis

        if groups is None:
            groups, graph, weights = np.arange(A.shape[0]), sp.csr_matrix(A, copy=True), None
        else:
            member = sp.csr_matrix((np.ones(A.shape[0]), (np.arange(A.shape[0]), groups)))
            graph = (member.T @ (abs(sp.csr_matrix(A)) @ member)).tocsr()
            weights = np.bincount(groups).tolist()
        graph.setdiag(0.0)
        graph.eliminate_zeros()
        graph.sort_indices()
        order = np.asarray(pymetis.nested_dissection(
            adjacency=pymetis.CSRAdjacency(graph.indptr, graph.indices), vweights=weights)[0])
        rank = np.empty(len(order), int)
        rank[order] = np.arange(len(order))
        self._order = np.argsort(rank[groups], kind="stable")
        self._lu = _superlu(sp.csc_matrix(A)[self._order][:, self._order].tocsc(), "NATURAL")

    def solve(self, b: np.ndarray) -> np.ndarray:
        x = np.empty_like(b, dtype=float)
        x[self._order] = self._lu.solve(np.asarray(b, dtype=float)[self._order])
        return x


class _PardisoFactor:
    def __init__(self, A: sp.spmatrix):
        import pypardiso

        self._upper = sp.triu(A, format="csr")
        self._upper.sort_indices()
        self._solver = pypardiso.PyPardisoSolver(mtype=2)  # real symmetric positive definite
        self._solver.factorize(self._upper)

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self._solver.solve(self._upper, b)


def column_nodes(basis: sp.spmatrix) -> np.ndarray:
    """The node of each column of ``basis``, a map from some unknowns to the nodes' six DOFs each:
    that of its first nonzero row (a rigid interface's six unknowns so share the first tied node)."""
    columns = sp.csc_matrix(basis)
    columns.sort_indices()
    return columns.indices[columns.indptr[:-1]] // 6


def factorize_symmetric(A: sp.spmatrix, what: str, nodes: np.ndarray | None = None):
    """A factorisation of a symmetric positive-definite matrix, with a ``solve(b)`` method.

    ``nodes`` (:func:`column_nodes`), the node of each unknown, lets a METIS ordering work on the
    nodes' graph instead of the unknowns'."""
    if nodes is not None and len(nodes) != A.shape[0]:
        raise ValueError(f"{what}: {len(nodes)} nodes given for {A.shape[0]} unknowns")
    backend, ordering = solver_backend(A.shape[0]), superlu_ordering(A.shape[0])
    groups = np.unique(nodes, return_inverse=True)[1] if ordering == "metis" and nodes is not None else None
    graph = "" if groups is None else f" of {groups.max() + 1} nodes"
    LOG.info("factorising (%s): %d unknowns, %s", what, A.shape[0],
             "PARDISO" if backend == "pardiso" else f"SuperLU, {ordering.upper()} ordering{graph}")
    try:
        if backend == "pardiso":
            return _PardisoFactor(sp.csr_matrix(A))
        if ordering == "metis":
            return _NestedDissectionFactor(A, groups)
        return _superlu(sp.csc_matrix(A), "MMD_AT_PLUS_A")
    except Exception as exc:  # SuperLU raises RuntimeError, PARDISO its own error type
        raise SolveError(f"{what}: the matrix is singular or not positive definite ({exc}); "
                         "check supports and mesh, or whether the shell is too thin for its size") from None


class ClampedInverse:
    """K's inverse with the DOFs ``held`` clamped: ``solve(b)`` is x with x = 0 on them and K x = b on
    the others (the interior).  Where the held DOFs are a statically determinate support of a free
    body, it is a generalised inverse of the body's singular K: K x = b for every balanced b.
    ``nodes``, the node of each DOF, is for the factorisation's ordering."""

    def __init__(self, K: sp.spmatrix, held: np.ndarray, what: str, nodes: np.ndarray | None = None):
        K = sp.csr_matrix(K)
        self.K, self.held = K, np.asarray(held, int)
        self.interior = np.setdiff1d(np.arange(K.shape[0]), self.held)
        self.K_ii = K[self.interior][:, self.interior]
        self.factor = factorize_symmetric(self.K_ii, what, None if nodes is None else nodes[self.interior])

    def solve(self, b: np.ndarray) -> np.ndarray:
        x = np.zeros(b.shape)
        x[self.interior] = self.factor.solve(b[self.interior])
        return x


def scaled_condition(A: sp.spmatrix, lu) -> float:
    """The 1-norm condition number of D^-1/2 A D^-1/2, D = diag(A), estimated with the factorisation
    (Higham's estimator, scipy's onenormest): the scaling removes the DOFs' mixed units."""
    s = np.sqrt(np.abs(A.diagonal()))
    scaled = sp.diags(1.0 / s) @ A @ sp.diags(1.0 / s)
    solve = lambda v: s * lu.solve(s * np.ravel(v))   # (D^-1/2 A D^-1/2)^-1 = D^1/2 A^-1 D^1/2
    inverse = sla.LinearOperator(A.shape, matvec=solve, rmatvec=solve, dtype=float)
    return float(sla.onenormest(inverse) * abs(scaled).sum(axis=0).max())


# Residuals of iterative refinement are formed in x86-64's 80-bit long double (11 more bits than
# double); where long double is double (Windows, ARM macOS) they are formed in double.
EXTENDED = np.longdouble if np.finfo(np.longdouble).eps < np.finfo(float).eps else np.float64
REFINEMENT_STEPS = 8


def extended_product(A: sp.spmatrix, root: sp.spmatrix | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """x -> A x in extended precision, or with ``root`` (A = F^T F) x -> F^T (F x), which is then
    the product of F^T F itself and not of A's rounded entries (for one vector or several)."""
    if root is None:
        A_ext = A.astype(EXTENDED)
        return lambda x: A_ext @ x
    F = sp.csr_matrix(root)
    F.sort_indices()   # so that nothing sorts the shared index arrays under one matrix's values
    # the extended copy shares F's index arrays: at 1e5 elements F has 3e7 entries
    F_ext = sp.csr_matrix((F.data.astype(EXTENDED), F.indices, F.indptr), shape=F.shape, copy=False)
    F_ext.has_sorted_indices = True
    return lambda x: F_ext.T @ (F_ext @ x)


def refined_solve(A: sp.spmatrix, b: np.ndarray, lu, root: sp.spmatrix | None = None,
                  product: Callable[[np.ndarray], np.ndarray] | None = None, start: np.ndarray | None = None,
                  steps: int = REFINEMENT_STEPS) -> tuple[np.ndarray, float]:
    """x with A x = b by iterative refinement on the factorisation ``lu``, and the last correction's
    size relative to x (max-norms), an estimate of x's relative error.

    Residuals in extended precision take the error to about the extended round-off times the
    condition number instead of double's (Higham, Accuracy and Stability of Numerical Algorithms,
    Sect. 12.1), as long as the condition number is below 1/eps.  With ``root`` (A = F^T F), the
    residual is b - F^T (F x): the solution is then that of F^T F itself and not of A, whose
    rounded entries moved a thin shell's energy by up to 3.4e-5 (docs/limits.md).  ``product``, the
    :func:`extended_product` of A and ``root`` made once, saves remaking it for every solve;
    ``start``, ``lu``'s own solution where the caller has it already.  Refinement stops after
    ``steps`` corrections, or when one is below round-off or no longer halves the one before."""
    product = product or extended_product(A, root)
    b_ext = np.asarray(b, dtype=EXTENDED)
    x = np.asarray(lu.solve(b) if start is None else start, dtype=EXTENDED)
    previous = error = np.inf
    for _ in range(steps):
        correction = lu.solve((b_ext - product(x)).astype(float))
        x += correction
        error = float(np.abs(correction).max() / max(float(np.abs(x).max()), np.finfo(float).tiny))
        if error <= np.finfo(float).eps or error > 0.5 * previous:
            break
        previous = error
    return x.astype(float), error


def solve_symmetric(A: sp.spmatrix, b: np.ndarray, what: str, nodes: np.ndarray | None = None,
                    root: sp.spmatrix | None = None) -> np.ndarray:
    """Solve A x = b by :func:`refined_solve` (``nodes``: :func:`factorize_symmetric`; ``root``: F
    with A = F^T F, whose product the solution then satisfies).

    Shell stiffness mixes membrane (E t), bending (E t^3) and drilling terms; refinement removes
    the factorisation's round-off, which would otherwise decide the last digits a thin shell's
    solution keeps (and make them depend on the solver's ordering).
    """
    lu = factorize_symmetric(A, what, nodes)
    condition = scaled_condition(A, lu)
    if condition > REFUSED_CONDITION:
        raise SolveError(f"{what}: the matrix is too ill-conditioned to trust any digit of the solution "
                         f"(scaled condition number {condition:.1e} > {REFUSED_CONDITION:.0e}); a very thin "
                         "shell (thickness/size) or extreme stiffness ratios cause this")
    x, error = refined_solve(A, b, lu, root)
    if not np.all(np.isfinite(x)):
        raise SolveError(f"{what}: the solve produced non-finite values; the matrix is singular or ill-posed")
    if error > WARNED_ERROR:
        warnings.warn(f"{what}: scaled condition number {condition:.1e}; iterative refinement estimates the "
                      f"solution's relative error at {error:.0e}", ShellbodyWarning, stacklevel=2)
    # Normwise backward error: thin bending-dominated shells are so ill-conditioned that the
    # residual relative to b alone says nothing; the backward error is what a stable solve bounds.
    res = np.abs(A @ x - b).max()
    scale = abs(A).sum(axis=1).max() * np.abs(x).max() + np.abs(b).max()
    if res > 1e-9 * scale:
        raise SolveError(f"{what}: the solve is inaccurate (backward error {res / scale:.1e}); "
                         "the problem is nearly singular")
    return x
