"""A check of a Gmsh file's counts and node tags before meshio reads it.

meshio sizes its arrays by the counts a file declares (the nodes and elements of ``$Nodes`` and
``$Elements``, and of each entity block in format 4.1) and fills them as it reads: a corrupt count
of 1e9 in a file of a few hundred lines made it take all the memory there was, and the process was
killed.  A count larger than the lines its section holds cannot be right, so such a file is refused.
meshio also maps format 4.1's node tags through an array as long as the largest tag: one tag of
1e9 among 25 nodes took 7.8 GB.  Tags that sparse are refused, with the way out (renumber).
Binary files are checked the same way, their counts against the bytes left.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import MeshError
from .labels import gmsh_labels, gmsh_section

SPARSE_TAGS = 10_000_000   # a largest node tag above this and 10 times the nodes: meshio's map is too long


def _declared(lines: list[str], per_item: int, four: bool) -> list[int]:
    """The counts a ``$Nodes`` (per_item 2 lines in 4.1) or ``$Elements`` (1) section declares, as
    far as they can be followed (its total, then each entity block's)."""
    counts = [int(lines[0].split()[1 if four else 0])]
    if four:
        i = 1
        for _ in range(min(int(lines[0].split()[0]), len(lines))):
            count = int(lines[i].split()[3])
            counts.append(count)
            i += 1 + per_item * count
            if i >= len(lines):
                break
    return counts


def checked_labels(path: Path, text: str) -> tuple[np.ndarray | None, dict | None]:
    """The node and element labels of an ASCII Gmsh file (:func:`.labels.file_labels`), after refusing
    counts it cannot hold and node tags too sparse for meshio (module docstring)."""
    version = (gmsh_section(text, "MeshFormat")[:1] or [""])[0].split()
    four = bool(version) and version[0].startswith("4")
    for section, per_item in (("Nodes", 2), ("Elements", 1)):
        lines = [line for line in gmsh_section(text, section) if line.strip()]
        try:
            counts = _declared(lines, per_item, four)
        except (IndexError, ValueError):   # a structure meshio will name, or not a count
            continue
        worst = max(counts)
        if worst > len(lines):
            raise MeshError(f"mesh file '{path}': its ${section} section declares {worst} entries but holds "
                            f"{len(lines)} lines: the count is corrupt")
    try:
        nodes, cells = gmsh_labels(text)
    except (IndexError, ValueError):   # labels we cannot follow: meshio names what is wrong
        return None, None
    if four and nodes is not None and len(nodes):
        _sparse(path, int(nodes.max()), len(nodes))
    return nodes, cells


def _too_many(path: Path, section: str, count: int, each: int, room: int) -> None:
    if count * each > room:
        raise MeshError(f"mesh file '{path}': its ${section} section declares {count} entries of at least {each} "
                        f"bytes but {room} bytes are left: the count is corrupt")


def _sparse(path: Path, largest: int, n: int) -> None:
    if largest > max(SPARSE_TAGS, 10 * n):
        raise MeshError(f"mesh file '{path}': node tag {largest} among {n} nodes; meshio maps the tags through an "
                        f"array that long ({8 * largest / 2**30:.1f} GiB): renumber the nodes "
                        "(Gmsh: gmsh.model.mesh.renumberNodes())")


def check_binary(path: Path, data: bytes) -> None:
    """Refuse a binary Gmsh file whose counts exceed the bytes left, or whose 4.1 node tags are too
    sparse for meshio (module docstring); what cannot be followed is left to meshio."""
    try:
        version, _, size = data[:64].split(b"\n")[1].split()[:3]
        size, four = int(size), version.startswith(b"4")
        start = data.index(b"$Nodes\n") + len(b"$Nodes\n")
        if not four:
            line_end = data.index(b"\n", start)
            _too_many(path, "Nodes", int(data[start:line_end]), 4 + 24, len(data) - line_end)
            return
        word = np.dtype(f"<u{size}")
        blocks, total = (int(v) for v in np.frombuffer(data, word, 2, start))
        at = start + 4 * size
        _too_many(path, "Nodes", total, size + 24, len(data) - at)
        largest = 0
        for _ in range(blocks):
            _, _, parametric = np.frombuffer(data, "<i4", 3, at)
            n = int(np.frombuffer(data, word, 1, at + 12)[0])
            at += 12 + size
            _too_many(path, "Nodes", n, size + 24, len(data) - at)
            if n:
                largest = max(largest, int(np.frombuffer(data, word, n, at).max()))
            at += n * size + n * 8 * (3 + 3 * bool(parametric))
        _sparse(path, largest, total)
    except (IndexError, ValueError):
        return
