"""Thickness given at element corners (Nastran CTRIA3/CQUAD4 T1 to T4, Abaqus nodal thickness).

Each triangle carries its three corner values; its thickness is their mean (exact for the
membrane, shear and mass of a thickness linear over it, whose integral it gives).  Smoothing
elements average strains only across edges where the thickness is continuous, so the parts of a
mesh over which it is continuous are found from the corner values on each shared edge.
"""
from __future__ import annotations

import numpy as np

from .trimesh import LOCAL_EDGES, TriMesh

_SAME = 1e-9   # relative: corner values closer than this are one


def split_corners(corners: np.ndarray) -> np.ndarray:
    """(triangles, 3) the corner values of each triangle of cells with values ``corners`` (cells,
    3 or 4) at their corners: a triangle's own, or for each of a quad's four triangles about its
    centre (:func:`.quads.split_quads`) its two corners' and the centre's, the quad's mean."""
    if corners.shape[1] == 3:
        return corners
    centre = np.broadcast_to(corners.mean(axis=1, keepdims=True), corners.shape)
    return np.stack([corners, np.roll(corners, -1, axis=1), centre], axis=-1).reshape(-1, 3)


def continuous_parts(mesh: TriMesh, corners: np.ndarray) -> np.ndarray:
    """(E,) labels of the parts of ``mesh`` joined through edges on which the two elements' corner
    values ``corners`` (E, 3) agree at both nodes: over each part the thickness is continuous."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components   # here: csgraph loads scipy.linalg (docs/fmu.md)

    topology = mesh.edges
    e, m = np.nonzero(topology.neighbour >= 0)
    f, n = topology.neighbour[e, m], topology.neighbour_edge[e, m]
    mine, theirs = corners[e[:, None], LOCAL_EDGES[m]], corners[f[:, None], LOCAL_EDGES[n]]
    aligned = mesh.triangles[e, LOCAL_EDGES[m, 0]] == mesh.triangles[f, LOCAL_EDGES[n, 0]]
    theirs = np.where(aligned[:, None], theirs, theirs[:, ::-1])
    same = (np.abs(mine - theirs) <= _SAME * np.abs(mine)).all(axis=1)
    graph = coo_matrix((np.ones(int(same.sum())), (e[same], f[same])), shape=(mesh.n_elements,) * 2)
    return connected_components(graph, directed=False)[1]
