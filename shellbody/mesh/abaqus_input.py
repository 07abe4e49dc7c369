"""Abaqus input made flat for meshio: one ``*Node`` block, then the elements and sets.

meshio's reader makes each ``*Node`` block replace the nodes before it, so a file whose nodes come
in several blocks lost all but the last, and the elements before it took the last block's nodes by
their indices, in silence.  It also reads no parts and assemblies (Abaqus/CAE's default): such a
file holds each part's mesh in the part's own coordinates, between ``*Part`` and ``*End Part``,
and places it in the ``*Assembly`` by an ``*Instance``, whose first data line is a translation
and second a rotation (points a and b on the axis, in the assembly's coordinates, and the angle in
degrees, right-handed about a to b), the translation applied first.  The assembly may add nodes of
its own (reference points) and sets of the instance's nodes and elements (``instance=`` on
``*Nset`` and ``*Elset``).

:func:`flat_input` rewrites a file as one flat mesh: every node in one block (the instance's
placed), the elements and sets in file order (a ``*Node, nset=`` block's set as an ``*Nset``), and
the assembly's sets of the instance under their own names; ``*Include`` files are read in place.
One instance is read: the file's only one, or the one named (``instance`` in the scene's mesh
table); a mesh of several would be bodies with no shared node (the ties between them are not read).
The ``*Shell Section`` thicknesses, and the ``*Nodal Thickness`` lines of nodal-thickness sections,
are read here for a body's ``thickness = "mesh"``, and the MASS and ROTARYI elements for its
``masses = "mesh"`` (:mod:`.abaqus_masses`).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MeshError
from .abaqus_masses import (CoupledMass, Coupling, NodeMass, coupled_masses, couplings, is_mass_element,
                            node_masses, reference_labels, set_labels)
from .abaqus_materials import materials, section_materials
from .trimesh import FileMaterial

WAY_OUT = ("write the input file without parts and an assembly (Abaqus/CAE: Model > Edit Attributes > "
           "'Do not use parts and assemblies in input files'), or export the mesh as one part")
MESH_KEYWORDS = ("node", "element", "nset", "elset", "shell section", "nodal thickness", "mass",
                 "rotary inertia", "nonstructural mass")   # what a mesh takes of a part
NOT_FOR_MESHIO = ("node", "shell section", "nodal thickness", "mass", "rotary inertia",
                  "nonstructural mass")   # read here; "node" is written flat
# element families that meshio reads as triangles or quads but that are no shells: rigid surfaces
# and axisymmetric sections.  meshio's own writer gives every triangle R3D3 and every quad CAX4P, so a
# file of those alone is a surface mesh; beside shell elements they are another part of the model.
NOT_SHELLS = {"R3D": "rigid", "R2D": "rigid", "CAX": "axisymmetric", "SAX": "axisymmetric", "CPS": "plane stress",
              "CPE": "plane strain"}
# keywords that make or move nodes and elements, which meshio does not carry out
GENERATORS = ("system", "ngen", "nfill", "ncopy", "nmap", "elgen", "elcopy")


@dataclass
class _Block:
    """A keyword line, its keyword and options (names in lower case), and its data lines."""

    line: str
    keyword: str
    options: dict[str, str]
    data: list[str]


@dataclass(frozen=True)
class FlatInput:
    """The flat text that meshio reads right, and what of the assembly it leaves out."""

    text: str
    instance: str | None   # the instance read, for a file with an assembly
    unread_sets: list[str]   # the assembly's sets of its own nodes (reference points), which are no shell nodes
    shell_sections: dict[str, float]   # element set -> thickness of the *Shell Section blocks (NaN: none)
    nodal_sections: list[str]          # element sets whose *Shell Section takes its thickness from the nodes
    nodal_thickness: list[tuple[str, float]]   # (node label or node set, thickness) of *Nodal Thickness
    section_materials: dict[str, FileMaterial]   # element set -> the material its *Shell Section names
    node_masses: list[NodeMass]        # point masses of MASS and ROTARYI elements
    coupled_masses: list[CoupledMass]  # point masses on the assembly's reference points, by their couplings
    couplings: list[Coupling]          # the assembly's couplings
    nonstructural: list[tuple[str, str, float]]   # (element set, units, value) of *Nonstructural Mass


def _blocks(path: Path, text: str) -> list[_Block]:
    """The keyword blocks of ``text``, comments dropped and ``*Include`` files put in place."""
    blocks: list[_Block] = []
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith("**"):
            continue
        if not line.startswith("*"):
            if blocks:
                blocks[-1].data.append(line)
            continue
        keyword, *fields = (f.strip() for f in line[1:].split(","))
        options = {k.strip().lower(): v.strip() for k, _, v in (f.partition("=") for f in fields if f)}
        if keyword.lower() == "include":
            included = path.parent / options.get("input", "")
            if not included.is_file():
                raise MeshError(f"mesh file '{path}': *Include file '{included}' does not exist")
            blocks += _blocks(included, included.read_text(errors="replace"))
            continue
        blocks.append(_Block(line, keyword.lower(), options, []))
    return blocks


def _placement(path: Path, name: str, data: list[str]):
    """The map of an instance's data lines from the part's coordinates to the assembly's: the
    translation t, then the rotation R about the axis through a, x -> a + R (x + t - a)."""
    try:
        numbers = [[float(v) for v in line.rstrip(",").split(",")] for line in data[:2]]
    except ValueError:
        numbers = None
    if numbers is None or [len(n) for n in numbers] not in ([], [3], [3, 7]):
        raise MeshError(f"mesh file '{path}': instance '{name}' has placement lines that are not a translation "
                        f"(3 numbers) and a rotation (7 numbers): {data[:2]}")
    t = np.array(numbers[0] if numbers else [0.0, 0.0, 0.0])
    a, b, angle = (np.array(numbers[1][:3]), np.array(numbers[1][3:6]), numbers[1][6]) if len(numbers) > 1 else \
        (np.zeros(3), np.zeros(3), 0.0)
    if angle == 0.0:
        return lambda x: x + t
    if not np.linalg.norm(b - a) > 0:
        raise MeshError(f"mesh file '{path}': instance '{name}' is rotated about an axis whose two points coincide")
    from scipy.spatial.transform import Rotation

    R = Rotation.from_rotvec(np.radians(angle) * (b - a) / np.linalg.norm(b - a)).as_matrix()
    return lambda x: a + (x + t - a) @ R.T


def _placed_nodes(path: Path, block: _Block, place) -> list[str]:
    """A ``*Node`` block's data lines with their coordinates placed (absent ones are 0)."""
    fields = [line.rstrip(",").split(",") for line in block.data]
    x = np.zeros((len(fields), 3))
    for row, line, (_, *coordinates) in zip(x, block.data, fields):
        try:
            row[:len(coordinates)] = [float(c) for c in coordinates]
        except ValueError:
            raise MeshError(f"mesh file '{path}': a *Node line of the instanced part is not a label and up to "
                            f"three coordinates: '{line}'") from None
    return [f"{f[0].strip()}, {p[0]!r}, {p[1]!r}, {p[2]!r}" for f, p in zip(fields, place(x).tolist())]


