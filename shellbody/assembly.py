"""Global sparse stiffness and mass matrices of a shell mesh (paper Eq. 78-79).

K = B_m^T S^T W_m S B_m + B_b^T S^T W_b S B_b + B_s^T W_s B_s + K_drill, where
B_m, B_b stack the constant facet strains, S is the element's smoothing
(identity for MITC3 and DSG3), W are block-diagonal section matrices times
the sample areas, and B_s is the element's shear operator.  Everything is
built from whole-mesh arrays and sparse products; no loop runs over elements.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import cached_property
from typing import Sequence

import numpy as np
import scipy.sparse as sp

from .elements.base import Plane, RotationBubble, ShellElement, Smoothing
from .elements.geometry import ElementGeometry
from .elements.nodal_director import NodalDirector
from .elements.options import ElementOptions
from .elements.operators import (EDGE_CENTRES, bending_local, drilling_local, membrane_local,
                                 operator_matrix, shape_values, to_global)
from .material import Section
from .mesh.trimesh import TriMesh
from .point_masses import PointMass, point_mass_matrix

LOG = logging.getLogger(__name__)


def shear_factor(mesh: TriMesh, thickness: float | np.ndarray, alpha: float) -> np.ndarray:
    """Per-element factor t^2 / (t^2 + alpha h_e^2) on the shear stiffness, h_e the longest edge.

    The stabilisation of Lyly, Stenberg & Vihinen (1993), used for DSG3 and
    NS-FEM by Liu, Nguyen-Thoi and co-authors: without it (alpha = 0) the
    three-node elements lock in shear as t/h shrinks (docs/elements.md).
    """
    p = mesh.nodes[mesh.triangles]
    h = np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2).max(axis=1)
    return thickness**2 / (thickness**2 + alpha * h**2)


def _root_weighted(B: sp.csr_matrix, weights: np.ndarray, D: np.ndarray) -> sp.csr_matrix:
    """L B with L = blockdiag(sqrt(w_p) C_p^T), D_p = C_p C_p^T, so (L B)^T (L B) = B^T diag(w_p D_p) B;
    D is one matrix (a, a) for every point or one per point (P, a, a)."""
    return _rooted(B, *_point_roots(weights, D))


def _point_roots(weights: np.ndarray, D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(sqrt(w_p), C_p^T) of :func:`_root_weighted`, C^T (a, a) or (P, a, a)."""
    return np.sqrt(weights), np.swapaxes(np.linalg.cholesky(D), -1, -2)


def _rooted(B: sp.csr_matrix, scale: np.ndarray, root: np.ndarray) -> sp.csr_matrix:
    """blockdiag(scale_p root_p) B."""
    if root.ndim == 2:
        return sp.kron(sp.diags(scale), root, format="csr") @ B
    index = np.arange(root.shape[1] * len(root)).reshape(len(root), -1)
    return _blocks(scale[:, None, None] * root, index, index, (index.size, index.size)) @ B


