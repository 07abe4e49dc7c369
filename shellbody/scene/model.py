"""Plain objects a scene file turns into; analyses take these, never raw TOML."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..elements.base import Plane, ShellElement
from ..material import Material, Section
from ..mesh.trimesh import TriMesh
from .expressions import Expression

DOF_NAMES = ("ux", "uy", "uz", "rx", "ry", "rz")


@dataclass
class ShellBody:
    name: str
    mesh: TriMesh
    section: Section
    element: ShellElement
    drilling: float
    shear_stabilization: float
    selections: dict[str, np.ndarray]
    symmetry_planes: list[Plane] = field(default_factory=list)


@dataclass
class Support:
    body: str
    where: str
    nodes: np.ndarray
    dofs: list[int]
    values: list[float]
    symmetry_plane: Plane | None = None


@dataclass
class Load:
    """kind: 'surface' (traction per area), 'pressure' (along the facet normal),
    'gravity' (acceleration, uses the density) or 'point' (force and moment at each node)."""

    body: str
    kind: str
    where: str
    value: list[float] | float | Expression | None = None
    moment: list[float] | None = None
    nodes: np.ndarray | None = None
    elements: np.ndarray | None = None


@dataclass
class Probe:
    """kind: 'displacement' (a DOF or a direction), 'strain_energy' or 'von_mises'."""

    name: str
    body: str
    kind: str
    nodes: np.ndarray | None = None
    direction: np.ndarray | None = None
    rotation: bool = False
    reduce: str = "mean"
    surface: str = "top"


@dataclass
class Scene:
    path: Path
    name: str
    description: str
    units: str
    materials: dict[str, Material]
    bodies: dict[str, ShellBody]
    supports: list[Support]
    loads: list[Load]
    probes: list[Probe]
