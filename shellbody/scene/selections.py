"""Node selections: a named mesh set, a box, a plane, a cylinder, the node nearest a
point, or the union / intersection of other selections.

Geometric tests use a tolerance ``tol`` (default 1e-6 times the mesh size).
An empty selection is an error that names it.
"""
from __future__ import annotations

import numpy as np

from ..errors import SceneError
from ..mesh.trimesh import TriMesh
from .table import Table, positive

KINDS = ("set", "box", "plane", "cylinder", "near", "union", "intersection", "all")

MAX_LEVER = 50   # body sizes from an interface's or a point mass's point to its nearest node


def check_lever(t: Table, nodes: np.ndarray, point: np.ndarray, mesh: TriMesh, whose: str) -> None:
    """A rigid lever that long makes the reduction lose the body's modes to round-off: on the double
    pendulum's shell (0.5 m) a tip point 25 m away ran, one 50 m away had its free-free modes
    refused as inaccurate, and 5e6 m made the mass matrix lose its positivity."""
    size = float(np.ptp(mesh.nodes, axis=0).max())
    lever = float(np.linalg.norm(mesh.nodes[nodes] - point, axis=1).min())
    if lever > MAX_LEVER * size:
        raise t.error("point", f"is {lever:.3g} from the {whose} nearest node, {lever / size:.0f} times the body's "
                               f"size ({size:.3g}); beyond {MAX_LEVER} sizes the reduction loses the body's modes to "
                               "round-off: put the point on the body, or make the lever a rigid body")


def _unit(t: Table, key: str) -> np.ndarray:
    v = np.asarray(t.vector(key))
    n = np.linalg.norm(v)
    if n == 0:
        raise t.error(key, "must not be the zero vector")
    return v / n


def select_nodes(mesh: TriMesh, spec: Table, known: dict[str, np.ndarray]) -> np.ndarray:
    """Node indices of a selection."""
    kinds = [k for k in KINDS if k in spec]
    if len(kinds) != 1:
        raise SceneError(f"{spec.source}: selection '{spec.path}' needs exactly one of {list(KINDS)}, "
                         f"got {kinds or list(spec.keys())}")
    kind = kinds[0]
    size = float(np.ptp(mesh.nodes, axis=0).max()) or 1.0
    tol = spec.get("tol", float, 1e-6 * size, positive)
    x = mesh.nodes
    if kind == "all":
        spec.get("all", bool)
        nodes = np.arange(mesh.n_nodes)
    elif kind == "set":
        name = spec.get("set", str)
        if name in mesh.node_sets:
            nodes = mesh.node_sets[name]
        elif name in known:
            nodes = known[name]
        else:
            raise spec.error("set", f"names no node set of mesh '{mesh.name}' "
                                    f"(it has {sorted(mesh.node_sets) + sorted(known)})")
    elif kind == "box":
        b = spec.table("box")
        lo, hi = np.asarray(b.vector("min")), np.asarray(b.vector("max"))
        b.finish()
        nodes = np.flatnonzero(((x >= lo - tol) & (x <= hi + tol)).all(axis=1))
    elif kind == "plane":
        p = spec.table("plane")
        point, normal = np.asarray(p.vector("point")), _unit(p, "normal")
        p.finish()
        nodes = np.flatnonzero(np.abs((x - point) @ normal) <= tol)
    elif kind == "cylinder":
        c = spec.table("cylinder")
        point, axis = np.asarray(c.vector("point")), _unit(c, "axis")
        radius = c.get("radius", float, check=positive)
        c.finish()
        rel = x - point
        dist = np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1)
        nodes = np.flatnonzero(np.abs(dist - radius) <= tol)
    elif kind == "near":
        point = np.asarray(spec.vector("near"))
        nodes = np.array([int(np.argmin(np.linalg.norm(x - point, axis=1)))])
    else:
        names = spec.get(kind, list)
        if not all(isinstance(n, str) for n in names):
            raise spec.error(kind, f"must be a list of selection names, got {names!r}")
        missing = [n for n in names if n not in known and n not in mesh.node_sets]
        if missing or not names:
            raise spec.error(kind, f"names unknown selections {missing}" if missing else "is empty")
        sets = [known.get(n, mesh.node_sets.get(n)) for n in names]
        nodes = sets[0]
        for s in sets[1:]:
            nodes = np.union1d(nodes, s) if kind == "union" else np.intersect1d(nodes, s)
    spec.finish()
    if len(nodes) == 0:
        raise SceneError(f"{spec.source}: selection '{spec.path}' selects no node of mesh '{mesh.name}'")
    return np.asarray(nodes, dtype=np.int64)
