"""The materials of an Abaqus input's shell sections: ``*Shell Section, material=NAME`` and the
``*Material, name=NAME`` block with its ``*Elastic`` (E, nu) and ``*Density`` (rho) lines.

An elastic material other than isotropic, or one given at several temperatures (several data
lines), is no one isotropic material: it is marked unusable.  Material names ignore case.
"""
from __future__ import annotations

from pathlib import Path

from ..errors import MeshError
from .trimesh import FileMaterial

# the material options that may follow *Material in its block (Abaqus Keywords Reference)
OPTIONS = ("elastic", "density", "plastic", "expansion", "damping", "conductivity", "specific heat", "hyperelastic",
           "viscoelastic", "depvar", "user material", "creep", "latent heat", "hyperfoam", "mullins effect")


def _numbers(path: Path, block, what: str) -> list[float]:
    try:
        return [float(v) for v in block.data[0].rstrip(",").split(",") if v.strip()]
    except (IndexError, ValueError):
        raise MeshError(f"mesh file '{path}': the {what} line of '{block.line}' is not numbers") from None


def _material(path: Path, name: str, elastic, density) -> FileMaterial:
    if elastic is None:
        return FileMaterial(name, unusable="has no *Elastic block")
    kind = elastic.options.get("type", "isotropic").lower()
    if kind != "isotropic":
        return FileMaterial(name, unusable=f"is elastic of type {kind}, not isotropic")
    if len(elastic.data) != 1 or (density is not None and len(density.data) != 1):
        return FileMaterial(name, unusable="is given at several temperatures (several data lines)")
    E, nu, *_ = _numbers(path, elastic, "*Elastic") + [0.0]
    return FileMaterial(name, E, nu, _numbers(path, density, "*Density")[0] if density is not None else 0.0)


def materials(path: Path, blocks: list) -> dict[str, FileMaterial]:
    """{name in lower case: material} of the ``*Material`` blocks among the keyword ``blocks``."""
    found, current = {}, None
    for block in blocks + [None]:
        if current is not None and (block is None or block.keyword not in OPTIONS):
            name, parts = current
            found[name.lower()] = _material(path, name, parts.get("elastic"), parts.get("density"))
            current = None
        if block is None:
            break
        if block.keyword == "material":
            current = (block.options.get("name", "?"), {})
        elif current is not None:
            current[1].setdefault(block.keyword, block)
    return found


def section_materials(blocks: list, known: dict[str, FileMaterial]) -> dict[str, FileMaterial]:
    """{element set: the material of its ``*Shell Section``}."""
    out = {}
    for block in (b for b in blocks if b.keyword == "shell section"):
        name = block.options.get("material", "")
        out[block.options.get("elset", "?")] = known.get(name.lower(), FileMaterial(
            name, unusable="is a material the file does not define" if name else
            "is not given: its *Shell Section has no material="))
    return out
