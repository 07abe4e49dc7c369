"""Linear static analysis of every shell body of a scene."""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..assembly import ShellOperators
from ..errors import SceneError
from .discretize import body_operators, free_tangent_basis
from ..scene.model import Scene, ShellBody
from .constraints import check_supported, prescribed_dofs
from ..linalg import column_nodes, solve_symmetric
from .loads import load_vector
from .probes import evaluate_probe
from .stress import SurfaceStress, recover_stress

LOG = logging.getLogger(__name__)


@dataclass
class BodySolution:
    body: ShellBody
    operators: ShellOperators
    displacement: np.ndarray   # (6n,) u, v, w, theta_x, theta_y, theta_z per node, global frame
    strain_energy: float
    stress: SurfaceStress


@dataclass
class StaticResult:
    bodies: dict[str, BodySolution]
    probes: dict[str, float]
    seconds: float
    dofs: int = field(default=0)

    @property
    def strain_energy(self) -> float:
        return float(sum(b.strain_energy for b in self.bodies.values()))


def needs_mass(scene: Scene, body: ShellBody) -> bool:
    return any(l.body == body.name and l.kind == "gravity" for l in scene.loads)


def tangent_root(ops: ShellOperators, B: sp.spmatrix, u_s: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray]:
    """F = G B with B^T K' B = F^T F (K' = G^T G, G the energy operator without the director spring),
    and the strains G u_s of the prescribed values; G itself is not kept."""
    G = ops.energy_operator(director_spring=False)
    return (G @ B).tocsr(), G @ u_s


def solve_body(scene: Scene, body: ShellBody) -> BodySolution:
    """K u = f with the supports' values, solved on the DOFs the elements see (five at a director
    node, :func:`free_tangent_basis` B) without the spring on the director nodes' normal rotations,
    which u then takes where that spring is at rest (:meth:`NodalDirector.completed`):
    u = u_s + C y, u_s the supports' prescribed values and C the basis, both completed so, and
    B^T K' B y = C^T f - B^T K' u_s; the strain energy is (y^T C^T f + u_s^T K' u) / 2."""
    ops = body_operators(body, scene.supports)
    mass = ops.mass_matrix() if needs_mass(scene, body) else None
    f = load_vector(body, scene.loads, mass)
    fixed = prescribed_dofs(body, scene.supports)
    check_supported(body, fixed)
    B = free_tangent_basis(ops, fixed.free(ops.n_dof))
    prescribed = sp.csr_matrix((fixed.values, (fixed.dofs, np.zeros(len(fixed.dofs), int))), shape=(ops.n_dof, 1))
    completed = ops.director.completed(ops.mesh, ops.geometry, sp.hstack([prescribed, B], format="csr"))
    u_s, C = completed[:, 0].toarray().ravel(), completed[:, 1:]
    LOG.info("stiffness matrix: %d DOFs", B.shape[1])
    F, strain_s = tangent_root(ops, B, u_s)
    load, support_load = C.T @ f, F.T @ strain_s
    y = solve_symmetric((F.T @ F).tocsr(), load - support_load, f"static solve of body '{body.name}'",
                        column_nodes(B), root=F)
    u = u_s + C @ y
    # Clapeyron: the strain energy is half the work of the loads and of the supports' reactions,
    # u^T K' u = y^T C^T f + u_s^T K' u, and u_s^T K' u = |G u_s|^2 + y^T F^T G u_s (G C = G B = F).
    # Summing |G u|^2 or u^T K' u instead cancels on a thin shell, where the strains are far smaller
    # than their terms.
    energy = 0.5 * (float(y @ load) + float(strain_s @ strain_s) + float(y @ support_load))
    LOG.info("stress recovery: body '%s'", body.name)
    return BodySolution(body, ops, u, energy, recover_stress(ops, u))


STATIC_PROBES = ("displacement", "strain_energy", "von_mises")


def solve_static(scene: Scene) -> StaticResult:
    dynamic = [p for p in scene.probes if p.kind not in STATIC_PROBES]
    if dynamic:
        raise SceneError(f"{scene.path}: probe '{dynamic[0].name}' of type '{dynamic[0].kind}' needs a multibody run "
                         f"(`shellbody run` or `cosim`); a static analysis evaluates {list(STATIC_PROBES)}")
    start = time.perf_counter()
    solutions = {name: solve_body(scene, body) for name, body in scene.bodies.items()}
    probes = {}
    for p in scene.probes:
        s = solutions[p.body]
        probes[p.name] = evaluate_probe(p, s.displacement, s.strain_energy, s.stress, s.body.mesh.triangles)
    dofs = sum(s.operators.n_dof for s in solutions.values())
    return StaticResult(solutions, probes, time.perf_counter() - start, dofs)