def _sections(blocks: list[_Block]):
    """The parts' blocks by name, the instances (name, part, placement lines, own blocks), and the
    assembly's other blocks."""
    parts: dict[str, list[_Block]] = {}
    instances: list[tuple[str, str, list[str], list[_Block]]] = []
    assembly: list[_Block] = []
    where: list[_Block] | None = None   # the blocks that the current block belongs to
    for block in blocks:
        kw = block.keyword
        if kw == "part":
            where = parts.setdefault(block.options.get("name", "?"), [])
        elif kw == "instance":
            instances.append((block.options.get("name", "?"), block.options.get("part", ""), block.data, []))
            where = instances[-1][3]
        elif kw == "end instance":
            where = assembly
        elif kw == "assembly":
            where = assembly
        elif kw in ("end part", "end assembly"):
            where = None
        elif where is not None:
            where.append(block)
    return parts, instances, assembly


def _instance_blocks(path: Path, blocks: list[_Block],
                     instance: str | None) -> tuple[list[_Block], str, list[str], list[_Block]]:
    """The mesh blocks of the file's instance named ``instance``, or of its one instance (its nodes
    placed, the assembly's sets of it without ``instance=``), its name, the names of the
    assembly's sets of its own nodes (module docstring), and the assembly's blocks."""
    parts, instances, assembly = _sections(blocks)
    names = [name for name, *_ in instances]
    if instance is not None:
        chosen = [i for i in instances if i[0].lower() == instance.lower()]
        if not chosen:
            raise MeshError(f"mesh file '{path}' has no part instance '{instance}' (it has {names})")
    elif len(instances) != 1:
        raise MeshError(f"mesh file '{path}' has {len(instances)} part instances{f' {names}' if names else ''}; "
                        "shellbody reads one instance as a mesh (instances share no node, and the ties between "
                        f"them are not read): name it with instance = \"...\" in the mesh table, or {WAY_OUT}")
    else:
        chosen = instances
    name, part, placement, own = chosen[0]
    if part and part not in parts:
        raise MeshError(f"mesh file '{path}': instance '{name}' is of part '{part}', which the file does not define")
    place = _placement(path, name, placement)
    mesh = [dataclasses.replace(b, data=_placed_nodes(path, b, place)) if b.keyword == "node" else b
            for b in parts.get(part, []) + own if b.keyword in MESH_KEYWORDS]
    unread = []
    for block in assembly:
        if block.keyword not in ("nset", "elset"):
            continue
        of = block.options.get("instance")
        if of is None:
            unread.append(block.options.get(block.keyword, "?"))
        if of is None or of.lower() != name.lower():   # the assembly's own nodes, or another instance's
            continue
        options = {k: v for k, v in block.options.items() if k != "instance"}
        keyword = "Nset" if block.keyword == "nset" else "Elset"
        mesh.append(_Block(f"*{keyword}, " + ", ".join(f"{k}={v}" if v else k for k, v in options.items()),
                           block.keyword, options, block.data))
    return mesh, name, unread, assembly


