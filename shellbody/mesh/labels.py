"""The node and element labels of a mesh file, which meshio renumbers from 0.

Read from Abaqus ``.inp`` (``*NODE`` and ``*ELEMENT`` data lines) and ASCII
Gmsh ``.msh`` 2.2 and 4.1 (the node and element tags), in the order in which
meshio lists the points and the triangles, so that errors name the file's own
labels (1-based in both).  Other formats (VTU, binary Gmsh) carry none.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

GMSH_TRIANGLE = 2   # Gmsh's element type of the 3-node triangle


def file_labels(path: Path, cell_types: list[str]) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(node labels, triangle labels) of the file, or None where the file has none or they do not
    match what meshio read (``cell_types``: the type of each of meshio's cell blocks, in order)."""
    try:
        text = path.read_text()
    except (UnicodeDecodeError, OSError):   # binary files carry no readable labels
        return None, None
    if path.suffix.lower() == ".inp":
        return _abaqus_labels(text, cell_types)
    if path.suffix.lower() == ".msh" and "$MeshFormat" in text:
        return _gmsh_labels(text)
    return None, None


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
    triangles = [label for kind, labels in zip(cell_types, sections) if kind == "triangle" for label in labels]
    return np.asarray(nodes), np.asarray(triangles)


def _gmsh_section(text: str, name: str) -> list[str]:
    start, end = text.find(f"${name}\n"), text.find(f"$End{name}")
    return text[start + len(name) + 2:end].split("\n") if 0 <= start < end else []


def _gmsh_labels(text: str):
    version = _gmsh_section(text, "MeshFormat")[0].split()[0]
    nodes_lines, element_lines = _gmsh_section(text, "Nodes"), _gmsh_section(text, "Elements")
    if not nodes_lines or not element_lines:
        return None, None
    if version.startswith("2"):
        nodes = [int(line.split()[0]) for line in nodes_lines[1:] if line.strip()]
        triangles = [int(f[0]) for f in (line.split() for line in element_lines[1:] if line.strip())
                     if int(f[1]) == GMSH_TRIANGLE]
        return np.asarray(nodes), np.asarray(triangles)
    nodes, i, blocks = [], 1, int(nodes_lines[0].split()[0])
    for _ in range(blocks):   # a block: its header, the tags, then the coordinates
        count = int(nodes_lines[i].split()[3])
        nodes += [int(line) for line in nodes_lines[i + 1:i + 1 + count]]
        i += 1 + 2 * count
    triangles, i, blocks = [], 1, int(element_lines[0].split()[0])
    for _ in range(blocks):
        _, _, kind, count = (int(v) for v in element_lines[i].split())
        if kind == GMSH_TRIANGLE:
            triangles += [int(line.split()[0]) for line in element_lines[i + 1:i + 1 + count]]
        i += 1 + count
    return np.asarray(nodes), np.asarray(triangles)
