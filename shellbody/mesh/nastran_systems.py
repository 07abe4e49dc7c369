"""Nastran coordinate systems, and the grids given in them placed in the basic system.

A GRID's X1, X2, X3 are given in its system CP (blank: the GRDSET card's, else the basic one):
rectangular (x, y, z), cylindrical (R, theta, z) or spherical (R, theta, phi), angles in degrees
(MSC Nastran Quick Reference Guide, CORD1R/C/S and CORD2R/C/S).  A system is an origin A and axes
from two more points: z along A -> B, x in the plane of A, B and C, y = z x x.  CORD2 cards give A,
B and C in a reference system RID; CORD1 cards give them as three grids, which may themselves be
given in other systems.  meshio reads CP and applies nothing, so this module does.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MeshError
from .nastran_cards import Card

SYSTEM_CARDS = ("CORD1R", "CORD1C", "CORD1S", "CORD2R", "CORD2C", "CORD2S")


@dataclass(frozen=True)
class System:
    kind: str              # 'R', 'C' or 'S'
    origin: np.ndarray     # (3,) in the basic system
    axes: np.ndarray       # (3, 3), the columns the unit x, y, z axes in the basic system

    def to_basic(self, x: np.ndarray) -> np.ndarray:
        """(n, 3) basic coordinates of the points whose coordinates in this system are ``x``."""
        x = np.atleast_2d(np.asarray(x, float))
        if self.kind == "C":
            r, theta = x[:, 0], np.radians(x[:, 1])
            x = np.column_stack([r * np.cos(theta), r * np.sin(theta), x[:, 2]])
        elif self.kind == "S":
            r, theta, phi = x[:, 0], np.radians(x[:, 1]), np.radians(x[:, 2])
            x = np.column_stack([r * np.sin(theta) * np.cos(phi), r * np.sin(theta) * np.sin(phi),
                                 r * np.cos(theta)])
        return self.origin + x @ self.axes.T

    def local_axes(self, point: np.ndarray) -> np.ndarray:
        """(3, 3) the columns the unit directions of this system's coordinates at ``point`` (basic):
        its axes, or (r, theta, z), or (r, theta, phi) there, as Nastran takes a displacement system
        (and a CONM2's offsets) at a grid."""
        if self.kind == "R":
            return self.axes
        d = self.axes.T @ (np.asarray(point, float) - self.origin)
        phi = np.arctan2(d[1], d[0])
        c, s = np.cos(phi), np.sin(phi)
        if self.kind == "C":
            local = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        else:
            theta = np.arctan2(np.hypot(d[0], d[1]), d[2])
            ct, st = np.cos(theta), np.sin(theta)
            local = np.array([[st * c, ct * c, -s], [st * s, ct * s, c], [ct, -st, 0.0]])
        return self.axes @ local


BASIC = System("R", np.zeros(3), np.eye(3))


def _through(kind: str, a: np.ndarray, b: np.ndarray, c: np.ndarray, card: Card, cid: int) -> System:
    """The system of origin a, z axis towards b and x axis in the plane of a, b and c."""
    z, in_plane = b - a, c - a
    y = np.cross(z, in_plane)
    scale = max(np.linalg.norm(z), np.linalg.norm(in_plane), 1.0)
    if np.linalg.norm(z) <= 1e-12 * scale or np.linalg.norm(y) <= 1e-12 * np.linalg.norm(z) * scale:
        raise MeshError(f"{card.name} card at {card.where}: coordinate system {cid}'s points A, B and C lie on one "
                        "line (or two coincide), so they give no axes")
    z, y = z / np.linalg.norm(z), y / np.linalg.norm(y)
    return System(kind, a, np.column_stack([np.cross(y, z), y, z]))


class Systems:
    """The systems and grids of a file, each placed in the basic system when first asked for."""

    def __init__(self, path: Path, cards: list[Card], grids: dict[int, tuple[int, np.ndarray]]):
        self.path, self.grids = path, grids
        self.defined: dict[int, tuple[Card, int]] = {}   # cid -> (its card, its place on the card)
        for card in cards:
            if card.name not in SYSTEM_CARDS:
                continue
            for place in range(2 if card.name.startswith("CORD1") else 1):   # a CORD1 card may define two
                cid = card.integer(4 * place)
                if place and not cid:
                    continue
                if cid <= 0:
                    raise MeshError(f"{card.name} card at {card.where}: coordinate system id {cid} must be positive")
                if cid in self.defined:
                    raise MeshError(f"{card.name} card at {card.where}: coordinate system {cid} is also defined at "
                                    f"{self.defined[cid][0].where}")
                self.defined[cid] = (card, place)
        self.systems: dict[int, System] = {0: BASIC}
        self.placed: dict[int, np.ndarray] = {}
        self.asking: list[str] = []   # what is being placed, to find a system defined through itself

    def system(self, cid: int, needed_by: str) -> System:
        if cid in self.systems:
            return self.systems[cid]
        if cid not in self.defined:
            raise MeshError(f"mesh file '{self.path}': {needed_by} is given in coordinate system {cid}, which no "
                            "CORD1R/C/S or CORD2R/C/S card of the file defines")
        if f"system {cid}" in self.asking:
            raise MeshError(f"mesh file '{self.path}': coordinate system {cid} is defined through itself ("
                            + " -> ".join(self.asking[self.asking.index(f'system {cid}'):] + [f"system {cid}"]) + ")")
        self.asking.append(f"system {cid}")
        card, place = self.defined[cid]
        kind = card.name[-1]
        if card.name.startswith("CORD2"):
            reference = self.system(card.integer(1), f"coordinate system {cid} ({card.name} at {card.where})")
            a, b, c = reference.to_basic([[card.number(k + 2 + 3 * p) for k in range(3)] for p in range(3)])
        else:
            a, b, c = (self.grid(card.integer(4 * place + 1 + p), f"coordinate system {cid} ({card.name} at "
                                 f"{card.where})") for p in range(3))
        self.systems[cid] = _through(kind, a, b, c, card, cid)
        self.asking.pop()
        return self.systems[cid]

    def grid(self, gid: int, needed_by: str) -> np.ndarray:
        if gid not in self.placed:
            if gid not in self.grids:
                raise MeshError(f"mesh file '{self.path}': {needed_by} is defined through GRID {gid}, which the file "
                                "does not have")
            cp, x = self.grids[gid]
            self.asking.append(f"GRID {gid}")
            self.placed[gid] = self.system(cp, f"GRID {gid}").to_basic(x)[0]
            self.asking.pop()
        return self.placed[gid]


def coordinate_systems(path: Path, cards: list[Card], ids: np.ndarray, systems: np.ndarray,
                       local: np.ndarray) -> Systems:
    """The coordinate systems that ``cards`` define, and the grids ``ids`` given at ``local`` in the
    systems ``systems`` (0: basic)."""
    return Systems(path, cards, {int(g): (int(cp), x) for g, cp, x in zip(ids, systems, local)})


def basic_coordinates(found: Systems, ids: np.ndarray, systems: np.ndarray, local: np.ndarray) -> np.ndarray:
    """(n, 3) basic coordinates of the grids ``ids`` given at ``local`` in the systems ``systems``."""
    out = np.array(local, dtype=float)
    for cp in np.unique(systems):
        if cp == 0:
            continue
        rows = np.flatnonzero(systems == cp)
        out[rows] = found.system(int(cp), f"GRID {ids[rows[0]]}").to_basic(local[rows])
    return out
