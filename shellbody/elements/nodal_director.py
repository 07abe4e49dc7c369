"""Nodal directors: five DOFs per node where the surface is smooth, so no result hangs on a drilling penalty.

At a *director node* i (every facet around it within FOLD_ANGLE of the nodal
normal n_i, no junction edge, rotations not held by an interface or support)
only the rotation in the tangent plane of n_i, P_i theta_i with
P_i = I - n_i n_i^T, is a degree of freedom of the elements.  Each facet e
completes it with the component along n_i that makes e's drilling rotation
equal to its own membrane (in-plane) rotation omega_e = (v_x - u_y) / 2,
the Hughes-Brezzi constraint held exactly instead of by a penalty:

    theta_i^e = P_i theta_i + n_i x_i^e,   x_i^e = (omega_e - n_e . P_i theta_i) / (n_i . n_e).

A rigid rotation omega gives P_i omega at the node and omega_e = omega . n_e,
so x_i^e = omega . n_i and theta_i^e = omega: the six rigid-body modes stay
exact.  On a flat patch n_i = n_e and the bending and shear strains do not
see x, so the patch tests are those of the six-DOF element.  The drilling
strain theta_z - omega_e vanishes at director nodes, so the drilling penalty
acts only at the nodes that keep six DOFs (folds, junctions, held nodes).

The component n_i . theta_i of the global vector is then free of element
energy and mass.  A spring k (n_i . theta_i - mean_e x_i^e)^2 gives it the
facets' mean drilling rotation; a massless DOF held by a single spring
condenses exactly, so k changes no other DOF (tested), and rigid motions
(theta = omega everywhere) keep zero energy.  Modes and reductions therefore solve
without the spring on :meth:`NodalDirector.tangent_basis`, the DOFs the elements see,
and restore n_i . theta_i with :meth:`NodalDirector.completed`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.sparse as sp

from ..mesh.trimesh import TriMesh
from .base import ON_PLANE, Plane, plane_offset
from .geometry import ElementGeometry

FOLD_ANGLE = np.radians(20.0)   # facets further than this from the nodal normal make a fold


def nodal_normals(mesh: TriMesh, geom: ElementGeometry, planes: Sequence[Plane] = ()) -> np.ndarray:
    """(n, 3) area-weighted mean facet normals; on a symmetry plane those of the mirrored mesh (the
    component along the plane's normal removed), where a one-sided mean would tilt by half a facet."""
    acc = np.zeros((mesh.n_nodes, 3))
    np.add.at(acc, mesh.triangles.ravel(), np.repeat(geom.area[:, None] * geom.normals, 3, axis=0))
    size = np.ptp(mesh.nodes, axis=0).max()
    for plane in planes:
        offset, m = plane_offset(mesh.nodes, plane)
        on = np.abs(offset) < ON_PLANE * size
        acc[on] -= np.outer(acc[on] @ m, m)
    norm = np.linalg.norm(acc, axis=1, keepdims=True)
    return acc / np.where(norm > 0, norm, 1.0)


def fold_nodes(mesh: TriMesh, geom: ElementGeometry, normals: np.ndarray) -> np.ndarray:
    """Boolean (n,): nodes on a junction edge or with a facet more than FOLD_ANGLE from the nodal normal."""
    cos = np.einsum("eld,ed->el", normals[mesh.triangles], geom.normals)
    worst = np.ones(mesh.n_nodes)
    np.minimum.at(worst, mesh.triangles.ravel(), cos.ravel())
    fold = worst < np.cos(FOLD_ANGLE)
    topo = mesh.edges
    fold[topo.edge_nodes[topo.edge_count > 2].ravel()] = True
    return fold


@dataclass(frozen=True)
class NodalDirector:
    """Which nodes carry five DOFs, and what each facet sees of its nodes' DOFs (module doc)."""

    normals: np.ndarray     # (n, 3) nodal normals
    director: np.ndarray    # (n,) True where the node has five DOFs
    facet_rotations: np.ndarray   # (E, 3, 3, 18) theta_l^e of facet e from its 18 element DOFs

    @property
    def nodes(self) -> np.ndarray:
        return np.flatnonzero(self.director)

    @staticmethod
    def build(mesh: TriMesh, geom: ElementGeometry, held: np.ndarray | None = None,
              enabled: bool = True, planes: Sequence[Plane] = ()) -> "NodalDirector":
        normals = nodal_normals(mesh, geom, planes)
        director = np.zeros(mesh.n_nodes, bool)
        if enabled:
            director = ~fold_nodes(mesh, geom, normals)
            if held is not None and len(held):
                director[np.asarray(held, int)] = False
        return NodalDirector(normals, director, _facet_rotations(mesh, geom, normals, director))

    def apply(self, ops: np.ndarray) -> np.ndarray:
        """An (E, R, 3, 6) operator on the facets' rotations as an operator on the nodes' DOFs."""
        if not self.director.any():
            return ops
        n_el, n_rows = ops.shape[:2]
        out = ops.copy()
        out[..., 3:] = 0.0
        out = out.reshape(n_el, n_rows, 18)
        # optimize: one BLAS contraction over (l, k), 3 times faster at 1e5 elements than three einsums
        out += np.einsum("erlk,elkq->erq", ops[..., 3:], self.facet_rotations, optimize=True)
        return out.reshape(ops.shape)

    def element_rotary(self, pairs: np.ndarray, proj: np.ndarray, lumped: bool) -> np.ndarray:
        """(E, 18, 18) element matrix of the form sum_lm pairs[e, l, m] theta_l^e . proj[e] theta_m^e,
        ``pairs`` (E, 3, 3) positive definite, ``proj`` (E, 3, 3) a projector.

        Built as R^T R with R = (C^T kron I_3) (proj Z), pairs = C C^T: one batched product instead
        of two contractions over (l, m).  A lumped mass keeps only the nodal part of theta^e (not the
        membrane rotation in x), so it stays block-diagonal by node."""
        Z = self.facet_rotations
        if lumped:
            Z = Z.copy()
            Z[..., np.concatenate([6 * j + np.arange(3) for j in range(3)])] = 0.0
        root = np.linalg.cholesky(pairs).transpose(0, 2, 1)                      # C^T
        R = (root @ (proj[:, None] @ Z).reshape(len(Z), 3, 54)).reshape(len(Z), 9, 18)
        return R.transpose(0, 2, 1) @ R

    def node_mean(self, mesh: TriMesh, geom: ElementGeometry, per_element: np.ndarray) -> np.ndarray:
        """(d,) the area-weighted mean of an element-wise field over each director node's elements."""
        tris = mesh.triangles
        area = np.repeat(geom.area, 3)
        total = np.bincount(tris.ravel(), area * np.repeat(per_element, 3), minlength=mesh.n_nodes)
        return (total / np.bincount(tris.ravel(), area, minlength=mesh.n_nodes))[self.nodes]

    def drilling_rows(self, mesh: TriMesh, geom: ElementGeometry) -> sp.csr_matrix:
        """(d, 6n) rows n_i . theta_i - mean_e x_i^e of the director nodes (mean weighted by area)."""
        tris = mesh.triangles
        e, l = np.nonzero(self.director[tris])
        nodes = tris[e, l]
        row_of = np.full(mesh.n_nodes, -1)
        row_of[self.nodes] = np.arange(len(self.nodes))
        node_area = np.bincount(tris.ravel(), np.repeat(geom.area, 3), minlength=mesh.n_nodes)
        w = geom.area[e] / node_area[nodes]
        x = np.einsum("hd,hdq->hq", self.normals[nodes], self.facet_rotations[e, l])   # (h, 18): x_i^e
        element_cols = (6 * tris[e])[:, :, None] + np.arange(6)                         # (h, 3, 6)
        own_cols = 6 * self.nodes[:, None] + 3 + np.arange(3)
        rows = np.concatenate([np.repeat(row_of[nodes], 18), np.repeat(np.arange(len(self.nodes)), 3)])
        cols = np.concatenate([element_cols.ravel(), own_cols.ravel()])
        vals = np.concatenate([(-w[:, None] * x).ravel(), self.normals[self.nodes].ravel()])
        return sp.csr_matrix((vals, (rows, cols)), shape=(len(self.nodes), 6 * mesh.n_nodes))

    def tangent_basis(self) -> sp.csr_matrix:
        """(6n, r) the DOFs the elements see, as columns: all six at a node without a director; at a
        director node its three translations and two rotations in its tangent plane.

        n_i . theta_i is left out: only the spring of :meth:`drilling_rows` sees it, and that spring
        condenses exactly, so K and M solved on T^T K' T and T^T M T (K' without the spring) give
        the spring formulation's answers, completed by :meth:`completed`, on fewer DOFs."""
        n = len(self.director)
        per_node = np.where(self.director, 5, 6)
        first = np.concatenate([[0], np.cumsum(per_node)[:-1]])
        six = np.flatnonzero(~self.director)
        rows = [(6 * np.arange(n)[:, None] + np.arange(3)).ravel(), (6 * six[:, None] + 3 + np.arange(3)).ravel()]
        cols = [(first[:, None] + np.arange(3)).ravel(), (first[six, None] + 3 + np.arange(3)).ravel()]
        vals = [np.ones(3 * n), np.ones(3 * len(six))]
        nodes = self.nodes
        normal = self.normals[nodes]
        # the coordinate axis furthest from the normal gives a well-conditioned first tangent
        axis = np.eye(3)[np.argmin(np.abs(normal), axis=1)]
        t1 = np.cross(normal, axis)
        t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
        for k, t in enumerate((t1, np.cross(normal, t1))):
            rows.append((6 * nodes[:, None] + 3 + np.arange(3)).ravel())
            cols.append(np.repeat(first[nodes] + 3 + k, 3))
            vals.append(t.ravel())
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(6 * n, int(per_node.sum())))

    def completed(self, mesh: TriMesh, geom: ElementGeometry, basis: sp.csr_matrix) -> sp.csr_matrix:
        """``basis`` (6n, k), without normal rotations at the director nodes, with them set to the
        facets' mean drilling rotation, where the spring of :meth:`drilling_rows` is at rest:
        B - N (R B), R those rows and N placing n_i in node i's rotation (R N = I)."""
        nodes = self.nodes
        if not len(nodes):
            return sp.csr_matrix(basis)
        N = sp.csr_matrix((self.normals[nodes].ravel(), ((6 * nodes[:, None] + 3 + np.arange(3)).ravel(),
                                                        np.repeat(np.arange(len(nodes)), 3))),
                          shape=(6 * mesh.n_nodes, len(nodes)))
        return (basis - N @ (self.drilling_rows(mesh, geom) @ basis)).tocsr()


