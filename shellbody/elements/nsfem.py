"""NS-FEM (node-based smoothed FEM, Liu and co-authors) for shells, with MITC3 shear.

Each node's smoothing domain takes a third of every element around it (of each section's elements
apart, where sections of different thickness meet at the node).  The
membrane and bending strains are smoothed over that domain in a node frame
(normal = area-weighted mean of the facet normals); facet strains are rotated
into it by the smallest rotation between the normals.  Transverse shear is
not smoothed: NS-FEM uses the MITC3 shear of each element, so the comparison
with MITC3 isolates the effect of the node-based smoothing.  For stress
recovery an element takes the mean of its three nodes' smoothed strains.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import scipy.sparse as sp

from ..mesh.trimesh import TriMesh
from .base import Plane, ShellElement, Smoothing, mitc3_shear
from .facet_rotation import in_plane_map, rotation_between_normals, unit
from .geometry import ElementGeometry
from .nodal_director import nodal_normals
from .operators import voigt_rotation


def node_frames(mesh: TriMesh, geom: ElementGeometry) -> np.ndarray:
    """(n, 3, 3) frames whose z axis is the area-weighted mean facet normal."""
    z = nodal_normals(mesh, geom)
    ref = np.eye(3)[np.argmin(np.abs(z), axis=1)]
    x = unit(ref - np.sum(ref * z, axis=1, keepdims=True) * z)
    return np.stack([x, np.cross(z, x), z], axis=2)


def node_smoothing(mesh: TriMesh, geom: ElementGeometry, planes: Sequence[Plane],
                   transfer: str, regions: np.ndarray | None = None) -> Smoothing:
    """One smoothing domain per node, or per node and region (section) where ``regions`` meet at it:
    strains differ between sections, so no domain takes elements of two."""
    n_el, tris = mesh.n_elements, mesh.triangles
    el = np.repeat(np.arange(n_el), 3)
    regions = np.zeros(n_el, int) if regions is None else regions
    stride = int(regions.max()) + 1
    domains, nd = np.unique(tris.ravel() * stride + regions[el], return_inverse=True)   # each corner's domain
    n_domains = len(domains)
    node_area = np.bincount(nd, np.repeat(geom.area / 3.0, 3), minlength=n_domains)
    frames = node_frames(mesh, geom)[domains // stride]
    axis, cos, sin = rotation_between_normals(geom.normals[el], frames[nd, :, 2])
    q = in_plane_map(frames[nd], geom.frames[el], axis, cos, sin, transfer)
    to_node = voigt_rotation(q)                        # element frame -> node frame
    to_elem = voigt_rotation(np.swapaxes(q, 1, 2))     # node frame -> element frame
    w = (geom.area[el] / 3.0) / node_area[nd]

    a = np.arange(3)
    rows = (3 * nd)[:, None, None] + a[None, :, None]
    cols = (3 * el)[:, None, None] + a[None, None, :]
    shape = to_node.shape
    S = sp.csr_matrix(((w[:, None, None] * to_node).ravel(),
                       (np.broadcast_to(rows, shape).ravel(), np.broadcast_to(cols, shape).ravel())),
                      shape=(3 * n_domains, 3 * n_el))
    # Corner c of element e gets the mean over e's nodes of their strains in e's frame.
    corner_rows = (9 * el)[:, None, None, None] + 3 * np.arange(3)[None, :, None, None] + a[None, None, :, None]
    corner_cols = (3 * nd)[:, None, None, None] + a[None, None, None, :]
    blocks = np.broadcast_to((to_elem / 3.0)[:, None], (len(el), 3, 3, 3))
    corners = sp.csr_matrix((blocks.ravel(), (np.broadcast_to(corner_rows, blocks.shape).ravel(),
                                              np.broadcast_to(corner_cols, blocks.shape).ravel())),
                            shape=(9 * n_el, 3 * n_domains))
    domain = sp.csr_matrix((geom.area[el] / 3.0, (nd, el)), shape=(n_domains, n_el))
    return Smoothing(S=S, domain=domain, corners=corners)


NS_FEM = ShellElement(
    name="ns-fem",
    description="NS-FEM: node-based smoothed membrane and bending, MITC3 shear",
    smoothing=node_smoothing,
    shear=mitc3_shear,
)
