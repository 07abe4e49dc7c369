"""Mesh checks that fail with a message naming the offending node or element (by the file's labels
where it has them, :mod:`.labels`)."""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..errors import MeshError
from ..limits import MAX_MAGNITUDE, TOO_LARGE
from .trimesh import TriMesh, triangle_areas


# neighbours whose normals differ by more than 150 degrees overlap: a real fold (a box beam's
# 90-degree corner) stays far below
FOLD_COSINE = np.cos(np.radians(150.0))


def validate_mesh(mesh: TriMesh, allow_junctions: bool = False, area_tol: float = 1e-10) -> None:
    """Raise :class:`MeshError` for the first defect found.

    Checks, in order: shape of the arrays, node indices in range, NaN or Inf
    coordinates, unused nodes, duplicate nodes, zero-area triangles, edges
    shared by more than two triangles (unless ``allow_junctions``),
    inconsistent orientation (an inverted triangle) across a manifold edge, and
    triangles folded over a neighbour (normals more than 150 degrees apart).
    """
    where = f"mesh '{mesh.name}'"
    nodes, tris = mesh.nodes, mesh.triangles
    if nodes.ndim != 2 or nodes.shape[1] != 3:
        raise MeshError(f"{where}: node coordinates must have shape (n, 3), got {nodes.shape}")
    if tris.ndim != 2 or tris.shape[1] != 3 or len(tris) == 0:
        raise MeshError(f"{where}: connectivity must have shape (e, 3) with e > 0, got {tris.shape}")
    bad = np.flatnonzero((tris < 0).any(1) | (tris >= len(nodes)).any(1))
    if bad.size:
        raise MeshError(f"{where}: element {bad[0]} refers to a node index outside 0..{len(nodes) - 1}: {tris[bad[0]].tolist()}")
    bad = np.flatnonzero(~np.isfinite(nodes).all(1))
    if bad.size:
        raise MeshError(f"{where}: {mesh.node_name(bad[0])} has a non-finite coordinate {nodes[bad[0]].tolist()}")
    bad = np.flatnonzero((np.abs(nodes) > MAX_MAGNITUDE).any(1))
    if bad.size:
        raise MeshError(f"{where}: {mesh.node_name(bad[0])}'s coordinates {nodes[bad[0]].tolist()} "
                        f"{TOO_LARGE.format(np.abs(nodes[bad[0]]).max())}")
    used = np.zeros(len(nodes), bool)
    used[tris.ravel()] = True
    if not used.all():
        n = int(np.flatnonzero(~used)[0])
        raise MeshError(f"{where}: {mesh.node_name(n)} is used by no element ({int((~used).sum())} unused nodes); "
                        "a node outside the shell, such as a reference point, has no place in its mesh: remove it "
                        "(interfaces and loads take a point with 'at')")

    size = float(np.ptp(nodes, axis=0).max()) or 1.0
    pairs = cKDTree(nodes).query_pairs(1e-9 * size, output_type="ndarray")
    if len(pairs):
        a, b = sorted(pairs[0])
        raise MeshError(f"{where}: {mesh.node_name(a)} and {mesh.node_name(b)} coincide at {nodes[a].tolist()} "
                        "(duplicate node)")

    areas = triangle_areas(nodes, tris)
    p = nodes[tris]
    longest = np.max(np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2), axis=1)
    bad = np.flatnonzero(areas <= area_tol * longest**2)
    if bad.size:
        e = int(bad[0])
        raise MeshError(f"{where}: {mesh.element_name(e)} (nodes {mesh.node_list(tris[e])}) has zero area")

    topo = mesh.edges
    if not allow_junctions and (topo.edge_count > 2).any():
        g = int(np.flatnonzero(topo.edge_count > 2)[0])
        els = topo.edge_elements[topo.edge_ptr[g]:topo.edge_ptr[g + 1]]
        raise MeshError(
            f"{where}: the edge between nodes {mesh.node_list(topo.edge_nodes[g])} is shared by {len(els)} elements "
            f"{mesh.element_list(els)}; "
            "set allow_junctions = true for a junction"
        )
    flipped = np.argwhere(topo.same_direction)
    if len(flipped):
        e, m = flipped[0]
        raise MeshError(
            f"{where}: {mesh.element_name(e)} is inverted relative to its neighbour "
            f"{mesh.element_name(topo.neighbour[e, m])} "
            "(inconsistent node order across their shared edge)"
        )
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    normals = cross / np.linalg.norm(cross, axis=1, keepdims=True)
    e, m = np.nonzero(topo.neighbour >= 0)
    cosine = np.einsum("ij,ij->i", normals[e], normals[topo.neighbour[e, m]])
    folded = np.flatnonzero(cosine < FOLD_COSINE)
    if folded.size:
        k = folded[np.argmin(cosine[folded])]
        angle = np.degrees(np.arccos(np.clip(cosine[k], -1, 1)))
        raise MeshError(
            f"{where}: {mesh.element_name(e[k])} is folded over its neighbour "
            f"{mesh.element_name(topo.neighbour[e[k], m[k]])}: their normals differ by {angle:.0f} degrees "
            "(the mesh overlaps itself there; a distortion of 0.4 cells or more does this)"
        )
