"""The materials of a Nastran file's shell properties: each PSHELL's MID1 and its MAT1 card.

MAT1 gives E, G and NU, any two of which fix the third for an isotropic material (MSC Nastran
Quick Reference Guide, MAT1 remarks): G = E / (2 (1 + NU)), NU = E / (2 G) - 1, E = 2 (1 + NU) G.
E or G alone leaves the other 0, and three that do not agree give an anisotropic shear; neither
is the isotropic material shellbody's shell has, so those are marked unusable.  RHO blank is 0.
"""
from __future__ import annotations

from .nastran_cards import Card
from .trimesh import FileMaterial

_AGREE = 1e-4   # relative: E, G and NU that agree this well are one isotropic material


def _mat1(card: Card) -> FileMaterial:
    name = f"MAT1 {card.integer(0)}"
    E, G, nu = (card.number(k) if card.field(k) else None for k in (1, 2, 3))
    rho = card.number(4)
    if E is not None and nu is not None:
        if G is not None and abs(G - E / (2 * (1 + nu))) > _AGREE * abs(G):
            return FileMaterial(name, unusable=f"gives E = {E:g}, G = {G:g} and NU = {nu:g}, which do not agree as "
                                               "an isotropic material's (G = E / (2 (1 + NU)))")
        return FileMaterial(name, E, nu, rho)
    if E is not None and G is not None:
        return FileMaterial(name, E, E / (2 * G) - 1, rho)
    if G is not None and nu is not None:
        return FileMaterial(name, 2 * (1 + nu) * G, nu, rho)
    return FileMaterial(name, unusable="gives only one of E, G and NU, which Nastran completes with zeros")


def section_materials(cards: list[Card]) -> dict[int, FileMaterial]:
    """{PID: the material of its MID1} of the PSHELL cards."""
    mat1 = {c.integer(0): _mat1(c) for c in cards if c.name == "MAT1"}
    kinds = {c.integer(0): c.name for c in cards if c.name.startswith("MAT") and c.name != "MAT1"}
    out = {}
    for card in (c for c in cards if c.name == "PSHELL"):
        mid = card.integer(1)
        if mid in mat1:
            out[card.integer(0)] = mat1[mid]
        elif mid in kinds:
            out[card.integer(0)] = FileMaterial(f"{kinds[mid]} {mid}", unusable="is no isotropic MAT1 material")
        else:
            out[card.integer(0)] = FileMaterial(f"MID1 {mid}" if mid else "no MID1",
                                                unusable="is a material the file does not define")
    return out
