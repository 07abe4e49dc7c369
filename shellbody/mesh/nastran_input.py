"""meshio's mesh of a Nastran bulk data file, made from its cards as Nastran reads them.

meshio's own Nastran reader keeps the grid and element ids (``points_id``, ``cells_id``) and each
element's property id (cell data ``nastran:ref``), but reads a grid's coordinate system CP and
applies nothing, reads every field after an element's grids as another grid, skips large-field
element cards, lower-case cards and INCLUDE files, and stops without ``BEGIN BULK``.  So the
cards are read here (:mod:`.nastran_cards`), the grids placed in the basic system
(:mod:`.nastran_systems`), and the mesh made as meshio's reader makes it, with the same ids.
Each property id is an element set ``property_<PID>``, and each PSHELL card's T its thickness,
for a body's ``thickness = "mesh"``; an element's corner thicknesses (T1 to T4), where its card
gives them, override its property's; each property's MID1 is its material
(:mod:`.nastran_materials`), for ``material = "mesh"``; CONM2 cards are point masses
(:mod:`.nastran_masses`), for ``masses = "mesh"``.
"""
from __future__ import annotations

import logging
import warnings
from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import MeshError, ShellbodyWarning
from .nastran_cards import Card, bulk_cards
from .nastran_connectors import CONNECTOR_CARDS, Connector, connectors
from .nastran_masses import MASS_CARDS, point_masses
from .nastran_materials import section_materials
from .nastran_systems import SYSTEM_CARDS, Systems, basic_coordinates, coordinate_systems
from .trimesh import FileConnector, FileMass, FileMaterial

LOG = logging.getLogger(__name__)
NASTRAN_SUFFIXES = (".bdf", ".nas", ".fem")   # what meshio reads as Nastran
SHELL_CARDS = {"CTRIA3": 3, "CTRIAR": 3, "CQUAD4": 4, "CQUADR": 4}   # the elements read, and their grids
# surface and volume elements that are no linear shells: refused, not dropped
NOT_SHELLS = ("CTRIA6", "CTRIAX", "CTRIAX6", "CTRAX3", "CTRAX6", "CQUAD8", "CQUAD", "CQUADX", "CQUADX4",
              "CQUADX8", "CQUAD9", "CSHEAR", "CTETRA", "CPENTA", "CHEXA", "CPYRAM", "CPYRA")
COMPOSITES = ("PCOMP", "PCOMPG")   # laminate properties: no one thickness
READ_CARDS = ("GRID", "GRDSET", "PSHELL", "MAT1", *COMPOSITES, *SYSTEM_CARDS, *SHELL_CARDS, *MASS_CARDS,
              *CONNECTOR_CARDS)
RIGID = ("RBE", "RBAR", "RROD", "RTRPLT", "RJOINT", "RSPLINE")   # rigid elements, which tie grids


@dataclass(frozen=True)
class NastranInput:
    mesh: object                       # meshio's Mesh of the shell elements
    shell_sections: dict[str, float]   # element set -> PSHELL T (NaN: none)
    corner_thicknesses: dict[int, list[float]]   # element id -> its corner thicknesses, where its card gives them
    section_materials: dict[str, FileMaterial]   # element set -> its PSHELL's MID1
    point_masses: list[FileMass]                 # the CONM2 masses, their nodes indices of the mesh's points
    section_nonstructural: dict[str, float]      # element set -> its PSHELL's NSM (where not 0)
    connectors: dict[str, FileConnector]         # the RBE2 and RBE3 elements, as interfaces


def property_set(pid: int) -> str:
    return f"property_{pid}"


def _grids(path: Path, cards: list[Card]) -> tuple[np.ndarray, np.ndarray, Systems]:
    """(ids, (n, 3) basic coordinates) of the GRID cards, and the file's coordinate systems."""
    grids = [c for c in cards if c.name == "GRID"]
    settings = [c for c in cards if c.name == "GRDSET"]
    default_cp = settings[-1].integer(1) if settings else 0
    ids = np.array([c.integer(0) for c in grids], dtype=np.int64)
    _refuse_repeated(ids, grids, "GRID")
    systems = np.array([c.integer(1, default_cp) for c in grids], dtype=np.int64)
    local = np.array([[c.number(k) for k in (2, 3, 4)] for c in grids]).reshape(-1, 3)
    found = coordinate_systems(path, cards, ids, systems, local)
    return ids, basic_coordinates(found, ids, systems, local), found


def _refuse_repeated(ids: np.ndarray, cards: list[Card], what: str) -> None:
    unique, counts = np.unique(ids, return_counts=True)
    if (counts > 1).any():
        twice = unique[counts > 1][0]
        places = [c.where for c, i in zip(cards, ids) if i == twice]
        raise MeshError(f"{what} {twice} is defined twice, at {places[0]} and at {places[1]} "
                        f"({int((counts > 1).sum())} ids defined more than once)")


