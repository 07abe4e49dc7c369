"""The node and element labels of a mesh file, which meshio renumbers from 0.

Read from Abaqus ``.inp`` (``*NODE`` and ``*ELEMENT`` data lines) and ASCII
Gmsh ``.msh`` 2.2 and 4.1 (the node and element tags), in the order in which
meshio lists the points and, for each cell type, its cells, so that errors name
the file's own labels (1-based in both).  Other formats (VTU, binary Gmsh) carry none.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

GMSH_TYPES = {2: "triangle", 3: "quad"}   # Gmsh's element types of the surface cells read


def file_text(path: Path) -> str | None:
    """The text of a file that may carry labels (Abaqus, Gmsh), or None: other formats, and binary
    files, which carry none readable."""
    if path.suffix.lower() not in (".inp", ".msh"):
        return None
    try:
        return path.read_text()
    except (UnicodeDecodeError, OSError):
        return None


def file_labels(path: Path, text: str | None,
                cell_types: list[str]) -> tuple[np.ndarray | None, dict[str, np.ndarray] | None]:
    """(node labels, the labels of each surface cell type's cells in file order) of the file whose
    :func:`file_text` is ``text``, or None where it has none or they do not match what meshio read
    (``cell_types``: the type of each of meshio's cell blocks, in order)."""
    if text is None:
        return None, None
    if path.suffix.lower() == ".inp":
        return _abaqus_labels(text, cell_types)
    return None, None   # Gmsh's are read before meshio (gmsh_input.checked_labels), Nastran's with its cards


def _arrays(cells: dict[str, list[int]]) -> dict[str, np.ndarray]:
    return {kind: np.asarray(labels) for kind, labels in cells.items()}


def _first_integer(line: str) -> int:
    return int(line.split(",")[0])


def _abaqus_labels(text: str, cell_types: list[str]):
    """meshio makes one cell block per ``*ELEMENT`` section, in file order."""
    nodes, sections, current = [], [], None
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("**"):
            continue
        if line.startswith("*"):
            keyword = line[1:].split(",")[0].strip().upper()
            current = nodes if keyword == "NODE" else [] if keyword == "ELEMENT" else None
            if keyword == "ELEMENT":
                sections.append(current)
            continue
        if current is not None:
            try:
                current.append(_first_integer(line))
            except ValueError:   # a continuation line of a long element: no label
                continue
    if len(sections) != len(cell_types):
        return np.asarray(nodes), None
    cells: dict[str, list[int]] = {}
    for kind, labels in zip(cell_types, sections):
        cells.setdefault(kind, []).extend(labels)
    return np.asarray(nodes), _arrays(cells)


def gmsh_section(text: str, name: str) -> list[str]:
    """The lines between ``$name`` and ``$Endname`` of an ASCII Gmsh file (none if it has no such section)."""
    start, end = text.find(f"${name}\n"), text.find(f"$End{name}")
    return text[start + len(name) + 2:end].split("\n") if 0 <= start < end else []


def gmsh_labels(text: str) -> tuple[np.ndarray | None, dict[str, np.ndarray] | None]:
    """The node tags and each surface cell type's element tags of an ASCII Gmsh 2.2 or 4.1 file."""
    version = gmsh_section(text, "MeshFormat")[0].split()[0]
    nodes_lines, element_lines = gmsh_section(text, "Nodes"), gmsh_section(text, "Elements")
    if not nodes_lines or not element_lines:
        return None, None
    if version.startswith("2"):
        nodes = [int(line.split()[0]) for line in nodes_lines[1:] if line.strip()]
        cells = {kind: [] for kind in GMSH_TYPES.values()}
        for fields in (line.split() for line in element_lines[1:] if line.strip()):
            if int(fields[1]) in GMSH_TYPES:
                cells[GMSH_TYPES[int(fields[1])]].append(int(fields[0]))
        return np.asarray(nodes), _arrays(cells)
    nodes, i, blocks = [], 1, int(nodes_lines[0].split()[0])
    for _ in range(blocks):   # a block: its header, the tags, then the coordinates
        count = int(nodes_lines[i].split()[3])
        nodes += [int(line) for line in nodes_lines[i + 1:i + 1 + count]]
        i += 1 + 2 * count
    cells, i, blocks = {kind: [] for kind in GMSH_TYPES.values()}, 1, int(element_lines[0].split()[0])
    for _ in range(blocks):
        _, _, kind, count = (int(v) for v in element_lines[i].split())
        if kind in GMSH_TYPES:
            cells[GMSH_TYPES[kind]] += [int(line.split()[0]) for line in element_lines[i + 1:i + 1 + count]]
        i += 1 + count
    return np.asarray(nodes), _arrays(cells)
