"""The point masses a shell body carries: the scene's ``[bodies.NAME.masses.MASS]`` tables, or the
mesh file's (``masses = "mesh"``: Nastran CONM2 cards, Abaqus MASS and ROTARYI elements)
(:mod:`shellbody.point_masses`)."""
from __future__ import annotations

import warnings

import numpy as np

from ..errors import SceneError, ShellbodyWarning
from ..mesh.trimesh import TriMesh
from ..point_masses import PointMass
from .sections import FROM_MESH
from .selections import check_lever, select_nodes
from .table import Table, positive


def body_masses(t: Table, mesh: TriMesh, selections: dict[str, np.ndarray]) -> list[PointMass]:
    """The point masses of the body table ``t``: ``masses = "mesh"``, the file's, or a table of the
    scene's own; a file's masses the scene leaves out are warned of."""
    if t.data.get("masses") == FROM_MESH:
        t.get("masses", str)
        return _file_masses(t, mesh)
    if mesh.point_masses:
        total = sum(m.mass for m in mesh.point_masses)
        warnings.warn(f"{t.source}: mesh '{mesh.name}' gives {len(mesh.point_masses)} point masses "
                      f"({', '.join(m.name for m in mesh.point_masses[:3])}{', ...' * (len(mesh.point_masses) > 3)}; "
                      f"{total:g} in all) that '{t.key_path('masses')}' leaves out: masses = \"{FROM_MESH}\" takes "
                      "them", ShellbodyWarning, stacklevel=4)
    return _scene_masses(t.table("masses", None), mesh, selections)


def _file_masses(t: Table, mesh: TriMesh) -> list[PointMass]:
    if not mesh.point_masses:
        raise t.error("masses", f"is \"{FROM_MESH}\", but mesh '{mesh.name}' gives no point mass (Nastran CONM2 "
                                "cards and Abaqus MASS elements do)")
    masses = []
    for found in mesh.point_masses:
        masses.append(PointMass(found.name, found.nodes, found.point, found.mass, found.inertia))
        problem = masses[-1].problem(mesh.nodes) if semi_definite(found.inertia) else \
            f"has the inertia {found.inertia.tolist()}, which is not positive semi-definite"
        if problem:
            raise t.error("masses", f"is \"{FROM_MESH}\", but {found.name} at {found.where}, carried "
                                    f"{found.carrier}, {problem}")
    return masses


def semi_definite(inertia: np.ndarray) -> bool:
    return bool(np.linalg.eigvalsh(inertia).min() >= -1e-12 * np.abs(inertia).max())


def inertia_matrix(t: Table, definite: bool) -> np.ndarray:
    """``inertia``: three principal moments or a symmetric 3x3 matrix, positive definite, or with
    ``definite`` false semi-definite (a point mass's may be zero)."""
    try:
        inertia = np.asarray(t.get("inertia", list), float)
    except (TypeError, ValueError):   # strings, ragged rows
        inertia = None
    if inertia is not None and inertia.shape == (3,):
        inertia = np.diag(inertia)
    shaped = inertia is not None and inertia.shape == (3, 3) and np.isfinite(inertia).all() \
        and np.allclose(inertia, inertia.T)
    if not shaped or (np.linalg.eigvalsh(inertia).min() <= 0 if definite else not semi_definite(inertia)):
        kind = "positive" if definite else "non-negative"
        raise t.error("inertia", f"must be three {kind} principal moments or a symmetric {kind} "
                                 f"{'' if definite else 'semi-'}definite 3x3 matrix")
    return inertia


def _scene_masses(t: Table | None, mesh: TriMesh, selections: dict[str, np.ndarray]) -> list[PointMass]:
    """``[bodies.NAME.masses.MASS]``: a mass, its ``point`` (default: its nodes' centroid), its
    ``inertia`` about the point (default none), and one selection form of [sets] for the nodes that
    carry it (:mod:`shellbody.point_masses`)."""
    if t is None:
        return []
    masses = []
    for name in t.keys():
        mt = t.table(name)
        mass = mt.get("mass", float, check=positive)
        inertia = inertia_matrix(mt, definite=False) if "inertia" in mt else np.zeros((3, 3))
        point = np.asarray(mt.vector("point")) if "point" in mt else None
        nodes = select_nodes(mesh, mt, selections)
        point = mesh.nodes[nodes].mean(axis=0) if point is None else point
        check_lever(mt, nodes, point, mesh, "mass's")
        masses.append(PointMass(name, nodes, point, mass, inertia))
        problem = masses[-1].problem(mesh.nodes)
        if problem:
            raise SceneError(f"{mt.source}: the point mass [{mt.path}] {problem}")
    t.finish()
    return masses