def _element_grids(card: Card) -> list[int]:
    return [card.integer(k) for k in range(2, 2 + SHELL_CARDS[card.name])]


def _pid(card: Card) -> int:
    return card.integer(1, card.integer(0))   # a blank property id is the element's id


def _refuse_offset(card: Card) -> None:
    n = SHELL_CARDS[card.name]
    if card.number(n + 3):
        raise MeshError(f"{card.name} element {card.integer(0)} at {card.where} has the offset ZOFFS = "
                        f"{card.field(n + 3)} of its reference plane, which shellbody does not model: write the "
                        "element without it")


def _cells(shells: list[Card], grid_ids: np.ndarray) -> tuple[list, list[np.ndarray], list[np.ndarray]]:
    """meshio's cell blocks of the shell cards (a block to each run of one cell type, as its reader
    makes them) as indices of the grids ``grid_ids``, and each block's element and property ids."""
    index = {g: i for i, g in enumerate(grid_ids.tolist())}
    runs: list[tuple[str, list, list, list]] = []   # (cell type, rows, element ids, property ids)
    for card in shells:
        n = SHELL_CARDS[card.name]
        eid, grids = card.integer(0), _element_grids(card)
        missing = [g for g in grids if g not in index]
        if missing:
            raise MeshError(f"{card.name} element {eid} at {card.where} uses GRID {missing[0]}, which the file does "
                            "not have")
        _refuse_offset(card)
        kind = "triangle" if n == 3 else "quad"
        if not runs or runs[-1][0] != kind:
            runs.append((kind, [], [], []))
        runs[-1][1].append([index[g] for g in grids])
        runs[-1][2].append(eid)
        runs[-1][3].append(card.integer(1, eid))   # a blank property id is the element's id
    cells = [(kind, np.array(rows, dtype=np.int64)) for kind, rows, _, _ in runs]
    eids = [np.array(e, dtype=np.int64) for _, _, e, _ in runs]
    pids = [np.array(p, dtype=np.int64) for _, _, _, p in runs]
    return cells, eids, pids


def _corner_thicknesses(card: Card, thickness: dict[int, float]) -> list[float] | None:
    """The shell card's corner thicknesses T1.. (TFLAG 1: fractions of its property's T; a blank
    one is T), or None where it gives none; each must be > 0."""
    n = SHELL_CARDS[card.name]
    if len(card.data) <= 10 or not any(card.data[10:10 + n]):
        return None
    t = thickness.get(_pid(card), np.nan)
    fraction = card.integer(9) == 1   # TFLAG: the second line's field 3, then T1.. in fields 4..
    corners = [card.number(k) * (t if fraction else 1.0) if card.field(k) else t for k in range(10, 10 + n)]
    if not all(c > 0 for c in corners):
        raise MeshError(f"{card.name} element {card.integer(0)} at {card.where} has corner thicknesses {corners} "
                        f"(TFLAG {card.integer(9)}, its PSHELL's T {t:g}): each must be > 0")
    return corners


def _thicknesses(path: Path, cards: list[Card]) -> dict[int, float]:
    """{PID: T} of the PSHELL cards (T in field 4; NaN where it is blank) and of the composite
    PCOMP and PCOMPG ones (NaN: no one thickness); what a PSHELL makes Nastran model otherwise than
    shellbody does is warned of (:func:`_pshell_differences`)."""
    pshells = [c for c in cards if c.name == "PSHELL"]
    _refuse_repeated(np.array([c.integer(0) for c in pshells], dtype=int), pshells, "PSHELL")
    differences = [f"PSHELL {c.integer(0)} ({c.where}) {', '.join(d)}" for c in pshells if (d := _pshell_differences(c))]
    if differences:
        warnings.warn(f"mesh file '{path}': {'; '.join(differences)}; shellbody's shell has its thickness's bending "
                      "stiffness (12I/T^3 = 1) and shear correction 5/6",
                      ShellbodyWarning, stacklevel=3)
    composites = {c.integer(0): np.nan for c in cards if c.name in COMPOSITES}
    return composites | {c.integer(0): c.number(2, np.nan) for c in pshells}


def _pshell_differences(card: Card) -> list[str]:
    """What the PSHELL card (PID MID1 T MID2 12I/T^3 MID3 TS/T NSM / Z1 Z2 MID4) has Nastran model
    otherwise than a homogeneous Reissner-Mindlin shell of thickness T (its NSM is read,
    ``NastranInput.section_nonstructural``)."""
    out = []
    if not card.field(3):
        out.append("has no MID2, which makes it a membrane in Nastran")
    elif card.integer(3) != card.integer(1):
        out.append(f"takes its bending from MID2 = {card.integer(3)}, not from MID1 = {card.integer(1)}")
    if card.number(4, 1.0) != 1.0:
        out.append(f"scales its bending stiffness by 12I/T^3 = {card.number(4):g}")
    if abs(card.number(6, 5 / 6) - 5 / 6) > 1e-6:
        out.append(f"has the shear ratio TS/T = {card.number(6):g}")
    if card.field(10):
        out.append("couples membrane and bending through MID4")
    return out