def _blocks(values: np.ndarray, rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]) -> sp.csr_matrix:
    """Sparse matrix of dense blocks values[e] (a, b) at rows[e] (a,) and cols[e] (b,)."""
    r = np.broadcast_to(rows[:, :, None], values.shape).ravel()
    c = np.broadcast_to(cols[:, None, :], values.shape).ravel()
    return sp.csr_matrix((values.ravel(), (r, c)), shape=shape)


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
    shear_weights: np.ndarray  # (E, P) area of each shear point times the stabilisation factor
    drilling_strain: sp.csr_matrix  # (3E, ndof) drilling strain at the edge centres
    options: ElementOptions
    shear_factor: np.ndarray  # (E,) stabilisation factor on the shear stiffness
    director: NodalDirector   # the nodes with five DOFs and what each facet sees of them
    bubble: RotationBubble | None  # the element's own rotations, for bubble-enriched elements
    element_root: sp.csr_matrix | None = None  # a curved element's own energy rows (E*18, ndof)
    masses: tuple[PointMass, ...] = ()   # point masses the shell carries (in its mass only)

    @property
    def n_dof(self) -> int:
        return 6 * self.mesh.n_nodes

    @staticmethod
    def build(mesh: TriMesh, section: Section, element: ShellElement, options: ElementOptions = ElementOptions(),
              symmetry_planes: Sequence[Plane] = (), held_nodes: np.ndarray | None = None,
              masses: Sequence[PointMass] = ()) -> "ShellOperators":
        """``held_nodes`` (interfaces, rotation supports) keep six DOFs; with ``options.nodal_director``
        the smooth nodes have five (:mod:`.elements.nodal_director`), else every node has six.
        ``masses``: point masses the shell carries."""
        LOG.info("element operators: %s on %d triangles", element.name, mesh.n_elements)
        geom = ElementGeometry.of(mesh)
        director = NodalDirector.build(mesh, geom, held_nodes, options.nodal_director, symmetry_planes)
        scatter = lambda local: operator_matrix(director.apply(to_global(local, geom)), mesh.triangles,
                                                mesh.n_nodes)
        factor = shear_factor(mesh, section.element_thickness(mesh.n_elements), options.shear_stabilization)
        if element.curved is not None:
            # A curved element's operators act on the nodes' global DOFs already, and its directors
            # do not see the rotation about them, so the facet completion of ``director`` is not applied.
            curved = element.curved(mesh, geom, section, factor, director.normals)
            own = lambda ops: operator_matrix(ops, mesh.triangles, mesh.n_nodes)
            membrane, bending, shear = own(curved.membrane), own(curved.bending), own(curved.shear)
            shear_w, element_root = curved.shear_area, own(curved.energy_root.reshape(-1, 18, 3, 6))
        else:
            shear_local, shear_w = element.shear(geom)
            membrane, bending, shear = (scatter(membrane_local(geom)), scatter(bending_local(geom)),
                                        scatter(shear_local))
            element_root = None
        return ShellOperators(
            mesh=mesh, geometry=geom, element=element, section=section,
            smoothing=element.smoothing(mesh, geom, symmetry_planes, options.strain_transfer,
                                        section.regions(mesh.n_elements)),
            membrane=membrane,
            bending=bending,
            shear=shear,
            shear_weights=shear_w * factor[:, None],
            drilling_strain=scatter(drilling_local(geom, EDGE_CENTRES)),
            options=options,
            shear_factor=factor,
            director=director,
            bubble=element.bubble(geom) if element.bubble else None,
            element_root=element_root,
            masses=tuple(masses),
        )

    def energy_operator(self, director_spring: bool = True) -> sp.csr_matrix:
        """G with K = G^T G, so K is symmetric to the last bit and positive semi-definite.

        Rows: smoothed membrane and bending strains at the element's sample
        points, shear strains at its shear points and drilling strains at the
        edge centres, each scaled by the square root of its weighted section;
        with a bubble, the bending and shear rows with the bubble condensed; a curved
        element's own condensed rows in place of all three; with ``director_spring``, the
        spring on each director node's normal rotation (:class:`NodalDirector`), which a solve on
        :meth:`NodalDirector.tangent_basis` leaves out.
        """
        sm, (ref, r) = self.smoothing, self._thickness_ratio
        # Drilling penalty gamma_d * int (theta_z - (v_x - u_y)/2)^2 dA with gamma_d = eps_d D / A_e,
        # D = E t^3 / (12 (1 - nu^2)): the element's drilling diagonal is about eps_d D / 6,
        # a fraction eps_d of its bending-rotation diagonal.
        rigidity = ref.flexural_rigidity   # one, or one per element of a shell of several materials
        drill_w = np.repeat(self.options.drilling * rigidity * r**3 / 3.0, 3)
        if self.element_root is not None:
            element_rows = [self.element_root]
        else:
            membrane = _root_weighted(sm.S @ self.membrane, *self._plane_section(sm.domain, 1))
            if self.bubble is None:
                element_rows = [membrane, _root_weighted(sm.S @ self.bending, *self._plane_section(sm.domain, 3)),
                                self._shear_rows]
            else:
                element_rows = [membrane, self._condensed_bubble[0]]
        top = np.max(rigidity)   # factored out, so that a one-material shell's rows are what they were
        spring = [np.sqrt(top) * sp.diags(np.sqrt(self.director.node_mean(self.mesh, self.geometry, r**3 * (
            rigidity / top)))) @ self.director.drilling_rows(self.mesh, self.geometry)] if director_spring else []
        return sp.vstack([*element_rows, sp.diags(np.sqrt(drill_w)) @ self.drilling_strain, *spring], format="csr")

    @property
    def thickness(self) -> np.ndarray:
        """(E,) each element's thickness."""
        return self.section.element_thickness(self.mesh.n_elements)

    @property
    def _thickness_ratio(self) -> tuple[Section, np.ndarray]:
        """The section at the largest thickness t_ref (of the shell's material, or of each element's),
        and each element's t / t_ref: the energy rows weigh t_ref's section matrices by powers of the
        ratio, which is 1 for a uniform shell."""
        ref = Section(self.section.material, self.section.max_thickness)
        return ref, self.thickness / ref.thickness

    def _plane_section(self, domain: sp.csr_matrix, power: int) -> tuple[np.ndarray, np.ndarray]:
        """Weights and D of :func:`_root_weighted` for sample points that integrate the areas
        ``domain`` (P, E) of the elements: sum_e domain_pe D_e with the membrane section D_e = t_e D0_e
        (``power`` 1) or the bending one t_e^3/12 D0_e (3) (Eq. 78).  One material: t_ref's D weighed
        by domain @ (t / t_ref)^power; several: each point's own sum of its elements' D."""
        ref, r = self._thickness_ratio
        D = ref.D_membrane if power == 1 else ref.D_bending
        if D.ndim == 2:
            return domain @ r**power, D
        per_point = domain @ (r[:, None] ** power * D.reshape(len(r), -1))
        return np.ones(domain.shape[0]), per_point.reshape(-1, 3, 3)

    @property
    def _shear_section(self) -> tuple[np.ndarray, np.ndarray]:
        """Weights and D of :func:`_root_weighted` at the shear points: D_s = t kappa G I, its element's
        t and G."""
        ref, r = self._thickness_ratio
        D = ref.D_shear
        if D.ndim == 3:
            D = np.repeat(D, self.shear_weights.shape[1], axis=0)
        return (self.shear_weights * r[:, None]).ravel(), D

    @property
    def _shear_rows(self) -> sp.csr_matrix:
        """The shear energy rows: D_s = t kappa G I at each shear point, its element's t."""
        return _root_weighted(self.shear, *self._shear_section)

    @cached_property
    def _condensed_bubble(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """The bending and shear energy rows with each element's bubble rotations beta eliminated, and
        the map from nodal DOFs to beta (2E, ndof).

        Element e's rows are r = R_e q + G_e beta_e; minimising |r|^2 over beta_e
        (static condensation) leaves (I - Q_e Q_e^T) R_e q with G_e = Q_e U_e, and
        beta_e = -U_e^-1 Q_e^T R_e q.
        """
        bub, sm = self.bubble, self.smoothing
        n_el, n_q = self.mesh.n_elements, len(bub.weights)
        at_points = sp.kron(sp.identity(n_el), sp.kron(shape_values(bub.points), np.eye(3)), format="csr")
        areas = sp.csr_matrix(((self.geometry.area[:, None] * bub.weights).ravel(),
                               (np.arange(n_el * n_q), np.repeat(np.arange(n_el), n_q))), shape=(n_el * n_q, n_el))
        bend, shear = _point_roots(*self._plane_section(areas, 3)), _point_roots(*self._shear_section)
        rows = sp.vstack([_rooted(at_points @ sm.corners @ sm.S @ self.bending, *bend),
                          _rooted(self.shear, *shear)], format="csr")
        at_quadrature = lambda root: root.reshape((n_el, n_q) + root.shape[1:]) if root.ndim == 3 else root
        g_bend, g_shear = (scale.reshape(n_el, n_q, 1, 1) * (at_quadrature(root) @ strain)
                           for (scale, root), strain in ((bend, bub.curvature), (shear, bub.shear)))
        g = np.concatenate([g_bend.reshape(n_el, 3 * n_q, 2), g_shear.reshape(n_el, 2 * n_q, 2)], axis=1)
        q, u = np.linalg.qr(g)                                               # (E, 5Q, 2), (E, 2, 2)
        e = np.arange(n_el)[:, None]
        row = np.concatenate([3 * n_q * e + np.arange(3 * n_q), 3 * n_q * n_el + 2 * n_q * e + np.arange(2 * n_q)],
                             axis=1)
        col = 2 * e + np.arange(2)
        basis = _blocks(q, row, col, (rows.shape[0], 2 * n_el))
        along = (basis.T @ rows).tocsr()
        inv_u = _blocks(np.linalg.inv(u), col, col, (2 * n_el, 2 * n_el))
        return (rows - basis @ along).tocsr(), -(inv_u @ along).tocsr()

    def shear_strains(self, u: np.ndarray) -> np.ndarray:
        """(E, P, 2) transverse shear strains at the element's shear points, element frames."""
        gamma = (self.shear @ u).reshape(self.mesh.n_elements, -1, 2)
        if self.bubble is not None:
            gamma = gamma + np.einsum("eqab,eb->eqa", self.bubble.shear, self.bubble_rotations(u))
        return gamma

    def bubble_rotations(self, u: np.ndarray) -> np.ndarray:
        """(E, 2) the condensed bubble rotations beta (facet theta_x, theta_y) of a bubble element."""
        return (self._condensed_bubble[1] @ u).reshape(-1, 2)

    def corner_membrane_strains(self, u: np.ndarray) -> np.ndarray:
        """(E, 3, 3) smoothed membrane strains (eps_x, eps_y, gamma_xy) at the element corners, element frames."""
        sm = self.smoothing
        return (sm.corners @ (sm.S @ (self.membrane @ u))).reshape(self.mesh.n_elements, 3, 3)

    def stiffness(self, director_spring: bool = True) -> sp.csr_matrix:
        """The free (unsupported) stiffness matrix (``director_spring``: :meth:`energy_operator`)."""
        LOG.info("stiffness matrix: %d DOFs", self.n_dof)
        G = self.energy_operator(director_spring)
        return (G.T @ G).tocsr()

    def mass_parts(self, lumped: bool = False) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """:func:`mass_parts` with these operators' nodal directors."""
        LOG.info("mass matrix: %d DOFs", self.n_dof)
        return mass_parts(self.mesh, self.section, lumped, self.director, self.masses)

    def mass_matrix(self, lumped: bool = False) -> sp.csr_matrix:
        translation, rotary = self.mass_parts(lumped)
        return (translation + rotary).tocsr()


def mass_matrix(mesh: TriMesh, section: Section, lumped: bool = False,
                director: NodalDirector | None = None) -> sp.csr_matrix:
    """The shell mass matrix: the sum of :func:`mass_parts`."""
    translation, rotary = mass_parts(mesh, section, lumped, director)
    return (translation + rotary).tocsr()


def mass_parts(mesh: TriMesh, section: Section, lumped: bool = False, director: NodalDirector | None = None,
               masses: Sequence[PointMass] = ()) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Consistent (or nodal-lumped) mass: (rho t + nsm) N_i N_j on translations, nsm the section's
    non-structural mass per area, rho t^3/12 on theta_x, theta_y.

    Returned as the translational (membrane, rho t) and rotary (bending,
    rho t^3/12) parts, which the flexible-body inertia keeps apart.

    The rotary term acts on the two in-plane rotations of each facet (Eq. 8-10:
    the through-thickness motion z S_b q), i.e. on (I - n n^T) of the facet's
    rotation; the drilling rotation carries no mass.  With nodal directors the
    facet's rotation is the one its stiffness sees (:class:`NodalDirector`;
    without, every node keeps six DOFs).  Lumped mass puts each element's
    third on its nodes, giving a block-diagonal matrix.  Point masses (:mod:`.point_masses`) act
    on the translations of the nodes that carry them and join the translational part.
    """
    geom = ElementGeometry.of(mesh)
    rho = np.asarray(section.material.rho)[..., None, None]   # one, or one per element
    t = section.element_thickness(mesh.n_elements)[:, None, None]
    pair = np.eye(3) / 3.0 if lumped else (np.ones((3, 3)) + np.eye(3)) / 12.0
    a = geom.area[:, None, None] * pair                       # (E, 3, 3) int N_l N_m dA
    tris, n_nodes = mesh.triangles, mesh.n_nodes
    areal = rho * t + np.asarray(section.nonstructural)[..., None, None] if np.any(section.nonstructural) else rho * t
    scalar = _blocks(areal * a, tris, tris, (n_nodes, n_nodes))
    translation = sp.kron(scalar, sp.diags([1.0, 1, 1, 0, 0, 0]), format="csr")
    n = geom.normals
    proj = np.eye(3) - n[:, :, None] * n[:, None, :]          # (E, 3, 3)
    director = director or NodalDirector.build(mesh, geom, enabled=False)
    element = director.element_rotary(rho * t**3 / 12.0 * a, proj, lumped)   # (E, 18, 18)
    dofs = ((6 * tris)[:, :, None] + np.arange(6)).reshape(-1, 18)
    rotary = _blocks(element, dofs, dofs, (6 * n_nodes, 6 * n_nodes))
    rotary.eliminate_zeros()
    if masses:
        translation = (translation + point_mass_matrix(tuple(masses), mesh.nodes)).tocsr()
    return translation, rotary
