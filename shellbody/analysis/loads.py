"""Consistent nodal load vectors of surface tractions, pressure, gravity and point loads."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..elements.geometry import ElementGeometry
from ..elements.operators import EDGE_CENTRES, shape_values
from ..errors import SceneError
from ..scene.expressions import Expression
from ..scene.model import Load, ShellBody


def _area_load(body: ShellBody, geom: ElementGeometry, load: Load) -> np.ndarray:
    """f_l = int q(x) N_l dA by the edge-centre rule, exact for a linear q."""
    mesh = body.mesh
    els = np.arange(mesh.n_elements) if load.elements is None else load.elements
    n = shape_values(EDGE_CENTRES)                            # (3 points, 3 nodes)
    pts = np.einsum("pl,eld->epd", n, mesh.nodes[mesh.triangles[els]])
    w = geom.area[els, None] / 3.0                            # (E, 3 points)
    if load.kind == "surface":
        q = np.broadcast_to(np.asarray(load.value), pts.shape)
    else:
        p = load.value
        if isinstance(p, Expression):
            p = p(x=pts[..., 0], y=pts[..., 1], z=pts[..., 2])
            if not np.all(np.isfinite(p)):
                raise SceneError(f"[{load.where}] pressure is not finite somewhere on body '{body.name}'")
        q = np.broadcast_to(np.asarray(p, float), pts.shape[:2])[..., None] * geom.normals[els, None, :]
    nodal = np.einsum("ep,pl,epd->eld", w, n, q)
    f = np.zeros((mesh.n_nodes, 6))
    np.add.at(f[:, :3], mesh.triangles[els].ravel(), nodal.reshape(-1, 3))
    return f.ravel()


def load_vector(body: ShellBody, loads: list[Load], mass: sp.spmatrix | None = None) -> np.ndarray:
    """Sum of the body's loads as a global force vector (6 per node)."""
    geom = ElementGeometry.of(body.mesh)
    f = np.zeros(6 * body.mesh.n_nodes)
    for load in loads:
        if load.body != body.name:
            continue
        if load.kind in ("surface", "pressure"):
            f += _area_load(body, geom, load)
        elif load.kind == "gravity":
            acc = np.zeros((body.mesh.n_nodes, 6))
            acc[:, :3] = load.value
            f += mass @ acc.ravel()
        else:
            nodal = f.reshape(-1, 6)
            nodal[load.nodes, :3] += load.value
            nodal[load.nodes, 3:] += load.moment
    return f
