"""What a Nastran bulk data file holds beyond what meshio makes of it.

meshio reads GRID and CTRIA3/CQUAD4 cards, keeps the grid and element ids (``points_id``,
``cells_id``) and each element's property id (cell data ``nastran:ref``), and reads a grid's
coordinate system CP (point data ``nastran:ref``) without applying it: a grid given in a local
system would come in at the wrong place.  This module refuses such grids, and reads the thickness
of each PSHELL card (free field, small or large fixed field), so that a body's
``thickness = "mesh"`` takes it for the elements of that property (element set ``property_<PID>``).
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import MeshError

NASTRAN_SUFFIXES = (".bdf", ".nas", ".fem")   # what meshio reads as Nastran
_EXPONENT = re.compile(r"^([+-]?[0-9.]+)([+-][0-9]+)$")   # Nastran's 1.-2 for 1.e-2


def property_set(pid: int) -> str:
    return f"property_{pid}"


def refuse_local_grids(path: Path, m) -> None:
    """Refuse grids whose coordinates are given in a coordinate system other than the basic one."""
    systems = np.asarray(m.point_data.get("nastran:ref", np.zeros(0, int)))
    local = np.flatnonzero(systems != 0)
    if len(local):
        grid = m.points_id[local[0]] if hasattr(m, "points_id") else local[0]
        raise MeshError(f"mesh file '{path}': GRID {grid} is given in coordinate system {systems[local[0]]} "
                        f"({len(local)} grids in local systems), which meshio reads as basic coordinates: "
                        "write the grids in the basic system (CP blank or 0)")


def _number(field: str) -> float:
    field = field.strip().upper().replace("D", "E")
    return float(_EXPONENT.sub(r"\1e\2", field))


def _fields(line: str) -> list[str]:
    """A card line's fields: comma-separated (free field), or 8 characters each (small field), or 8
    then 16 (large field, a name ending in '*')."""
    line = line.rstrip("\n")
    if "," in line:
        return [f.strip() for f in line.split(",")]
    if line[:8].strip().endswith("*"):
        return [line[:8].strip()] + [line[8 + 16 * k:24 + 16 * k].strip() for k in range(4)]
    return [line[8 * k:8 * k + 8].strip() for k in range(10)]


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