def _node_labels(path: Path, lines: list[str]) -> list[str]:
    """The labels of ``*Node`` data lines; a label defined twice is refused."""
    labels = [line.split(",", 1)[0].strip() for line in lines]
    try:
        numbers = np.array([int(label) for label in labels], dtype=np.int64)
    except ValueError:
        bad = next(line for line, label in zip(lines, labels) if not label.lstrip("-").isdigit())
        raise MeshError(f"mesh file '{path}': the *Node line '{bad}' does not start with a node label") from None
    unique, counts = np.unique(numbers, return_counts=True)
    if (counts > 1).any():
        twice = unique[counts > 1]
        raise MeshError(f"mesh file '{path}': node {twice[0]} is defined {counts[counts > 1][0]} times "
                        f"({len(twice)} labels are defined more than once)")
    return labels


def _refuse_generators(path: Path, blocks: list[_Block]) -> None:
    """Refuse what would leave nodes unmade or misplaced: node and element generation, a local
    system for node coordinates (*System, *Node with a cylindrical or spherical system=)."""
    made = next((b for b in blocks if b.keyword in GENERATORS), None)
    if made is not None:
        raise MeshError(f"mesh file '{path}': *{made.line[1:].split(',')[0].strip()} makes or moves nodes or "
                        "elements, which meshio does not do: write the mesh out with its nodes and elements listed "
                        "(Abaqus/CAE writes them so)")
    local = next((b for b in blocks if b.keyword == "node" and b.options.get("system", "r").lower() != "r"), None)
    if local is not None:
        raise MeshError(f"mesh file '{path}': '{local.line}' gives its nodes in a cylindrical or spherical system, "
                        "which meshio reads as Cartesian coordinates: write them in the global system")


def _family(block: _Block) -> str | None:
    kind = block.options.get("type", "").upper()
    return next((name for prefix, name in NOT_SHELLS.items() if kind.startswith(prefix)), None)


def _refuse_non_shells(path: Path, elements: list[_Block]) -> None:
    """Refuse rigid or axisymmetric elements beside shell elements (``NOT_SHELLS``)."""
    other = [b for b in elements if _family(b)]
    if other and len(other) < len(elements):
        b = other[0]
        first = b.data[0].split(",")[0].strip() if b.data else "?"
        raise MeshError(f"mesh file '{path}': elements of type {b.options['type'].upper()} (from element {first}) are "
                        f"{_family(b)} elements beside the shell's: leave them out of its mesh (a rigid part is a "
                        "rigid body of the scene)")


