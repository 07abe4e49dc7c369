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
from .nastran_connectors import Connector
from .nastran_systems import Systems
from .trimesh import FileMass

MASS_CARDS = ("CONM2",)


def _inertia(card: Card) -> np.ndarray:
    i11, i21, i22, i31, i32, i33 = (card.number(k) for k in range(8, 14))
    return np.array([[i11, -i21, -i31], [-i21, i22, -i32], [-i31, -i32, i33]])


def point_masses(path: Path, cards: list[Card], systems: Systems, shell_grids: set[int],
                 found: list[Connector]) -> tuple[list[tuple[FileMass, list[int]]], set[int]]:
    """The CONM2 masses, each with the grid ids that carry it (its ``nodes`` are filled in by the
    caller), and the grids that only carry masses (off the shell), of the rigid elements ``found``.
    A CONM2 on a grid no shell element and no RBE3 or RBE2 reaches is refused."""
    by_centre = {}
    for c in found:
        by_centre.setdefault(c.centre, c)
    masses, off_shell, notes = [], set(), []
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
        connector = ""
        if grid in shell_grids:
            grids, carrier = [grid], f"on GRID {grid}"
        elif grid in by_centre:
            rigid = by_centre[grid]
            grids, carrier, connector = rigid.grids, f"through {rigid.name}", rigid.name
            if rigid.otherwise:
                notes.append(f"{rigid.name} ({rigid.card.where}) has {rigid.otherwise}")
            elif rigid.kind == "rigid":
                notes.append(f"{rigid.name} ({rigid.card.where}) ties its grids rigidly, which also stiffens the "
                             "shell there")
        else:
            raise MeshError(f"{name} at {card.where} is on GRID {grid}, which is on no shell element, and no RBE3 or "
                            "RBE2 ties it to shell grids: shellbody carries a mass on shell nodes only")
        off = [g for g in grids if g not in shell_grids]
        if off:
            raise MeshError(f"{name} at {card.where} is carried {carrier} by GRID {off[0]}, which is on no shell "
                            "element")
        if grid not in shell_grids:
            off_shell.add(grid)
        masses.append((FileMass(name, np.zeros(0, int), point, m, inertia, card.where, carrier, connector), grids))
    if notes:
        warnings.warn(f"mesh file '{path}': {'; '.join(sorted(set(notes)))}: shellbody carries each CONM2 by the "
                      "least-squares rigid fit of the translations of the shell grids it reaches, with equal "
                      "weights, as an RBE3 of weight 1 on components 123 does, and adds no stiffness",
                      ShellbodyWarning, stacklevel=4)
    return masses, off_shell
