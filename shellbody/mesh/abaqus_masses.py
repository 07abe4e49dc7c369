"""The point masses of an Abaqus input: MASS and ROTARYI elements on shell nodes, with the ``*Mass``
and ``*Rotary Inertia`` of their element sets; and, in an assembly, those on a reference point that
a ``*Coupling`` ties to shell nodes (Abaqus/CAE's point mass on a reference point).

A MASS element (one node) carries the isotropic mass of its set's ``*Mass`` line; a ROTARYI element
the inertia I11, I22, I33, I12, I13, I23 of its set's ``*Rotary Inertia`` about its node, in global
axes.  A node's MASS and ROTARYI elements make one point mass on it.  meshio reads neither (it
stops on them), so they are taken out of the text meshio reads here; anisotropic masses and local
orientations are refused, naming the set.  A reference point's mass is carried by the nodes of the
coupling's node-based surface (``*Surface, type=NODE``: node sets and labels of the instance); a
``*Distributing`` coupling is what shellbody's point masses do, a ``*Kinematic`` one also stiffens
the shell there, which a warning says.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MeshError

MASS_TYPES = ("MASS", "ROTARYI")
MAX_GENERATED = 10**7   # labels of a generated set: a corrupt range would fill the memory


@dataclass(frozen=True)
class NodeMass:
    """A point mass on the node ``label``: its mass and inertia, and the elements that give them."""

    label: str
    mass: float
    inertia: np.ndarray
    elements: str


def is_mass_element(block) -> bool:
    return block.keyword == "element" and block.options.get("type", "").upper() in MASS_TYPES


def set_labels(path: Path, block) -> list[str]:
    """The element labels of an ``*Elset`` block (``generate``: first, last, step)."""
    values = [v.strip() for line in block.data for v in line.split(",") if v.strip()]
    if "generate" not in block.options:
        return values
    try:
        first, last, step = (int(v) for v in (values + ["1"])[:3])
    except ValueError:
        first, last, step = 0, 0, 0
    if step <= 0 or not 0 <= last - first <= MAX_GENERATED * step:
        raise MeshError(f"mesh file '{path}': '{block.line}' generates no labels from {values} (first, last and a "
                        f"step > 0, at most {MAX_GENERATED} labels)")
    return [str(k) for k in range(first, last + 1, step)]


def _first_numbers(path: Path, block, count: int) -> list[float]:
    values = [v.strip() for line in block.data for v in line.split(",") if v.strip()]
    try:
        numbers = [float(v) for v in values[:count]]
    except ValueError:
        numbers = []
    if not numbers:
        raise MeshError(f"mesh file '{path}': '{block.line}' has no number on its data line")
    return numbers + [0.0] * (count - len(numbers))


def node_masses(path: Path, blocks: list) -> list[NodeMass]:
    """The point masses of the MASS and ROTARYI elements of ``blocks`` (module docstring)."""
    node_of: dict[str, tuple[str, str]] = {}   # element label -> (its node, its type)
    sets: dict[str, list[str]] = {}
    for b in blocks:
        if is_mass_element(b):
            for line in b.data:
                label, node, *_ = [f.strip() for f in line.split(",")] + [""]
                node_of[label] = (node, b.options["type"].upper())
                if b.options.get("elset"):
                    sets.setdefault(b.options["elset"].lower(), []).append(label)
        elif b.keyword == "elset":
            sets.setdefault(b.options.get("elset", "").lower(), []).extend(set_labels(path, b))
    per_node: dict[str, list] = {}
    for b in blocks:
        if b.keyword not in ("mass", "rotary inertia"):
            continue
        elset = b.options.get("elset", "")
        if "orientation" in b.options or b.options.get("type", "isotropic").lower() != "isotropic":
            raise MeshError(f"mesh file '{path}': '{b.line}' gives element set '{elset}' an anisotropic mass or a "
                            "local orientation, which shellbody does not read: give it in global axes")
        kind = "MASS" if b.keyword == "mass" else "ROTARYI"
        elements = [e for e in sets.get(elset.lower(), []) if node_of.get(e, ("", ""))[1] == kind]
        if not elements:
            raise MeshError(f"mesh file '{path}': '{b.line}' names element set '{elset}', which holds no {kind} element")
        if kind == "MASS":
            value, inertia = _first_numbers(path, b, 1)[0], np.zeros((3, 3))
        else:
            i11, i22, i33, i12, i13, i23 = _first_numbers(path, b, 6)
            value, inertia = 0.0, np.array([[i11, i12, i13], [i12, i22, i23], [i13, i23, i33]])
        for e in elements:
            per_node.setdefault(node_of[e][0], []).append((value, inertia, f"{kind} element {e}"))
    return [NodeMass(node, sum(v for v, _, _ in parts), sum(i for _, i, _ in parts),
                     " and ".join(w for _, _, w in parts)) for node, parts in per_node.items()]


@dataclass(frozen=True)
class Coupling:
    """A ``*Coupling`` of the assembly: its name, its reference node's point, whether it is kinematic
    (else distributing), the entries of its node-based surface (node sets and labels of the
    instance), its keyword line, and why shellbody cannot take it ('' where it can)."""

    name: str
    point: np.ndarray
    kinematic: bool
    carriers: list[str]
    line: str
    unusable: str = ""


@dataclass(frozen=True)
class CoupledMass:
    """A point mass on a reference point: its mass and inertia, the elements that give them, and the
    coupling that ties the point to the shell."""

    mass: float
    inertia: np.ndarray
    elements: str
    coupling: Coupling


def _own_nodes(path: Path, assembly: list) -> tuple[dict[str, np.ndarray], dict[str, list[str]]]:
    """The assembly's own nodes (label -> coordinates) and node sets (name, lower case -> labels)."""
    points, sets = {}, {}
    for b in assembly:
        if b.keyword == "node":
            for line in b.data:
                label, *x = [f.strip() for f in line.rstrip(",").split(",")]
                try:
                    points[label] = np.array([float(v) for v in x] + [0.0] * (3 - len(x)))[:3]
                except ValueError:
                    raise MeshError(f"mesh file '{path}': the assembly's *Node line '{line}' is not a label and "
                                    "coordinates") from None
        elif b.keyword == "nset" and "instance" not in b.options:
            sets.setdefault(b.options.get("nset", "").lower(), []).extend(set_labels(path, b))
    return points, sets


