"""Abaqus masses, couplings and non-structural masses put on the nodes and elements of the mesh that
meshio read: node labels and set names (Abaqus ignores their case) become indices."""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..errors import MeshError, ShellbodyWarning
from .abaqus_masses import CoupledMass, Coupling, NodeMass
from .trimesh import FileConnector, FileMass, triangle_areas


def per_area(path: Path, given: list[tuple[str, str, float]], points: np.ndarray, tris: np.ndarray,
              element_sets: dict[str, np.ndarray]) -> dict[str, float]:
    """{element set: non-structural mass per area} of Abaqus ``*Nonstructural Mass`` lines, a total
    mass spread over its set by area."""
    sets = {name.lower(): elements for name, elements in element_sets.items()}   # Abaqus names ignore case
    out = {}
    for elset, units, value in given:
        elements = sets.get(elset.lower())
        if elements is None or not len(elements):
            raise MeshError(f"mesh file '{path}': *Nonstructural Mass names element set '{elset}', which holds no "
                            "shell element")
        area = triangle_areas(points, tris[elements]).sum()
        out[next(k for k in element_sets if k.lower() == elset.lower())] = value / area if units == "total mass" \
            else value
    return out


def node_masses(path: Path, masses: list[NodeMass], points: np.ndarray,
                 node_labels: np.ndarray | None) -> list[FileMass]:
    """The Abaqus point masses on their nodes; one on a node the mesh does not have is refused."""
    index = {str(label): i for i, label in enumerate(node_labels)} if node_labels is not None else {}
    out = []
    for m in masses:
        if m.label not in index:
            raise MeshError(f"mesh file '{path}': {m.elements} is on node {m.label}, which is no node of the shell's "
                            "mesh (a reference point's coupling is not read): give the mass in the scene")
        i = index[m.label]
        out.append(FileMass(f"mass on node {m.label}", np.array([i]), points[i], m.mass, m.inertia,
                            f"'{path}' ({m.elements})", f"on node {m.label}"))
    return out


def coupling_connectors(path: Path, found: list[Coupling], m, node_labels: np.ndarray | None) -> dict:
    """The Abaqus couplings as connectors on the shell nodes of their node sets and labels; one that
    names something else is unusable."""
    index = {str(label): i for i, label in enumerate(node_labels)} if node_labels is not None else {}
    sets = {name.lower(): nodes for name, nodes in m.point_sets.items()}   # Abaqus set names ignore case
    out = {}
    for c in found:
        nodes, unusable = [], c.unusable
        for entry in c.carriers:
            found_nodes = sets.get(entry.lower(), [index[entry]] if entry in index else None)
            if found_nodes is None:
                unusable = unusable or f"ties its reference node to '{entry}', which is no node set or node of the shell"
            else:
                nodes.extend(np.asarray(found_nodes, dtype=int).tolist())
        name = f"coupling {c.name}"
        out[name] = FileConnector(name, np.unique(np.asarray(nodes, dtype=np.int64)), c.point,
                                  "rigid" if c.kinematic else "average", f"'{path}' ({c.line})", unusable=unusable)
    return out


def coupled_masses(path: Path, masses: list[CoupledMass], connectors: dict) -> list[FileMass]:
    """The Abaqus reference points' masses on the shell nodes their couplings tie them to; a
    kinematic coupling, which also stiffens the shell there, is warned of."""
    out = []
    for mass in masses:
        tie = connectors[f"coupling {mass.coupling.name}"]
        if tie.unusable:
            raise MeshError(f"mesh file '{path}': {tie.name}, which carries {mass.elements}, {tie.unusable}")
        out.append(FileMass(f"mass of {tie.name}", tie.nodes, tie.point, mass.mass, mass.inertia,
                            f"'{path}' ({mass.elements})", f"by {tie.name}", tie.name))
    kinematic = sorted({mass.coupling.name for mass in masses if mass.coupling.kinematic})
    if kinematic:
        warnings.warn(f"mesh file '{path}': kinematic couplings {kinematic} tie their reference points rigidly, which "
                      "also stiffens the shell there: shellbody carries each one's mass by the least-squares rigid "
                      "fit of its nodes, as a distributing coupling of uniform weights does, and adds no stiffness",
                      ShellbodyWarning, stacklevel=3)
    return out
