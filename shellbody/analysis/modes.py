"""Natural frequencies and mode shapes: K phi = omega^2 M phi by shift-invert Lanczos."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as sla

from ..assembly import ShellOperators, mass_matrix
from .discretize import body_operators
from ..errors import SolveError
from ..scene.model import Scene, ShellBody
from .constraints import prescribed_dofs, unrestrained_rigid_modes
from ..linalg import factorize_symmetric


@dataclass
class ModesResult:
    body: ShellBody
    operators: ShellOperators
    eigenvalues: np.ndarray    # omega^2, ascending
    shapes: np.ndarray         # (6n, k) mass-normalised, zero on supported DOFs
    rigid_modes: int           # how many of the lowest modes are rigid-body motions
    seconds: float

    @property
    def frequencies(self) -> np.ndarray:
        """Frequencies in Hz; rigid modes, whose omega^2 is round-off, report as 0."""
        f = np.sqrt(np.maximum(self.eigenvalues, 0.0)) / (2 * np.pi)
        f[: self.rigid_modes] = 0.0
        return f


def solve_modes(scene: Scene, body: ShellBody, count: int, lumped: bool = False) -> ModesResult:
    """The lowest ``count`` modes of one body; rigid modes are included in the count."""
    start = time.perf_counter()
    ops = body_operators(body)
    if body.section.material.rho <= 0:
        raise SolveError(f"body '{body.name}': modes need a density rho > 0 in material '{body.section.material.name}'")
    K = ops.stiffness()
    M = mass_matrix(body.mesh, body.section, lumped=lumped)
    fixed = prescribed_dofs(body, scene.supports)
    free = fixed.free(ops.n_dof)
    if count < 1 or count >= len(free) // 2:
        raise SolveError(f"body '{body.name}': --count must be between 1 and {len(free) // 2 - 1}, got {count}")
    n_rigid = unrestrained_rigid_modes(body.mesh, fixed.dofs).shape[1]
    Kf, Mf = K[free][:, free], M[free][:, free]
    # A negative shift keeps K - sigma M definite even with rigid modes; its size
    # is a small fraction of the stiffest translational ratio, so it sits below omega_1^2.
    trans = free[free % 6 < 3]
    ratio = float(np.median(K.diagonal()[trans] / np.maximum(M.diagonal()[trans], 1e-300)))
    sigma = -1e-6 * ratio
    lu = factorize_symmetric(Kf - sigma * Mf, f"modes of body '{body.name}'")
    op = sla.LinearOperator(Kf.shape, matvec=lu.solve, dtype=float)
    try:
        vals, vecs = sla.eigsh(Kf, k=count, M=Mf, sigma=sigma, which="LM", OPinv=op)
    except sla.ArpackNoConvergence as exc:
        raise SolveError(f"body '{body.name}': the eigen-solver did not converge ({exc})") from None
    order = np.argsort(vals)
    shapes = np.zeros((ops.n_dof, count))
    shapes[free] = vecs[:, order]
    return ModesResult(body, ops, vals[order], shapes, min(n_rigid, count), time.perf_counter() - start)