def _report_unread(path: Path, unread: Counter) -> None:
    """Warn of the cards not read that carry stiffness or mass (other elements, springs,
    concentrated masses, rigid elements); log the rest (loads, constraints, other materials, ...)."""
    listed = lambda names: ", ".join(f"{name} x{unread[name]}" for name in sorted(names))
    structural = [n for n in unread if (n.startswith("C") and not n.startswith("CORD")) or n.startswith(RIGID)]
    if structural:
        warnings.warn(f"mesh file '{path}': {listed(structural)} carry stiffness or mass that the shell's mesh leaves "
                      "out (it reads the shell elements CTRIA3, CQUAD4, CTRIAR and CQUADR): model them in the scene "
                      "(rigid bodies, joints, point masses, loads) or leave them out of the file", ShellbodyWarning,
                      stacklevel=2)
    rest = [n for n in unread if n not in structural]
    if rest:
        LOG.info("%s: cards not read (a mesh takes grids, shell elements, PSHELL thicknesses, MAT1 materials "
                 "and coordinate systems): %s", path, listed(rest))


def _file_connector(found: Connector, systems: Systems, index: dict[int, int], on_shells: set[int]) -> FileConnector:
    """A rigid element as an interface: its shell grids (indices of the mesh's points) and its own
    grid's point; unusable where it reaches a grid on no shell element."""
    off = [g for g in found.grids if g not in on_shells]
    unusable = f"reaches GRID {off[0]}, which is on no shell element" if off else \
        "reaches no grid" if not found.grids else ""
    nodes = np.array([index[g] for g in found.grids if g in on_shells], dtype=np.int64)
    return FileConnector(found.name, nodes, systems.grid(found.centre, f"{found.name} ({found.card.where})"),
                         found.kind, found.card.where, found.otherwise, unusable)


def meshio_mesh(path: Path, text: str) -> NastranInput:
    """meshio's mesh of the Nastran file ``path`` whose text is ``text``, made from its cards as
    Nastran reads them, and what the file gives beyond it (module docstring)."""
    import meshio

    cards = bulk_cards(path, text)
    other = next((c for c in cards if c.name in NOT_SHELLS), None)
    if other is not None:
        raise MeshError(f"{other.name} element {other.field(0)} at {other.where} is no linear "
                        f"shell element ({', '.join(SHELL_CARDS)}), which shellbody cannot use: leave it out of "
                        "the shell's mesh")
    grid_ids, points, systems = _grids(path, cards)
    shells = [c for c in cards if c.name in SHELL_CARDS]
    names = Counter(c.name for c in cards)
    masses, found, on_shells = [], [], set()
    if any(names[m] for m in MASS_CARDS + CONNECTOR_CARDS):   # the shell grids cost a pass over every element
        on_shells = {g for c in shells for g in _element_grids(c)}
        found = connectors(cards)
        masses, off_shell = point_masses(path, cards, systems, on_shells, found)
        off_shell |= {c.centre for c in found if c.centre not in on_shells}
        kept = ~np.isin(grid_ids, list(off_shell))   # a mass's or a rigid element's own grid is no shell node
        grid_ids, points = grid_ids[kept], points[kept]
    cells, eids, pids = _cells(shells, grid_ids)
    _refuse_repeated(np.concatenate(eids) if eids else np.zeros(0, np.int64), shells, "element")
    thickness = _thicknesses(path, cards)
    corners = {c.integer(0): values for c in shells if (values := _corner_thicknesses(c, thickness)) is not None}
    _report_unread(path, Counter({name: n for name, n in names.items() if name not in READ_CARDS}))
    mesh = meshio.Mesh(points, cells, cell_data={"nastran:ref": pids} if cells else None)
    mesh.points_id, mesh.cells_id = grid_ids, eids   # as meshio's Nastran reader keeps them
    sections = {property_set(pid): t for pid, t in thickness.items()}
    materials = {property_set(pid): m for pid, m in section_materials(cards).items()}
    index = {g: i for i, g in enumerate(grid_ids.tolist())}
    carried = [replace(mass, nodes=np.array([index[g] for g in grids], dtype=np.int64)) for mass, grids in masses]
    nonstructural = {property_set(c.integer(0)): c.number(7) for c in cards if c.name == "PSHELL" and c.number(7)}
    ties = {c.name: _file_connector(c, systems, index, on_shells) for c in found}
    return NastranInput(mesh, sections, corners, materials, carried, nonstructural, ties)
