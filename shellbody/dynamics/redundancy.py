"""Redundant joints: constraint equations that repeat others (a duplicated hinge, two hinges on
one axis, a rigid closed four-bar's out-of-plane equations).

They are found once, at the start, from the singular value decomposition of the constraint
Jacobian: its rank, and its left null space, whose vectors say which equations combine to zero;
the joints named are those equations' joints.  (numpy only: the FMU slave imports this module,
and scipy.linalg's libgfortran aborted C hosts at exit, docs/fmu.md.)  A redundant but
consistent system is then solved with minimum-norm multipliers (:func:`solve_min_norm`), as
the major multibody codes do: the motion is unique, and the reactions shared between redundant
joints are the minimum-norm ones, not the physical split, which a rigid model cannot determine.
"""
from __future__ import annotations

import warnings

import numpy as np

from ..errors import ShellbodyWarning

RANK_TOLERANCE = 1e-9   # relative to the largest singular value


def redundant_equations(C: np.ndarray) -> tuple[int, list[np.ndarray]]:
    """The rank of C (m, n) and, per redundant equation, the equations that combine to it: the
    nonzero entries of each vector y of C's left null space (y^T C = 0), from its SVD."""
    m = C.shape[0]
    if m == 0:
        return 0, []
    U, s, _ = np.linalg.svd(C)
    rank = int(np.sum(s > RANK_TOLERANCE * s.max())) if s.size and s.max() > 0 else 0
    groups = []
    for y in U[:, rank:].T:
        groups.append(np.flatnonzero(np.abs(y) > 1e-9 * np.abs(y).max()))
    return rank, groups


def null_space(C: np.ndarray) -> np.ndarray:
    """(n, n - rank) an orthonormal basis of the velocities C (m, n) allows, C v = 0, with the rank of
    numpy's matrix_rank (round-off tolerance): C's rows mix units, and RANK_TOLERANCE dropped a real
    direction of the double pendulum's joints (its held frequency fell from 1183 to 863 rad/s)."""
    _, s, vt = np.linalg.svd(C)
    rank = int(np.sum(s > s.max(initial=0.0) * max(C.shape) * np.finfo(float).eps))   # matrix_rank's tolerance
    return vt[rank:].T


def equilibrated(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row and column scales (r, c) that give r A c (diag) a largest entry of 1 in every row, then
    in every column (zero ones stay): a rank decision on it does not depend on the units of the
    unknowns or of the equations."""
    big = np.abs(A).max(axis=1, initial=0.0)
    r = np.where(big > 0, 1 / np.where(big > 0, big, 1.0), 1.0)
    big = np.abs(A * r[:, None]).max(axis=0, initial=0.0)
    c = np.where(big > 0, 1 / np.where(big > 0, big, 1.0), 1.0)
    return r, c


def truncated_solve(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The least-squares solution of A x = b with the singular values of the equilibrated matrix
    (:func:`equilibrated`) below RANK_TOLERANCE of its largest dropped, minimum-norm in its scaled
    unknowns; and the dropped directions of x (rows, unit length): those A does not determine
    (numerically: its response there is round-off).  Unscaled, determined directions fell below the
    tolerance: the single pendulum's pin force along the beam ramping over the step with zero mean
    sat at 2e-9 of the largest singular value (1.6e-5 to 1.6e-4 equilibrated)."""
    r, c = equilibrated(A)
    scaled = A * r[:, None] * c[None, :]
    if scaled.shape[0] == scaled.shape[1]:   # the singular values alone, then LU: half the SVD's cost
        s = np.linalg.svd(scaled, compute_uv=False)
        if s.size and s[-1] > RANK_TOLERANCE * s[0]:
            return c * np.linalg.solve(scaled, r * b), np.zeros((0, A.shape[1]))
    U, s, Vt = np.linalg.svd(scaled)
    keep = s > RANK_TOLERANCE * s.max(initial=0.0)
    x = c * (Vt[keep].T @ ((U[:, keep].T @ (r * b)) / s[keep]))
    dropped = Vt[~keep] * c[None, :]
    return x, dropped / np.linalg.norm(dropped, axis=1, keepdims=True)


def warn_redundant(joints, rank: int, groups: list[np.ndarray]) -> None:
    """One warning naming the joints whose equations are redundant (``joints`` in row order)."""
    owner = [j.name for j in joints for _ in range(j.size)]
    names = sorted({owner[row] for group in groups for row in group})
    warnings.warn(f"joints {', '.join(repr(n) for n in names)} are redundant: {len(groups)} of their constraint "
                  f"equations repeat others (rank {rank} of {len(owner)}); the motion is determined, and their "
                  "reactions are the minimum-norm ones", ShellbodyWarning, stacklevel=4)


def solve_min_norm(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A x = b for a saddle-point matrix whose constraint rows may be redundant: the least-squares
    solution of least norm (unique in the velocities, minimum-norm in the multipliers)."""
    return np.linalg.lstsq(A, b, rcond=None)[0]