def couplings(path: Path, assembly: list, instance: str | None) -> tuple[list[Coupling], dict[str, list[str]]]:
    """Each ``*Coupling`` of an assembly (of a flat file, with ``instance`` None), and the labels of
    the reference nodes it names (by name)."""
    if not any(b.keyword == "coupling" for b in assembly):   # a flat file's nodes are not parsed twice
        return [], {}
    own_points, own_sets = _own_nodes(path, assembly)
    prefix = f"{instance.lower()}." if instance else None
    surfaces = {}
    for b in assembly:
        if b.keyword == "surface":
            entries = [line.split(",")[0].strip() for line in b.data]
            surfaces[b.options.get("name", "").lower()] = (b.options.get("type", "element").lower(), entries, b.line)
    out, refs = [], {}
    for k, b in enumerate(assembly):
        if b.keyword != "coupling":
            continue
        name, surface, ref = b.options.get("constraint name", "?"), b.options.get("surface", "").lower(), \
            b.options.get("ref node", "")
        labels = own_sets.get(ref.lower(), [ref])
        kind, entries, line = surfaces.get(surface, ("", [], ""))
        unusable = "" if kind == "node" else (
            f"ties its reference node to the element-based surface of '{line}'" if line else
            f"ties its reference node to surface '{surface}', which the file does not define")
        one = labels[0] if len(labels) == 1 and labels[0] in own_points else None
        if not unusable and one is None:
            unusable = f"has the reference node '{ref}', which is no one node of the assembly"
        following = assembly[k + 1].keyword if k + 1 < len(assembly) else ""
        point = own_points[one] if one is not None else np.full(3, np.nan)
        carriers = [e[len(prefix):] if prefix and e.lower().startswith(prefix) else e for e in entries]
        out.append(Coupling(name, point, following == "kinematic", carriers, b.line, unusable))
        refs[name] = labels
    return out, refs


def coupled_masses(path: Path, blocks: list, instance: str | None,
                   found: list[Coupling], refs: dict[str, list[str]]) -> tuple[list[CoupledMass], list[NodeMass]]:
    """The masses of the MASS and ROTARYI elements of ``blocks`` (an assembly's, or with
    ``instance`` None a flat file's): on a reference node that one of the couplings ``found`` ties
    to the shell, and on the shell's nodes (an assembly's as ``instance.label``)."""
    prefix = f"{instance.lower()}." if instance is not None else None
    coupled, on_shell = [], []
    for m in node_masses(path, blocks):
        if prefix is not None and m.label.lower().startswith(prefix):
            on_shell.append(NodeMass(m.label[len(prefix):], m.mass, m.inertia, m.elements))
            continue
        tied = [c for c in found if m.label in refs[c.name]]
        if not tied and prefix is None:   # a flat file's node that is no reference node: a shell node
            on_shell.append(m)
            continue
        if not tied:
            raise MeshError(f"mesh file '{path}': {m.elements} is on node {m.label}, which is neither a node of "
                            f"instance '{instance}' nor a reference point that a *Coupling ties to the shell"
                            if m.label not in _own_nodes(path, blocks)[0] else
                            f"mesh file '{path}': {m.elements} is on the reference point {m.label}, which no "
                            "*Coupling ties to the shell: shellbody carries a mass on shell nodes only")
        if tied[0].unusable:
            raise MeshError(f"mesh file '{path}': coupling '{tied[0].name}' of {m.elements} {tied[0].unusable}; "
                            "shellbody reads couplings to node-based surfaces (*Surface, type=NODE)")
        coupled.append(CoupledMass(m.mass, m.inertia, m.elements, tied[0]))
    return coupled, on_shell


def reference_labels(refs: dict[str, list[str]]) -> set[str]:
    """The labels of the couplings' reference nodes, which are no shell nodes."""
    return {label for labels in refs.values() for label in labels}
