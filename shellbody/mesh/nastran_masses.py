"""The point masses of a Nastran file: CONM2 cards on shell grids, or on a grid that an RBE3 (or
an RBE2) ties to shell grids, the usual way a model hangs equipment on a panel.

CONM2 EID G CID M X1 X2 X3 / I11 I21 I22 I31 I32 I33 (MSC Nastran Quick Reference Guide): mass M at
the offset X from grid G in the local Cartesian system of CID at G (its axes, or its r, theta, z
or r, theta, phi directions there), or, with CID = -1, at X in the basic system; its inertia about
its centre of mass is [[I11, -I21, -I31], [-I21, I22, -I32], [-I31, -I32, I33]] in the same axes
(Nastran supplies the minus signs).  shellbody carries a point mass on shell nodes by their
least-squares rigid fit (:mod:`shellbody.point_masses`), which is what an RBE3 of equal weights on
the translations does; an RBE3 of other weights or components, and an RBE2 (which also stiffens
what it ties), are carried so too, and said in a warning.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..errors import MeshError, ShellbodyWarning
from .nastran_cards import Card
from .nastran_systems import Systems
from .trimesh import FileMass

MASS_CARDS = ("CONM2",)
KEYWORDS = ("UM", "ALPHA", "TREF")   # where an RBE3's or RBE2's list of grids ends


def _is_real(field: str) -> bool:
    return any(ch in field for ch in ".eEdD") and not field.upper() in KEYWORDS


def _rbe3(card: Card) -> tuple[int, list[int], str]:
    """(REFGRID, its independent grids, what shellbody does otherwise than the RBE3) of RBE3 EID -
    REFGRID REFC WT1 C1 G1,1 ... WT2 C2 G2,1 ... [UM ...]."""
    grids, weights, components, k = [], [], [], 4
    while k < len(card.data) and card.data[k].upper() not in KEYWORDS:
        if not card.data[k]:
            k += 1
        elif _is_real(card.data[k]):
            weights.append(card.number(k))
            components.append(card.field(k + 1))
            k += 2
        else:
            grids.append(card.integer(k))
            k += 1
    other = []
    if len(set(weights)) > 1:
        other.append(f"weights {sorted(set(weights))}")
    if any(c.strip() != "123" for c in components):
        other.append(f"components {sorted(set(components))}")
    if k < len(card.data) and card.data[k].upper() == "UM":
        other.append("UM grids")
    return card.integer(2), grids, ", ".join(other)


def _rbe2(card: Card) -> tuple[int, list[int]]:
    """(GN, its dependent grids) of RBE2 EID GN CM GM1 GM2 ... [ALPHA]."""
    grids = []
    for k in range(3, len(card.data)):
        if card.data[k].upper() in KEYWORDS or _is_real(card.data[k]):
            break
        if card.data[k]:
            grids.append(card.integer(k))
    return card.integer(1), grids


def _inertia(card: Card) -> np.ndarray:
    i11, i21, i22, i31, i32, i33 = (card.number(k) for k in range(8, 14))
    return np.array([[i11, -i21, -i31], [-i21, i22, -i32], [-i31, -i32, i33]])


def point_masses(path: Path, cards: list[Card], systems: Systems,
                 shell_grids: set[int]) -> tuple[list[tuple[FileMass, list[int]]], set[int], list[Card]]:
    """The CONM2 masses, each with the grid ids that carry it (its ``nodes`` are filled in by the
    caller); the grids that only carry masses (off the shell); and the rigid elements read as
    carriers.  A CONM2 on a grid no shell element and no RBE3 or RBE2 reaches is refused."""
    rbe3 = {(r := _rbe3(c))[0]: (c, r[1], r[2]) for c in cards if c.name == "RBE3"}
    rbe2 = {(r := _rbe2(c))[0]: (c, r[1]) for c in cards if c.name == "RBE2"}
    masses, off_shell, carriers, notes = [], set(), [], []
    for card in (c for c in cards if c.name in MASS_CARDS):
        eid, grid, cid, m = card.integer(0), card.integer(1), card.integer(2), card.number(3)
        name = f"CONM2 {eid}"
        at = systems.grid(grid, f"{name} ({card.where})")
        offset = np.array([card.number(k) for k in (4, 5, 6)])
        axes = np.eye(3) if cid in (0, -1) else systems.system(cid, f"{name} ({card.where})").local_axes(at)
        point = offset if cid == -1 else at + axes @ offset
        inertia = axes @ _inertia(card) @ axes.T
        if m < 0 or (m == 0 and not inertia.any()):
            raise MeshError(f"{name} at {card.where} has mass {m:g}: it must be > 0 (or 0 with an inertia)")
        if grid in shell_grids:
            grids, carrier = [grid], f"on GRID {grid}"
        elif grid in rbe3:
            rigid, grids, other = rbe3[grid]
            carrier = f"through RBE3 {rigid.integer(0)}"
            if other:
                notes.append(f"RBE3 {rigid.integer(0)} ({rigid.where}) has {other}")
        elif grid in rbe2:
            rigid, grids = rbe2[grid]
            carrier = f"through RBE2 {rigid.integer(0)}"
            notes.append(f"RBE2 {rigid.integer(0)} ({rigid.where}) ties its grids rigidly, which also stiffens "
                         "the shell there")
        else:
            raise MeshError(f"{name} at {card.where} is on GRID {grid}, which is on no shell element, and no RBE3 or "
                            "RBE2 ties it to shell grids: shellbody carries a mass on shell nodes only")
        off = [g for g in grids if g not in shell_grids]
        if off:
            raise MeshError(f"{name} at {card.where} is carried {carrier} by GRID {off[0]}, which is on no shell "
                            "element")
        if grid not in shell_grids:
            off_shell.add(grid)
            carriers.append(rigid)
        masses.append((FileMass(name, np.zeros(0, int), point, m, inertia, card.where, carrier), grids))
    if notes:
        warnings.warn(f"mesh file '{path}': {'; '.join(sorted(set(notes)))}: shellbody carries each CONM2 by the "
                      "least-squares rigid fit of the translations of the shell grids it reaches, with equal "
                      "weights, as an RBE3 of weight 1 on components 123 does, and adds no stiffness",
                      ShellbodyWarning, stacklevel=4)
    return masses, off_shell, carriers
