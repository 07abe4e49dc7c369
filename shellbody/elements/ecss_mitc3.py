"""ECSS-MITC3: membrane and bending strains smoothed at the edge centres (paper Sect. 3.2).

At the centre of edge E_m of element e the smoothed strain is the area-weighted
mean of e's strain and its neighbour's strain rotated into e's frame
(Eq. 58-64).  The three edge-centre values define a linear strain field in e
through J_EC^-1 (Eq. 55-57, 67-74).  Because that field is linear and equals
the smoothed values at the edge centres, the edge-centre quadrature rule
(weights A/3) integrates the stiffness exactly, so the stiffness only needs
the three edge-centre strains.  Shear is MITC3's.

Edges without a neighbour use the element itself (Eq. 59 note).  An edge
shared by more than two elements (a junction) is treated as a boundary edge:
strains of plates meeting at a junction are not continuous across it, so
averaging them would be wrong.  A boundary edge that lies in a declared
symmetry plane is smoothed with the mirror image of the element, so a
symmetric part model smooths as the full model does.  An edge between sections of different
thickness is a boundary edge too: the strains jump there (the resultants are continuous).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import scipy.sparse as sp

from ..mesh.trimesh import LOCAL_EDGES, TriMesh
from .base import ON_PLANE, Plane, ShellElement, Smoothing, mitc3_shear, plane_offset
from .facet_rotation import in_plane_map, rotation_between_normals, unit
from .geometry import ElementGeometry
from .operators import voigt_rotation

# J_EC^-1 of Eq. 57: corner strains (i, j, k) from edge-centre strains (E1, E2, E3).
J_EC_INV = np.array([[1.0, -1.0, 1.0], [1.0, 1.0, -1.0], [-1.0, 1.0, 1.0]])


def _edge_axes(mesh: TriMesh) -> np.ndarray:
    p = mesh.nodes[mesh.triangles]
    return unit(p[:, LOCAL_EDGES[:, 1]] - p[:, LOCAL_EDGES[:, 0]])  # (E, 3, 3)


def _mirror_maps(mesh: TriMesh, geom: ElementGeometry, planes: Sequence[Plane], boundary: np.ndarray,
                 axes: np.ndarray, transfer: str) -> tuple[np.ndarray, np.ndarray]:
    """Half-edges on a symmetry plane and the map of e's strain to its mirror image, in e's frame."""
    p = mesh.nodes[mesh.triangles]
    ends = np.stack([p[:, LOCAL_EDGES[:, 0]], p[:, LOCAL_EDGES[:, 1]]], axis=2)  # (E, 3, 2, 3)
    size = float(np.ptp(mesh.nodes, axis=0).max())
    hit = np.zeros(boundary.shape, bool)
    normal = np.zeros(boundary.shape + (3,))
    for plane in planes:
        offset, n = plane_offset(ends, plane)
        on = (np.abs(offset) < ON_PLANE * size).all(axis=2) & boundary & ~hit
        hit |= on
        normal[on] = n
    e, m = np.nonzero(hit)
    if not len(e):
        return (e, m), np.zeros((0, 3, 3))
    frame = geom.frames[e]
    n_plane = normal[e, m]
    house = np.eye(3) - 2 * n_plane[:, :, None] * n_plane[:, None, :]
    mirrored = house @ frame  # frame of the mirror element (left-handed, which strains ignore)
    axis, cos, sin = rotation_between_normals(mirrored[:, :, 2], frame[:, :, 2], axes[e, m])
    q = in_plane_map(frame, mirrored, axis, cos, sin, transfer)
    return (e, m), voigt_rotation(q)


def edge_centre_smoothing(mesh: TriMesh, geom: ElementGeometry, planes: Sequence[Plane],
                          transfer: str, regions: np.ndarray | None = None) -> Smoothing:
    """Smoothing matrix of Eq. 59-64 with one sample point per edge centre (3E points); ``transfer``
    carries the neighbour's strain into e's frame (:mod:`.facet_rotation`); an edge between elements
    of different ``regions`` (sections) is a boundary edge."""
    n_el = mesh.n_elements
    topo = mesh.edges
    nb = topo.neighbour
    if regions is not None:
        nb = np.where((nb >= 0) & (regions[np.maximum(nb, 0)] != regions[:, None]), -1, nb)
    area = geom.area
    axes = _edge_axes(mesh)
    point = np.arange(3 * n_el).reshape(n_el, 3)
    own = np.repeat(np.arange(n_el)[:, None], 3, axis=1)
    inner = nb >= 0
    alpha = np.where(inner, area[:, None] / (area[:, None] + area[np.maximum(nb, 0)]), 1.0)

    self_block = alpha[..., None, None] * np.eye(3)
    boundary = topo.edge_count[topo.element_edges] == 1
    (me, mm), mirror = _mirror_maps(mesh, geom, planes, boundary, axes, transfer)
    self_block[me, mm] = 0.5 * (np.eye(3) + mirror)

    e, m = np.nonzero(inner)
    k = nb[e, m]
    axis, cos, sin = rotation_between_normals(geom.normals[k], geom.normals[e], axes[e, m])
    t = voigt_rotation(in_plane_map(geom.frames[e], geom.frames[k], axis, cos, sin, transfer))
    nb_block = (1.0 - alpha[e, m])[:, None, None] * t

    def coo(pt, el, blocks):
        r = (3 * pt)[:, None, None] + np.arange(3)[None, :, None]
        c = (3 * el)[:, None, None] + np.arange(3)[None, None, :]
        return np.broadcast_to(r, blocks.shape).ravel(), np.broadcast_to(c, blocks.shape).ravel(), blocks.ravel()

    r1, c1, v1 = coo(point.ravel(), own.ravel(), self_block.reshape(-1, 3, 3))
    r2, c2, v2 = coo(point[e, m], k, nb_block)
    S = sp.csr_matrix((np.concatenate([v1, v2]), (np.concatenate([r1, r2]), np.concatenate([c1, c2]))),
                      shape=(9 * n_el, 3 * n_el))
    corners = sp.kron(sp.identity(n_el), sp.kron(J_EC_INV, np.eye(3)), format="csr")
    domain = sp.csr_matrix((np.repeat(area / 3.0, 3), (np.arange(3 * n_el), np.repeat(np.arange(n_el), 3))),
                           shape=(3 * n_el, n_el))
    return Smoothing(S=S, domain=domain, corners=corners)


ECSS_MITC3 = ShellElement(
    name="ecss-mitc3",
    description="ECSS-MITC3: edge-centre strain-smoothed membrane and bending, MITC3 shear",
    smoothing=edge_centre_smoothing,
    shear=mitc3_shear,
)
