"""A shell body's thickness per element and its material: from the scene's regions, or from the
mesh file's shell sections and element corners (``"mesh"``, docs/scene-format.md)."""
from __future__ import annotations

import warnings

import numpy as np

from ..errors import ShellbodyWarning
from ..material import Material, MaterialMap
from ..mesh.corner_thickness import continuous_parts
from ..mesh.trimesh import TriMesh
from .table import Table, non_negative, positive

FROM_MESH = "mesh"   # thickness or material = "mesh": what the mesh file's sections give


class _ByRegion:
    """Each element's value (a thickness, a material's index) as regions give it, refusing two for
    one element; ``describe`` names a value in messages."""

    def __init__(self, mesh: TriMesh, default, describe=lambda value: f"a thickness {value:g}"):
        self.mesh, self.values, self.describe = mesh, np.full(mesh.n_elements, default), describe
        self.owner = np.full(mesh.n_elements, "", dtype=object)

    def give(self, elements: np.ndarray, value, region: str, error) -> None:
        if not len(elements):
            raise error("holds no whole element (a node selection gives the elements whose three nodes it holds)")
        twice = elements[(self.owner[elements] != "") & (self.values[elements] != value)]
        if len(twice):
            raise error(f"gives {self.mesh.element_name(twice[0])} {self.describe(value)}, and "
                        f"'{self.owner[twice[0]]}' gives it {self.describe(self.values[twice[0]])}")
        self.values[elements], self.owner[elements] = value, region


def _region_elements(t: Table, region: str, mesh: TriMesh, selections: dict[str, np.ndarray]) -> np.ndarray:
    """The elements of a region: an element set of the mesh, or a node selection or node set (the
    elements whose three nodes it holds)."""
    if region in mesh.element_sets:
        return np.asarray(mesh.element_sets[region])
    if region in selections or region in mesh.node_sets:
        nodes = np.zeros(mesh.n_nodes, bool)
        nodes[selections.get(region, mesh.node_sets.get(region))] = True
        return np.flatnonzero(nodes[mesh.triangles].all(axis=1))
    raise t.error(region, f"names no element set of mesh '{mesh.name}' {sorted(mesh.element_sets)} and no "
                          f"node selection {sorted(selections) + sorted(mesh.node_sets)}")


def thickness_by_region(t: Table, mesh: TriMesh, selections: dict[str, np.ndarray], check=positive,
                        what: str = "a thickness") -> np.ndarray:
    """A thickness (or, with ``check`` and ``what``, another number) per element from a region table
    such as ``[bodies.NAME.thickness]``: ``default`` and one value per region (:func:`_region_elements`)."""
    given = _ByRegion(mesh, t.get("default", float, check=check), lambda value: f"{what} {value:g}")
    for region in t.keys():
        if region != "default":
            value = t.get(region, float, check=check)
            given.give(_region_elements(t, region, mesh, selections), value, region,
                       lambda message: t.error(region, message))
    t.finish()
    return given.values


def nonstructural_mass(t: Table, mesh: TriMesh, selections: dict[str, np.ndarray]) -> float | np.ndarray:
    """``nonstructural_mass``: a mass per area that adds no stiffness, one (default 0), a region table,
    or ``"mesh"``, the file's (Nastran PSHELL NSM, Abaqus ``*Nonstructural Mass``); a file's the scene
    leaves out is warned of."""
    given = t.data.get("nonstructural_mass")
    if given == FROM_MESH:
        t.get("nonstructural_mass", str)
        return _nonstructural_from_sections(t, mesh)
    if mesh.section_nonstructural:
        warnings.warn(f"{t.source}: mesh '{mesh.name}' gives a non-structural mass per area to element sets "
                      f"{sorted(mesh.section_nonstructural)} that '{t.key_path('nonstructural_mass')}' leaves out: "
                      f"nonstructural_mass = \"{FROM_MESH}\" takes it", ShellbodyWarning, stacklevel=4)
    if isinstance(given, dict):
        return thickness_by_region(t.table("nonstructural_mass"), mesh, selections, non_negative,
                                   "a non-structural mass")
    return t.get("nonstructural_mass", float, 0.0, non_negative)


def _nonstructural_from_sections(t: Table, mesh: TriMesh) -> np.ndarray:
    if not mesh.section_nonstructural:
        raise t.error("nonstructural_mass", f"is \"{FROM_MESH}\", but mesh '{mesh.name}' gives none (Nastran "
                                            "PSHELL NSM and Abaqus *Nonstructural Mass do)")
    given = _ByRegion(mesh, 0.0, lambda value: f"a non-structural mass {value:g}")
    for elset, value in mesh.section_nonstructural.items():
        given.give(np.asarray(mesh.element_sets.get(elset, np.zeros(0, int))), value, elset,
                   lambda message: t.error("nonstructural_mass", f"is \"{FROM_MESH}\", but element set '{elset}' "
                                                                 f"{message}"))
    return given.values


def material_by_region(t: Table, mesh: TriMesh, selections: dict[str, np.ndarray],
                       materials: dict[str, Material]) -> Material | MaterialMap:
    """A material per element from ``[bodies.NAME.material]``: ``default`` and one material name per
    region (:func:`_region_elements`); one :class:`Material` where they all name one."""
    def named(key: str) -> int:
        name = t.get(key, str)
        if name not in materials:
            raise t.error(key, f"names an undefined material '{name}' (defined: {sorted(materials)})")
        return list(materials).index(name)
    names = list(materials)
    given = _ByRegion(mesh, named("default"), lambda i: f"material '{names[i]}'")
    for region in t.keys():
        if region != "default":
            given.give(_region_elements(t, region, mesh, selections), named(region), region,
                       lambda message: t.error(region, message))
    t.finish()
    return _mapped(tuple(materials.values()), given.values.astype(int))


