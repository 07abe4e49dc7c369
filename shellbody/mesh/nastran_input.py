"""What a Nastran bulk data file holds beyond what meshio makes of it.

meshio reads GRID and CTRIA3/CQUAD4 cards, keeps the grid and element ids (``points_id``,
``cells_id``) and each element's property id (cell data ``nastran:ref``), and reads a grid's
coordinate system CP (point data ``nastran:ref``) without applying it: a grid given in a local
system would come in at the wrong place.  It also reads every field of an element card after its
grids as another grid.  This module cuts the shell cards to their grids before meshio reads them,
refuses grids in local systems, and reads the thickness of each PSHELL card (free field, small or
large fixed field), so that a body's ``thickness = "mesh"`` takes it for the elements of that
property (element set ``property_<PID>``).
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import MeshError

NASTRAN_SUFFIXES = (".bdf", ".nas", ".fem")   # what meshio reads as Nastran
_EXPONENT = re.compile(r"^([+-]?[0-9.]+)([+-][0-9]+)$")   # Nastran's 1.-2 for 1.e-2
SHELL_CARDS = {"CTRIA3": 3, "CQUAD4": 4}   # the elements read, and their grids


def property_set(pid: int) -> str:
    return f"property_{pid}"


def refuse_local_grids(path: Path, m) -> None:
    """Refuse grids whose coordinates are given in a coordinate system other than the basic one."""
    systems = np.asarray(m.point_data.get("nastran:ref", np.zeros(0, int)))
    local = np.flatnonzero(systems != 0)
    if not len(local):
        return
    # meshio lists the CP of the grids that give one: only where every grid does is the i-th the i-th grid's
    which = f"GRID {m.points_id[local[0]]} is" if len(systems) == len(m.points) and hasattr(m, "points_id") else \
        "a GRID is"
    raise MeshError(f"mesh file '{path}': {which} given in coordinate system {systems[local[0]]} ({len(local)} in "
                    "local systems), which meshio reads as basic coordinates: write the grids in the basic "
                    "system (CP blank or 0)")


def _number(field: str) -> float:
    field = field.strip().upper().replace("D", "E")
    return float(_EXPONENT.sub(r"\1e\2", field))


def _fields(line: str, large: bool = False) -> list[str]:
    """A card line's fields: comma-separated (free field), or 8 characters each (small field), or 8
    then four of 16 (large field: its name ends in '*', and so do its continuation lines)."""
    line = line.rstrip("\n")
    if "," in line:
        return [f.strip() for f in line.split(",")]
    if large or line[:8].strip().endswith("*"):
        return [line[:8].strip()] + [line[8 + 16 * k:24 + 16 * k].strip() for k in range(4)]
    return [line[8 * k:8 * k + 8].strip() for k in range(10)]


def _data(line: str, large: bool) -> list[str]:
    """A card line's data fields, without its name (or continuation mark) and end mark."""
    fields = _fields(line, large)
    return fields[1:] if "," in line else fields[1:5] if large else fields[1:9]


def _continues(line: str) -> bool:
    return line[:1] in ("+", "*", ",") or (line[:8].strip() == "" and line.strip() != "")


def plain_shell_cards(text: str) -> str:
    """``text`` with every CTRIA3 and CQUAD4 card cut to its element id, property id and grids, in
    free field: meshio reads every field after the grids as another grid (THETA, ZOFFS, corner
    thicknesses, which stopped the read), and skips large-field element cards (CTRIA3*) unread."""
    lines, out, k = text.splitlines(), [], 0
    while k < len(lines):
        line = lines[k]
        name = line[:8].split(",")[0].strip().upper()
        k += 1
        if name.rstrip("*") not in SHELL_CARDS:
            out.append(line)
            continue
        large, data = name.endswith("*"), _data(line, name.endswith("*"))
        while k < len(lines) and _continues(lines[k]):
            data += _data(lines[k], large)
            k += 1
        out.append(",".join([name.rstrip("*"), *data[:2 + SHELL_CARDS[name.rstrip("*")]]]))
    return "\n".join(out) + "\n"


def pshell_thicknesses(path: Path, text: str) -> dict[str, float]:
    """{property set: T} of the PSHELL cards (PID in field 2, T in field 4; NaN where T is blank)."""
    thickness = {}
    for line in text.splitlines():
        if not line[:8].strip().upper().rstrip("*").startswith("PSHELL"):
            continue
        fields = _fields(line)
        try:
            pid = int(fields[1])
            thickness[property_set(pid)] = _number(fields[3]) if len(fields) > 3 and fields[3] else np.nan
        except (IndexError, ValueError):
            raise MeshError(f"mesh file '{path}': cannot read the PSHELL card '{line.strip()}' "
                            "(PID in field 2, T in field 4)") from None
    return thickness
