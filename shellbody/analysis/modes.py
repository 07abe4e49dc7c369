"""Natural frequencies and mode shapes: K phi = omega^2 M phi by shift-invert Lanczos."""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from ..assembly import ShellOperators
from .discretize import body_operators, free_tangent_basis
from ..errors import SolveError
from ..scene.model import Scene, ShellBody
from .constraints import prescribed_dofs, unrestrained_rigid_modes
from ..eigen import lowest_modes, signed
from ..linalg import column_nodes

LOG = logging.getLogger(__name__)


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
    ops = body_operators(body, scene.supports)
    for m in body.section.materials:
        if m.rho <= 0:
            raise SolveError(f"body '{body.name}': modes need a density rho > 0 in material '{m.name}'")
    fixed = prescribed_dofs(body, scene.supports)
    free = fixed.free(ops.n_dof)
    if count < 1 or count >= len(free) // 2:
        raise SolveError(f"body '{body.name}': --count must be between 1 and {len(free) // 2 - 1}, got {count}")
    rigid = unrestrained_rigid_modes(body.mesh, fixed.dofs)
    vals, shapes = shell_modes(ops, free, count, f"modes of body '{body.name}'", rigid, lumped)
    return ModesResult(body, ops, vals, shapes, min(rigid.shape[1], count), time.perf_counter() - start)


def shell_modes(ops: ShellOperators, free: np.ndarray, count: int, what: str, rigid: np.ndarray,
                lumped: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The lowest ``count`` eigenpairs with only the DOFs ``free`` free (``rigid``: the rigid motions
    they leave, deflated), shapes (6n, count) zero on the others.

    Solved on :func:`free_tangent_basis` B, with K = F^T F, F = G B the energy operator without the
    spring on the director nodes' normal rotations (the eigenpairs those of F^T F itself); the
    shapes are completed with them (:meth:`NodalDirector.completed`)."""
    B = free_tangent_basis(ops, free)
    LOG.info("stiffness matrix: %d DOFs", B.shape[1])
    F = (ops.energy_operator(director_spring=False) @ B).tocsr()
    vals, vecs = lowest_modes((F.T @ F).tocsr(), (B.T @ ops.mass_matrix(lumped) @ B).tocsr(), count, what,
                              null_space=B.T @ rigid, nodes=column_nodes(B), root=F)
    return vals, signed(ops.director.completed(ops.mesh, ops.geometry, B) @ vecs)
