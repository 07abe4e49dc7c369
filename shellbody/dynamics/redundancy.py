"""Redundant joints: constraint equations that repeat others (a duplicated hinge, two hinges on
one axis, a rigid closed four-bar's out-of-plane equations).

They are found once, at the start, by a rank-revealing QR factorisation (column pivoting) of the
constraint Jacobian's transpose; the equations outside the pivoted independent set are
redundant, and the joints named are those whose equations they combine.  A redundant but
consistent system is then solved with minimum-norm multipliers (:func:`solve_min_norm`), as
the major multibody codes do: the motion is unique, and the reactions shared between redundant
joints are the minimum-norm ones, not the physical split, which a rigid model cannot determine.
"""
from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg as sla

from ..errors import ShellbodyWarning

RANK_TOLERANCE = 1e-9   # relative to the largest diagonal entry of R


def redundant_equations(C: np.ndarray) -> tuple[int, list[np.ndarray]]:
    """The rank of C (m, n) and, per redundant equation, the equations it combines (itself included)."""
    m = C.shape[0]
    if m == 0:
        return 0, []
    _, R, pivots = sla.qr(C.T, mode="economic", pivoting=True)
    diagonal = np.abs(np.diag(R))
    rank = int(np.sum(diagonal > RANK_TOLERANCE * diagonal.max())) if diagonal.size else 0
    independent = pivots[:rank]
    groups = []
    for row in pivots[rank:]:
        weights = np.linalg.lstsq(C[independent].T, C[row], rcond=None)[0]
        involved = independent[np.abs(weights) > 1e-9 * max(np.abs(weights).max(), 1e-300)]
        groups.append(np.concatenate([[row], involved]))
    return rank, groups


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