def _mapped(materials: tuple[Material, ...], of_element: np.ndarray) -> Material | MaterialMap:
    """The materials the elements use, one :class:`Material` where they use one."""
    used, of = np.unique(of_element, return_inverse=True)
    if len(used) == 1:
        return materials[used[0]]
    return MaterialMap(tuple(materials[i] for i in used), of.ravel())


def thickness_from_sections(t: Table, mesh: TriMesh) -> tuple[np.ndarray, np.ndarray | None]:
    """``thickness = "mesh"``: each element's thickness from the mesh file's shell sections, or the
    mean of its corner thicknesses where the file gives them, which must give every element one;
    and, where it gives corners, the parts over which the thickness is continuous."""
    if not mesh.shell_sections:
        raise t.error("thickness", f"is \"{FROM_MESH}\", but mesh '{mesh.name}' gives no thickness (Abaqus "
                                   "*Shell Section blocks and Nastran PSHELL cards do)")
    given = _ByRegion(mesh, np.nan)
    corners = mesh.corner_thickness
    own = np.isfinite(corners).all(axis=1) if corners is not None else np.zeros(mesh.n_elements, bool)
    for elset, value in mesh.shell_sections.items():
        error = lambda message: t.error("thickness", f"the shell section of element set '{elset}' {message}")
        if elset not in mesh.element_sets:
            raise error(f"names no element set of mesh '{mesh.name}' {sorted(mesh.element_sets)}")
        elements = np.asarray(mesh.element_sets[elset])
        if np.isnan(value):
            if own[elements].all():
                continue   # its elements' corner (nodal) thicknesses give each one
            raise error("gives no one thickness (a composite section, a nodal-thickness one without a thickness at "
                        f"every node of {mesh.element_name(elements[~own[elements]][0])}, or no number on its data "
                        "line): give the thicknesses in a [bodies.NAME.thickness] table")
        if not value > 0:
            raise error(f"has thickness {value:g}, which must be > 0")
        given.give(elements, value, elset, error)
    values = given.values if corners is None else np.where(own, np.mean(corners, axis=1), given.values)
    missing = np.flatnonzero(np.isnan(values))
    if len(missing):
        raise t.error("thickness", f"is \"{FROM_MESH}\", but no shell section of mesh '{mesh.name}' holds "
                                   f"{mesh.element_name(missing[0])} ({len(missing)} elements without one)")
    if corners is None:
        return values, None
    return values, continuous_parts(mesh, np.where(own[:, None], corners, values[:, None]))


def material_from_sections(t: Table, mesh: TriMesh) -> Material | MaterialMap:
    """``material = "mesh"``: each element's material as the mesh file's shell sections give it; one
    :class:`Material` where they give one."""
    if not mesh.section_materials:
        raise t.error("material", f"is \"{FROM_MESH}\", but mesh '{mesh.name}' gives no material (Abaqus *Shell "
                                  "Section material= with *Material, Nastran PSHELL MID1 with MAT1 do)")
    found_ones: dict[tuple[float, float, float], Material] = {}
    given = _ByRegion(mesh, -1, lambda i: f"material {list(found_ones.values())[i].name}")
    for elset, found in mesh.section_materials.items():
        elements = np.asarray(mesh.element_sets.get(elset, np.zeros(0, int)))
        if not len(elements):
            continue   # a section of no element of this mesh (another instance's, an unused property)
        error = lambda message: t.error("material", f"is \"{FROM_MESH}\", but the material{' ' * bool(found.name)}"
                                                    f"{found.name} of element set '{elset}' {message}")
        if found.unusable:
            raise error(found.unusable)
        if not found.E > 0 or not -1 < found.nu < 0.5 or not found.rho >= 0:
            raise error(f"has E = {found.E:g}, nu = {found.nu:g} and rho = {found.rho:g}; shellbody needs E > 0, "
                        "nu in (-1, 0.5) and rho >= 0")
        key = (found.E, found.nu, found.rho)
        found_ones.setdefault(key, Material(E=found.E, nu=found.nu, rho=found.rho, name=found.name))
        given.give(elements, list(found_ones).index(key), elset,
                   lambda message: t.error("material", f"is \"{FROM_MESH}\", but element set '{elset}' {message}"))
    missing = np.flatnonzero(given.values < 0)
    if len(missing):
        raise t.error("material", f"is \"{FROM_MESH}\", but no shell section of mesh '{mesh.name}' gives "
                                  f"{mesh.element_name(missing[0])} a material ({len(missing)} elements without one)")
    return _mapped(tuple(found_ones.values()), given.values)


def warn_of_other_file_materials(t: Table, mesh: TriMesh, material: Material | MaterialMap) -> None:
    """Warn where the mesh file's sections name materials other than the ones the scene gives their elements."""
    scene = np.stack([np.broadcast_to(np.asarray(v, float), (mesh.n_elements,))
                      for v in (material.E, material.nu, material.rho)], axis=1)
    other = sorted({found.name for elset, found in mesh.section_materials.items() if not found.unusable
                    and (scene[mesh.element_sets.get(elset, [])] != (found.E, found.nu, found.rho)).any()})
    if other:
        given = (f"the whole shell '{material.name}' (E = {material.E:g}, nu = {material.nu:g}, rho = "
                 f"{material.rho:g})") if isinstance(material, Material) else f"its elements {material.name}"
        warnings.warn(f"{t.source}: '{t.key_path('material')}' gives {given}, but mesh '{mesh.name}' "
                      f"names {', '.join(other)} for some of its elements: is the scene's material, or its units, "
                      f"the file's? (material = \"{FROM_MESH}\" takes the file's)", ShellbodyWarning, stacklevel=3)
