"""The point masses a shell body carries: the scene's ``[bodies.NAME.masses.MASS]`` tables, or the
mesh file's (``masses = "mesh"``: Nastran CONM2 cards, Abaqus MASS and ROTARYI elements)
(:mod:`shellbody.point_masses`)."""
from __future__ import annotations

import warnings

import numpy as np

from ..errors import ShellbodyWarning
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
    masses, spread = [], []
    for found in mesh.point_masses:
        if not semi_definite(found.inertia):
            raise t.error("masses", f"is \"{FROM_MESH}\", but {found.name} at {found.where} has the inertia "
                                    f"{found.inertia.tolist()}, which is not positive semi-definite")
        masses.append(_carried(PointMass(found.name, found.nodes, found.point, found.mass, found.inertia), mesh,
                               spread))
        _check_carriers(masses[-1], lambda message: t.error("masses", f"is \"{FROM_MESH}\", but {found.name} at "
                                                                      f"{found.where} {message}"))
    _warn_of_spread(t.source, t.key_path("masses"), spread)
    return masses


# nodes that may carry one point mass: its mass matrix couples all their translations, (3k)^2
# entries (a mass over 2000 nodes of a 3721-node plate gave 3.6e7 nonzeros against the shell's 1.3e5)
MAX_CARRIERS = 1000


def _check_carriers(mass: PointMass, error) -> None:
    if len(mass.nodes) > MAX_CARRIERS:
        raise error(f"is carried by {len(mass.nodes)} nodes, more than {MAX_CARRIERS}: its mass matrix would couple "
                    f"all their translations ({(3 * len(mass.nodes)) ** 2:.2g} entries); carry it by the nodes it is "
                    "fastened to, or give a mass spread over the shell as nonstructural_mass")


def _carried(mass: PointMass, mesh: TriMesh, spread: list[str]) -> PointMass:
    """The mass on its nodes, or where they cannot carry it (one node, or nodes on one line, under an
    offset point or an inertia: :meth:`PointMass.carried`) on them and their neighbours, which
    ``spread`` notes.  The neighbours take in a whole triangle, so they can."""
    if mass.carried(mesh.nodes):
        return mass
    ring = np.unique(mesh.triangles[np.isin(mesh.triangles, mass.nodes).any(axis=1)])
    spread.append(f"{mass.name} ({len(mass.nodes)} node{'s' * (len(mass.nodes) > 1)}, {len(ring)} with their "
                  "neighbours)")
    return PointMass(mass.name, ring, mass.point, mass.mass, mass.inertia)


def _warn_of_spread(source: str, key: str, spread: list[str]) -> None:
    if spread:
        warnings.warn(f"{source}: '{key}': {', '.join(spread)}: these point masses have an "
                      "offset point or an inertia that one node, or nodes on one line, cannot carry, so each is "
                      "carried by its nodes and their neighbours (their least-squares rigid fit), the rotation of "
                      "the patch around it", ShellbodyWarning, stacklevel=5)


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
    masses, spread = [], []
    for name in t.keys():
        mt = t.table(name)
        mass = mt.get("mass", float, check=positive)
        inertia = inertia_matrix(mt, definite=False) if "inertia" in mt else np.zeros((3, 3))
        point = np.asarray(mt.vector("point")) if "point" in mt else None
        nodes = select_nodes(mesh, mt, selections)
        point = mesh.nodes[nodes].mean(axis=0) if point is None else point
        check_lever(mt, nodes, point, mesh, "mass's")
        masses.append(_carried(PointMass(name, nodes, point, mass, inertia), mesh, spread))
        _check_carriers(masses[-1], lambda message: mt.error("mass", message))
    t.finish()
    _warn_of_spread(t.source, t.path, spread)
    return masses