def _facet_rotations(mesh: TriMesh, geom: ElementGeometry, normals: np.ndarray,
                     director: np.ndarray) -> np.ndarray:
    """theta_l^e = P_i theta_i + n_i x_i^e at director nodes, theta_l^e = theta_i elsewhere."""
    n_el = mesh.n_elements
    Z = np.zeros((n_el, 3, 3, 18))
    for l in range(3):
        Z[:, l, :, 6 * l + 3:6 * l + 6] = np.eye(3)
    e, l = np.nonzero(director[mesh.triangles])
    if not len(e):
        return Z
    n_i = normals[mesh.triangles[e, l]]                       # (h, 3)
    c = np.sum(n_i * geom.normals[e], axis=1)
    P = np.eye(3) - n_i[:, :, None] * n_i[:, None, :]
    Pn_e = np.einsum("hab,hb->ha", P, geom.normals[e])
    rot = 6 * l[:, None] + 3 + np.arange(3)
    h = np.arange(len(e))
    Zh = np.zeros((len(e), 3, 18))
    Zh[h[:, None, None], np.arange(3)[None, :, None], rot[:, None, :]] = \
        P - n_i[:, :, None] * Pn_e[:, None, :] / c[:, None, None]
    # omega_e = sum_j a_j . u_j with a_j = lambda_e (-g_jy, g_jx, 0) / 2, the rotation of the CST
    g = geom.grad_n[e]                                        # (h, 3, 2)
    a_local = np.stack([-0.5 * g[..., 1], 0.5 * g[..., 0], np.zeros(g.shape[:2])], axis=-1)
    a = np.einsum("hdk,hjk->hjd", geom.frames[e], a_local)   # (h, j, 3)
    for j in range(3):
        Zh[:, :, 6 * j:6 * j + 3] = n_i[:, :, None] * a[:, j, None, :] / c[:, None, None]
    Z[e, l] = Zh
    return Z
