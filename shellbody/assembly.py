"""Global sparse stiffness and mass matrices of a shell mesh (paper Eq. 78-79).

K = B_m^T S^T W_m S B_m + B_b^T S^T W_b S B_b + B_s^T W_s B_s + K_drill, where
B_m, B_b stack the constant facet strains, S is the element's smoothing
(identity for MITC3 and DSG3), W are block-diagonal section matrices times
the sample areas, and B_s is the element's shear operator.  Everything is
built from whole-mesh arrays and sparse products; no loop runs over elements.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.sparse as sp

from .elements.base import Plane, ShellElement, Smoothing
from .elements.geometry import ElementGeometry
from .elements.operators import (EDGE_CENTRES, bending_local, drilling_local, membrane_local,
                                 operator_matrix, to_global)
from .material import Section
from .mesh.trimesh import TriMesh

DEFAULT_DRILLING = 1e-2
DEFAULT_SHEAR_STABILIZATION = 0.1


def shear_factor(mesh: TriMesh, thickness: float, alpha: float) -> np.ndarray:
    """Per-element factor t^2 / (t^2 + alpha h_e^2) on the shear stiffness, h_e the longest edge.

    The stabilisation of Lyly, Stenberg & Vihinen (1993), used for DSG3 and
    NS-FEM by Liu, Nguyen-Thoi and co-authors: without it (alpha = 0) the
    three-node elements lock in shear as t/h shrinks (docs/elements.md).
    """
    p = mesh.nodes[mesh.triangles]
    h = np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2).max(axis=1)
    return thickness**2 / (thickness**2 + alpha * h**2)


@dataclass
class ShellOperators:
    """The sparse pieces of a shell model, kept for stress recovery."""

    mesh: TriMesh
    geometry: ElementGeometry
    element: ShellElement
    section: Section
    smoothing: Smoothing
    membrane: sp.csr_matrix   # (3E, ndof) facet membrane strains
    bending: sp.csr_matrix    # (3E, ndof) facet curvatures
    shear: sp.csr_matrix      # (E*2P, ndof) shear strains at the element's shear points
    drilling: float
    shear_factor: np.ndarray  # (E,) stabilisation factor on the shear stiffness

    @property
    def n_dof(self) -> int:
        return 6 * self.mesh.n_nodes

    @staticmethod
    def build(mesh: TriMesh, section: Section, element: ShellElement, drilling: float = DEFAULT_DRILLING,
              symmetry_planes: Sequence[Plane] = (),
              shear_stabilization: float = DEFAULT_SHEAR_STABILIZATION) -> "ShellOperators":
        geom = ElementGeometry.of(mesh)
        scatter = lambda local: operator_matrix(to_global(local, geom), mesh.triangles, mesh.n_nodes)
        shear_local, _ = element.shear(geom)
        return ShellOperators(
            mesh=mesh, geometry=geom, element=element, section=section,
            smoothing=element.smoothing(mesh, geom, symmetry_planes),
            membrane=scatter(membrane_local(geom)),
            bending=scatter(bending_local(geom)),
            shear=scatter(shear_local),
            drilling=drilling,
            shear_factor=shear_factor(mesh, section.thickness, shear_stabilization),
        )

    def stiffness(self) -> sp.csr_matrix:
        """The free (unsupported) stiffness matrix."""
        sm, sec, geom = self.smoothing, self.section, self.geometry

        def weighted(B: sp.csr_matrix, S: sp.csr_matrix, w: np.ndarray, D: np.ndarray) -> sp.csr_matrix:
            SB = S @ B
            return SB.T @ (sp.kron(sp.diags(w), D, format="csr") @ SB)

        _, shear_w = self.element.shear(geom)
        K = weighted(self.membrane, sm.S, sm.weights, sec.D_membrane)
        K += weighted(self.bending, sm.S, sm.weights, sec.D_bending)
        shear_w = shear_w * self.shear_factor[:, None]
        K += weighted(self.shear, sp.identity(self.shear.shape[0], format="csr"), shear_w.ravel(), sec.D_shear)
        K += self.drilling_stiffness()
        return ((K + K.T) * 0.5).tocsr()

    def drilling_stiffness(self) -> sp.csr_matrix:
        """Penalty gamma_d * int (theta_z - (v_x - u_y)/2)^2 dA, gamma_d = eps_d * D / A_e.

        D = E t^3 / (12 (1 - nu^2)); the element's drilling diagonal is then
        about eps_d * D / 6, a fraction eps_d of its bending-rotation diagonal.
        """
        geom, mesh = self.geometry, self.mesh
        B = operator_matrix(to_global(drilling_local(geom, EDGE_CENTRES), geom), mesh.triangles, mesh.n_nodes)
        w = np.full(B.shape[0], self.drilling * self.section.flexural_rigidity / 3.0)
        return B.T @ (sp.diags(w) @ B)


def mass_matrix(mesh: TriMesh, section: Section, lumped: bool = False) -> sp.csr_matrix:
    """Consistent (or nodal-lumped) mass: rho t N_i N_j on translations, rho t^3/12 on theta_x, theta_y.

    The rotary term acts on the two in-plane rotations of each facet (Eq. 8-10:
    the through-thickness motion z S_b q), i.e. on (I - n n^T) of the global
    rotation; the drilling rotation carries no mass.  Lumped mass puts each
    element's third on its nodes, giving a block-diagonal matrix.
    """
    geom = ElementGeometry.of(mesh)
    rho, t = section.material.rho, section.thickness
    pair = np.eye(3) / 3.0 if lumped else (np.ones((3, 3)) + np.eye(3)) / 12.0
    a = geom.area[:, None, None] * pair                       # (E, 3, 3) int N_l N_m dA
    n = geom.normals
    proj = np.eye(3) - n[:, :, None] * n[:, None, :]         # (E, 3, 3)
    blocks = np.zeros((mesh.n_elements, 3, 3, 6, 6))
    blocks[..., :3, :3] = rho * t * a[..., None, None] * np.eye(3)
    blocks[..., 3:, 3:] = rho * t**3 / 12.0 * a[..., None, None] * proj[:, None, None]
    dof = 6 * mesh.triangles[:, :, None] + np.arange(6)       # (E, 3, 6)
    rows = np.broadcast_to(dof[:, :, None, :, None], blocks.shape)
    cols = np.broadcast_to(dof[:, None, :, None, :], blocks.shape)
    ndof = 6 * mesh.n_nodes
    return sp.csr_matrix((blocks.ravel(), (rows.ravel(), cols.ravel())), shape=(ndof, ndof))