def flat_input(path: Path, text: str, instance: str | None = None) -> FlatInput:
    """The Abaqus input ``text`` of ``path`` as one flat mesh that meshio reads right (module
    docstring): the part instance named ``instance``, which a file of several needs."""
    blocks = _blocks(path, text)
    known = materials(path, blocks)   # before an instance is picked: materials are the model's
    unread: list[str] = []
    if any(b.keyword in ("part", "instance") for b in blocks):
        blocks, instance, unread, assembly = _instance_blocks(path, blocks, instance)
        ties, refs = couplings(path, assembly, instance)
        coupled, on_shell = coupled_masses(path, assembly, instance, ties, refs)
        masses, references = node_masses(path, blocks) + on_shell, set()
    elif instance is not None:
        raise MeshError(f"mesh file '{path}' has no parts and assembly, so no instance '{instance}' to read")
    else:   # a flat file's reference nodes are among its nodes: they are no shell nodes
        ties, refs = couplings(path, blocks, None)
        coupled, masses = coupled_masses(path, blocks, None, ties, refs)
        references = reference_labels(refs)
        blocks = [_without_nodes(path, b, references) for b in blocks]
    _refuse_generators(path, blocks)
    nodes = [b for b in blocks if b.keyword == "node"]
    node_lines = [line for b in nodes for line in b.data]
    labels = _node_labels(path, node_lines)
    lines = ["*Node", *node_lines]
    first = 0
    for b in nodes:   # a *Node block's nset option: meshio reads no option of *Node
        if b.options.get("nset"):
            lines += [f"*Nset, nset={b.options['nset']}", *labels[first:first + len(b.data)]]
        first += len(b.data)
    _refuse_non_shells(path, [b for b in blocks if b.keyword == "element"])
    for b in blocks:
        if b.keyword in MESH_KEYWORDS and b.keyword not in NOT_FOR_MESHIO and not is_mass_element(b):
            lines += [b.line, *b.data]
    sections = dict(_shell_section(path, b) for b in blocks if b.keyword == "shell section")
    nodal = [b.options.get("elset", "?") for b in blocks
             if b.keyword == "shell section" and "nodal thickness" in b.options]
    thickness = [entry for b in blocks if b.keyword == "nodal thickness" for entry in _nodal_thickness(path, b)]
    return FlatInput("\n".join(lines) + "\n", instance, unread, sections, nodal, thickness,
                     section_materials(blocks, known), masses, coupled, ties,
                     [_nonstructural_mass(path, b) for b in blocks if b.keyword == "nonstructural mass"])


def _without_nodes(path: Path, block: _Block, labels: set[str]) -> _Block:
    """A ``*Node`` or ``*Nset`` block without the nodes ``labels`` (an ``*Nset``'s labels listed)."""
    if not labels:
        return block
    if block.keyword == "node":
        return dataclasses.replace(block, data=[line for line in block.data if line.split(",")[0].strip() not in labels])
    if block.keyword == "nset":
        kept = [label for label in set_labels(path, block) if label not in labels]
        options = {k: v for k, v in block.options.items() if k != "generate"}
        line = "*Nset, " + ", ".join(f"{k}={v}" if v else k for k, v in options.items())
        return _Block(line, "nset", options, [", ".join(kept[k:k + 16]) for k in range(0, len(kept), 16)])
    return block


def _nonstructural_mass(path: Path, block: _Block) -> tuple[str, str, float]:
    """(element set, units, value) of a ``*Nonstructural Mass``: units ``mass per unit area`` or
    ``total mass`` (spread over the set by area), the two a shell's mass can take."""
    units = block.options.get("units", "").lower()
    if units not in ("mass per unit area", "total mass"):
        raise MeshError(f"mesh file '{path}': '{block.line}' gives a non-structural mass in units '{units}'; "
                        "shellbody reads 'mass per unit area' and 'total mass' on shells")
    try:
        value = float(block.data[0].split(",")[0])
    except (IndexError, ValueError):
        raise MeshError(f"mesh file '{path}': '{block.line}' has no number on its data line") from None
    if not value >= 0:
        raise MeshError(f"mesh file '{path}': '{block.line}' gives the non-structural mass {value:g}, which must be >= 0")
    return block.options.get("elset", "?"), units, value


def _nodal_thickness(path: Path, block: _Block) -> list[tuple[str, float]]:
    """(node label or node set, thickness) of a ``*Nodal Thickness`` block's data lines."""
    entries = []
    for line in block.data:
        fields = [f.strip() for f in line.split(",")]
        try:
            entries.append((fields[0], float(fields[1])))
        except (IndexError, ValueError):
            raise MeshError(f"mesh file '{path}': the *Nodal Thickness line '{line}' is not a node (or node set) and "
                            "a thickness") from None
    return entries


def _shell_section(path: Path, block: _Block) -> tuple[str, float]:
    """(element set, thickness) of a ``*Shell Section``: its first data line's first number, NaN for
    a composite or nodal-thickness section, or one without (no one thickness an element).  An
    offset of the reference surface from the mid-surface is refused: the nodes are not on it."""
    offset = block.options.get("offset", "0")
    try:
        at_middle = float(offset) == 0.0
    except ValueError:
        at_middle = False
    if not at_middle:
        raise MeshError(f"mesh file '{path}': '{block.line}' puts the shell's reference surface off its mid-surface "
                        f"(offset={offset}), which shellbody does not model: the nodes must lie on the mid-surface")
    if "composite" in block.options or "nodal thickness" in block.options:
        return block.options.get("elset", "?"), np.nan
    try:
        return block.options.get("elset", "?"), float(block.data[0].split(",")[0])
    except (IndexError, ValueError):
        return block.options.get("elset", "?"), np.nan
