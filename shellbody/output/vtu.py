"""VTU files for ParaView (through meshio): deformed shells with stress fields, mode shapes."""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ..analysis.stress import SURFACES, SurfaceStress, recover_stress
from ..material import MaterialMap, Section
from ..mesh.trimesh import TriMesh
from ..reduction.reduced_body import ReducedBody

LOG = logging.getLogger(__name__)


def _write(path: Path, mesh: TriMesh, point_data: dict, cell_data: dict | None = None) -> Path:
    import meshio

    path.parent.mkdir(parents=True, exist_ok=True)
    cells = [("triangle", mesh.triangles.astype(np.int32))]
    meshio.Mesh(mesh.nodes, cells, point_data=point_data,
                cell_data={k: [v] for k, v in (cell_data or {}).items()}).write(path)
    return path


def _section_cells(section: Section, n_elements: int) -> dict[str, np.ndarray]:
    """Each element's thickness, and in a shell of several materials its material (an index into
    the body's materials, in the order the scene or file gives them) and Young's modulus."""
    cells = {"thickness": np.asarray(section.element_thickness(n_elements))}
    if isinstance(section.material, MaterialMap):
        cells.update(material=section.material.of_element, youngs_modulus=section.material.E)
    return cells


def write_static(path: Path, mesh: TriMesh, u: np.ndarray, stress: SurfaceStress, section: Section) -> Path:
    """Displacement, rotation and von Mises stress (nodal means and element centroids), and each
    element's section (:func:`_section_cells`)."""
    LOG.info("writing %s", path)
    nodal = u.reshape(-1, 6)
    point = {"displacement": nodal[:, :3], "rotation": nodal[:, 3:]}
    cell = _section_cells(section, mesh.n_elements)
    for s in SURFACES:
        point[f"von_mises_{s}"] = stress.nodal(s, mesh.triangles, mesh.n_nodes)
        cell[f"von_mises_{s}"] = stress.element(s)
    return _write(path, mesh, point, cell)


def write_modes(path: Path, mesh: TriMesh, shapes: np.ndarray, frequencies: np.ndarray, section: Section) -> Path:
    """One point array of translations per mode, named with its frequency, and each element's section."""
    LOG.info("writing %s", path)
    point = {}
    for k, f in enumerate(frequencies):
        point[f"mode_{k + 1:02d}_{f:.6g}Hz"] = shapes[:, k].reshape(-1, 6)[:, :3]
    return _write(path, mesh, point, _section_cells(section, mesh.n_elements))


def write_deformed(path: Path, mesh: TriMesh, positions: np.ndarray, elastic: np.ndarray,
                   von_mises: dict[str, np.ndarray], section: Section) -> Path:
    """A snapshot of a moving shell: current node positions, elastic displacement, von Mises fields,
    each element's section."""
    deformed = TriMesh(positions, mesh.triangles)
    point = {"elastic_displacement": elastic}
    point.update({f"von_mises_{k}": v for k, v in von_mises.items()})
    return _write(path, deformed, point, _section_cells(section, mesh.n_elements))


def write_collection(path: Path, files: list[tuple[float, Path]]) -> Path:
    """A ParaView collection (.pvd) of snapshot files with the times of their states, so that ParaView
    plays them at those times (a VTU written through meshio carries no time)."""
    import xml.etree.ElementTree as ET

    root = ET.Element("VTKFile", type="Collection", version="0.1")
    collection = ET.SubElement(root, "Collection")
    for t, file in files:
        ET.SubElement(collection, "DataSet", timestep=f"{t:.12g}", part="0", file=Path(file).name)
    ET.ElementTree(root).write(path, xml_declaration=True, encoding="utf-8")
    return path


def write_body_snapshot(path: Path, body: ReducedBody, R: np.ndarray, A: np.ndarray, q: np.ndarray,
                        loads: np.ndarray) -> Path:
    """The deformed shell of a reduced body with its floating frame at (R, A), modal coordinates q and
    interface loads (body axes): node positions R + A (X - origin + u), the elastic displacement in
    global axes, nodal von Mises, with u = Phi q + residual loads (:mod:`shellbody.analysis.modal_probes`)."""
    u = body.nodal_displacement(q) + body.residual @ loads
    ut = u.reshape(-1, 6)[:, :3]
    positions = R + (body.mesh.nodes - body.origin + ut) @ A.T
    stress = recover_stress(body.operators(), u)
    vm = {k: stress.nodal(k, body.mesh.triangles, body.mesh.n_nodes) for k in SURFACES}
    return write_deformed(path, body.mesh, positions, ut @ A.T, vm, body.section)
