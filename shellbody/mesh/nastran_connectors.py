"""The rigid elements of a Nastran file that tie shell grids to one grid: RBE2 and RBE3, where a
model attaches joints and masses.

RBE2 EID GN CM GM1 GM2 ... [ALPHA]: the dependent grids GMi move rigidly with the independent grid
GN (an RBE2-like, ``rigid`` interface).  RBE3 EID - REFGRID REFC WT1 C1 G1,1 ... WT2 C2 G2,1 ...
[UM ...]: the reference grid moves with the weighted average of the grids Gi,j (an RBE3-like,
``average`` interface; shellbody weighs them equally, on their translations, so other weights,
components or UM grids are noted).  MSC Nastran Quick Reference Guide.
"""
from __future__ import annotations

from dataclasses import dataclass

from .nastran_cards import Card

CONNECTOR_CARDS = ("RBE2", "RBE3")
KEYWORDS = ("UM", "ALPHA", "TREF")   # where an RBE3's or RBE2's list of grids ends


@dataclass(frozen=True)
class Connector:
    """A rigid element: its card, the grid it ties the others to, those grids, its interface kind,
    and what shellbody does otherwise than it ('' for nothing)."""

    card: Card
    centre: int
    grids: list[int]
    kind: str
    otherwise: str

    @property
    def name(self) -> str:
        return f"{self.card.name} {self.card.integer(0)}"


def _is_real(field: str) -> bool:
    return any(ch in field for ch in ".eEdD") and field.upper() not in KEYWORDS


def _rbe3(card: Card) -> Connector:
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
    return Connector(card, card.integer(2), grids, "average", ", ".join(other))


def _rbe2(card: Card) -> Connector:
    grids = []
    for k in range(3, len(card.data)):
        if card.data[k].upper() in KEYWORDS or _is_real(card.data[k]):
            break
        if card.data[k]:
            grids.append(card.integer(k))
    return Connector(card, card.integer(1), grids, "rigid", "")


def connectors(cards: list[Card]) -> list[Connector]:
    """The RBE2 and RBE3 cards of a file, in its order."""
    return [(_rbe2 if c.name == "RBE2" else _rbe3)(c) for c in cards if c.name in CONNECTOR_CARDS]
