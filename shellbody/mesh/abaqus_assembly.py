"""Abaqus input written with parts and an assembly (Abaqus/CAE's default), made flat for meshio.

Such a file holds each part's mesh in the part's own coordinates, between ``*Part`` and
``*End Part``, and places it in the ``*Assembly`` by an ``*Instance``: its first data line a
translation, its second a rotation (points a and b on the axis, in the assembly's coordinates, and
the angle in degrees, right-handed about a to b), the translation applied first.  The assembly may
add nodes of its own (reference points) and sets of the instance's nodes and elements
(``instance=`` on ``*Nset`` and ``*Elset``).

meshio reads none of this structure: it ignores the instances, and each ``*Node`` block replaces
the nodes before it, so a moved instance came in at the wrong place and a reference point in the
assembly broke the read.  :func:`flatten_assembly` rewrites the file as one flat mesh: the
instanced part's nodes placed, its elements and sets, and the assembly's sets of the instance under
their own names.  One instance is read; a mesh of several would be bodies with no shared node (the
ties between them are not read), and is refused.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MeshError

WAY_OUT = ("write the input file without parts and an assembly (Abaqus/CAE: Model > Edit Attributes > "
           "'Do not use parts and assemblies in input files'), or export the mesh as one part")
MESH_KEYWORDS = ("node", "element", "nset", "elset")   # what meshio reads of a part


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
    instance: str
    unread_sets: list[str]   # the assembly's sets of its own nodes (reference points), which are no shell nodes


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


def _sections(path: Path, blocks: list[_Block]):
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


def flatten_assembly(path: Path, text: str) -> FlatInput | None:
    """The flat input of an Abaqus file with parts and an assembly (module docstring), or None for a
    flat file."""
    blocks = _blocks(path, text)
    if not any(b.keyword in ("part", "instance") for b in blocks):
        return None
    parts, instances, assembly = _sections(path, blocks)
    if len(instances) != 1:
        names = ", ".join(name for name, *_ in instances)
        raise MeshError(f"mesh file '{path}' has {len(instances)} part instances{f' ({names})' if names else ''}; "
                        "shellbody reads one instance as a mesh (instances share no node, and the ties between "
                        f"them are not read): {WAY_OUT}")
    name, part, placement, own = instances[0]
    if part and part not in parts:
        raise MeshError(f"mesh file '{path}': instance '{name}' is of part '{part}', which the file does not define")
    place = _placement(path, name, placement)
    lines: list[str] = []
    for block in (parts.get(part, []) + own):
        if block.keyword in MESH_KEYWORDS:
            lines += [block.line, *(_placed_nodes(path, block, place) if block.keyword == "node" else block.data)]
    unread = []
    for block in assembly:
        if block.keyword not in ("nset", "elset"):
            continue
        if block.options.get("instance", "").lower() != name.lower():
            unread.append(block.options.get(block.keyword, "?"))
            continue
        keyword = "Nset" if block.keyword == "nset" else "Elset"
        options = [f"{k}={v}" if v else k for k, v in block.options.items() if k != "instance"]
        lines += [f"*{keyword}, " + ", ".join(options), *block.data]
    return FlatInput("\n".join(lines) + "\n", name, unread)
