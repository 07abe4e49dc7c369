"""Mesh import through meshio (Gmsh .msh, VTU, Abaqus .inp and the rest)."""
from __future__ import annotations

import io
import logging
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import MeshError, ShellbodyWarning
from .abaqus_input import flat_input
from .corner_thickness import split_corners
from .gmsh_input import check_binary, checked_labels
from .labels import file_labels, file_text
from .nastran_input import NASTRAN_SUFFIXES, meshio_mesh, property_set
from .quads import split_quads
from .abaqus_masses import CoupledMass, Coupling, NodeMass
from .abaqus_on_mesh import coupled_masses, coupling_connectors, node_masses, per_area
from .trimesh import FileConnector, FileMass, FileMaterial, TriMesh

LOG = logging.getLogger(__name__)
SURFACE_CELLS = {"triangle": 1, "quad": 4}   # meshio's cell types that become elements: triangles a cell


@dataclass(frozen=True)
class _Block:
    """One of meshio's cell blocks of triangles or quads, and where its triangles and centres went."""

    kind: str
    cells: np.ndarray
    first_triangle: int
    first_centre: int   # quads: the node of the first cell's centre

    def triangles_of(self, idx: np.ndarray) -> np.ndarray:
        per = SURFACE_CELLS[self.kind]
        return (self.first_triangle + per * np.asarray(idx)[:, None] + np.arange(per)).ravel()

    def nodes_of(self, idx: np.ndarray) -> np.ndarray:
        nodes = self.cells[idx].ravel()
        return nodes if self.kind == "triangle" else np.concatenate([nodes, self.first_centre + np.asarray(idx)])


def _surface_blocks(m, path: Path) -> tuple[dict[int, _Block], np.ndarray, np.ndarray]:
    """The triangle and quad blocks of meshio's mesh ``m`` (by block index), the points with the
    quads' centres appended, and the triangles.  Lines and points carry sets only; any other cell
    (second-order, polygons, solids) is refused, not dropped."""
    other = sorted({c.type for c in m.cells if len(c.data) and c.type not in SURFACE_CELLS
                    and c.type != "vertex" and not c.type.startswith("line")})
    if other:
        raise MeshError(f"mesh file '{path}' has cells of type {other}, which shellbody cannot use: the shell "
                        "elements are linear triangles (linear quads are split into four); export those")
    blocks, points, triangles = {}, [m.points], []
    n_triangles, n_points = 0, len(m.points)
    for b, cell in enumerate(m.cells):
        if cell.type not in SURFACE_CELLS or not len(cell.data):   # a repeated header gives an empty block
            continue
        blocks[b] = _Block(cell.type, cell.data, n_triangles, n_points)
        if cell.type == "quad":
            centres, cell_triangles = split_quads(m.points, cell.data, n_points)
            points.append(centres)
            n_points += len(centres)
        else:
            cell_triangles = cell.data
        triangles.append(cell_triangles)
        n_triangles += len(cell_triangles)
    if not blocks:
        kinds = sorted({c.type for c in m.cells})
        # Gmsh writes only the elements of physical groups once any group is defined
        hint = ("; Gmsh saves only the elements of physical groups when there are any: add a physical surface, "
                "or set Mesh.SaveAll = 1" if path.suffix.lower() == ".msh" and "gmsh:physical" in m.cell_data else "")
        raise MeshError(f"mesh file '{path}' has no linear triangles or quads (cell types: {kinds}){hint}")
    return blocks, np.concatenate(points), np.concatenate(triangles)


def _block_labels(by_kind: dict[str, np.ndarray] | None, blocks: dict[int, _Block]) -> list[np.ndarray] | None:
    """Each block's cell labels: the file lists each cell type's cells in meshio's order."""
    if by_kind is None:
        return None
    taken, per_block = {}, []
    for block in blocks.values():
        first = taken.get(block.kind, 0)
        per_block.append(by_kind.get(block.kind, np.zeros(0, int))[first:first + len(block.cells)])
        taken[block.kind] = first + len(block.cells)
    if any(len(by_kind.get(kind, ())) != count for kind, count in taken.items()):
        return None
    return per_block


def _nastran_labels(m) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The GRID ids and each cell type's element ids, which meshio's Nastran reader keeps."""
    by_kind: dict[str, list[np.ndarray]] = {}
    for cell, ids in zip(m.cells, m.cells_id):
        by_kind.setdefault(cell.type, []).append(np.asarray(ids))
    return np.asarray(m.points_id), {kind: np.concatenate(ids) for kind, ids in by_kind.items()}


def _labels(path: Path, text: str | None, m, blocks: dict[int, _Block], n_nodes: int,
            read: tuple | None = None) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The file's labels of the mesh's nodes and triangles (``read``: as read before meshio), or None:
    a quad's four triangles take its label, and its centre node is "at the centre of element L"."""
    try:
        node_labels, by_kind = read if read is not None else _nastran_labels(m) if hasattr(m, "points_id") \
            else file_labels(path, text, [c.type for c in m.cells])
    except (ValueError, IndexError):   # labels we cannot follow: messages fall back to indices
        return None, None
    per_block = _block_labels(by_kind, blocks)
    element_labels = None if per_block is None else np.concatenate(
        [np.repeat(labels, SURFACE_CELLS[block.kind]) for block, labels in zip(blocks.values(), per_block)])
    if node_labels is None or len(node_labels) != len(m.points):
        return None, element_labels
    if n_nodes > len(m.points):   # the quads' centres, in their blocks' order
        centres = (["at the centre of a quad"] * (n_nodes - len(m.points)) if per_block is None else
                   [f"at the centre of element {label}" for block, labels in zip(blocks.values(), per_block)
                    if block.kind == "quad" for label in labels])
        node_labels = np.concatenate([node_labels.astype(object), np.array(centres, dtype=object)])
    return node_labels, element_labels


@dataclass(frozen=True)
class _Prepared:
    """A mesh file made ready for meshio, and what its format gives beyond meshio's mesh."""

    text: str | None                  # the file's text, for its labels
    source: Path | io.StringIO | None   # what meshio reads (None: ``mesh``)
    kind: str | None                  # meshio's format name (None: from the suffix)
    shell_sections: dict[str, float] = field(default_factory=dict)
    labels: tuple | None = None       # the labels read before meshio (Gmsh)
    corner_thicknesses: dict[int, list[float]] = field(default_factory=dict)   # Nastran: element id -> corners
    nodal_sections: list[str] = field(default_factory=list)   # Abaqus: element sets of nodal thickness
    nodal_thickness: list[tuple[str, float]] = field(default_factory=list)   # Abaqus: (node or node set, t)
    section_materials: dict[str, FileMaterial] = field(default_factory=dict)
    mesh: object | None = None        # meshio's Mesh, made here (Nastran)
    point_masses: list[FileMass] = field(default_factory=list)   # Nastran CONM2
    node_masses: list[NodeMass] = field(default_factory=list)     # Abaqus MASS and ROTARYI elements
    coupled_masses: list[CoupledMass] = field(default_factory=list)   # Abaqus: on coupled reference points
    couplings: list[Coupling] = field(default_factory=list)           # Abaqus: the assembly's couplings
    nonstructural: dict[str, float] = field(default_factory=dict)   # Nastran: element set -> NSM
    connectors: dict[str, FileConnector] = field(default_factory=dict)   # Nastran RBE2 and RBE3
    nonstructural_by_units: list[tuple[str, str, float]] = field(default_factory=list)   # Abaqus


def _prepared(path: Path, instance: str | None) -> _Prepared:
    """The mesh file ``path`` made ready for meshio: Abaqus input made flat, Gmsh counts and tags
    checked, a Nastran file's mesh made from its cards (:mod:`.abaqus_input`, :mod:`.gmsh_input`,
    :mod:`.nastran_input`); other formats as they are."""
    suffix, text = path.suffix.lower(), file_text(path)
    if instance is not None and suffix != ".inp":
        raise MeshError(f"mesh file '{path}': only Abaqus .inp files have part instances to choose from")
    if suffix == ".inp":
        flat = flat_input(path, text if text is not None else path.read_text(errors="replace"), instance)
        if flat.unread_sets:
            LOG.info("%s: read instance '%s'; the assembly's own sets %s (of reference points) are not shell "
                     "nodes and are not read", path, flat.instance, flat.unread_sets)
        return _Prepared(flat.text, io.StringIO(flat.text), "abaqus", flat.shell_sections,
                         nodal_sections=flat.nodal_sections, nodal_thickness=flat.nodal_thickness,
                         section_materials=flat.section_materials, node_masses=flat.node_masses,
                         coupled_masses=flat.coupled_masses, couplings=flat.couplings,
                         nonstructural_by_units=flat.nonstructural)
    if suffix in NASTRAN_SUFFIXES:
        bulk = meshio_mesh(path, path.read_text(errors="replace"))
        return _Prepared(None, None, "nastran", bulk.shell_sections, corner_thicknesses=bulk.corner_thicknesses,
                         section_materials=bulk.section_materials, mesh=bulk.mesh, point_masses=bulk.point_masses,
                         nonstructural=bulk.section_nonstructural, connectors=bulk.connectors)
    if suffix == ".msh" and text is None:
        check_binary(path, path.read_bytes())
    return _Prepared(text, path, None, labels=checked_labels(path, text) if suffix == ".msh" and text is not None
                     else None)


def _node_thickness(path: Path, m, prepared: _Prepared, node_labels: np.ndarray | None) -> np.ndarray:
    """(points,) thickness of each of meshio's points that Abaqus ``*Nodal Thickness`` gives (NaN: none)."""
    values = np.full(len(m.points), np.nan)
    index = {str(label): i for i, label in enumerate(node_labels[:len(m.points)])} if node_labels is not None else {}
    sets = {name.lower(): nodes for name, nodes in m.point_sets.items()}   # Abaqus set names ignore case
    for node, t in prepared.nodal_thickness:
        where = sets.get(node.lower(), [index[node]] if node in index else None)
        if where is None:
            raise MeshError(f"mesh file '{path}': *Nodal Thickness names '{node}', which is no node or node set")
        if not t > 0:
            raise MeshError(f"mesh file '{path}': *Nodal Thickness gives '{node}' the thickness {t:g}, which must "
                            "be > 0")
        values[np.asarray(where, dtype=int)] = t
    return values


def _corner_thickness(path: Path, m, blocks: dict[int, "_Block"], prepared: _Prepared,
                      node_labels: np.ndarray | None, element_sets: dict[str, np.ndarray],
                      n_triangles: int) -> np.ndarray | None:
    """(triangles, 3) the thickness a file gives at each triangle's corners (Nastran T1 to T4,
    Abaqus nodal thickness; a quad's centre takes their mean, :func:`.corner_thickness.split_corners`);
    NaN where it gives none, None for a file that gives none at all."""
    if not prepared.corner_thicknesses and not prepared.nodal_sections:
        return None
    values = np.full((n_triangles, 3), np.nan)
    node_t = _node_thickness(path, m, prepared, node_labels) if prepared.nodal_sections else None
    for b, block in blocks.items():
        width = block.cells.shape[1]
        if node_t is not None:
            corners = node_t[block.cells]
        else:
            corners = np.array([prepared.corner_thicknesses.get(int(e), [np.nan] * width) for e in m.cells_id[b]])
        first = block.first_triangle
        values[first:first + len(block.cells) * SURFACE_CELLS[block.kind]] = \
            split_corners(corners.reshape(len(block.cells), width))
    if node_t is not None:   # nodal thickness is for the elements of nodal-thickness sections alone
        nodal = np.zeros(n_triangles, bool)
        for name in prepared.nodal_sections:
            nodal[element_sets.get(name, np.zeros(0, int))] = True
        values[~nodal] = np.nan
    return values


def _warn_of_other_elements(path: Path, m) -> None:
    """An Abaqus file's line and point elements (beams, trusses, springs) are structure that the
    shell's mesh leaves out: they give only their node sets."""
    others = {c.type: 0 for c in m.cells if c.type == "vertex" or c.type.startswith("line")}
    for c in m.cells:
        if c.type in others:
            others[c.type] += len(c.data)
    if any(others.values()):
        warnings.warn(f"mesh file '{path}': its {', '.join(f'{n} {kind} elements' for kind, n in others.items())} "
                      "(beams, trusses, springs) carry stiffness or mass that the shell's mesh leaves out (they give "
                      "only their node sets): model them in the scene or leave them out of the file",
                      ShellbodyWarning, stacklevel=3)


def _meshio_read(path: Path, prepared: _Prepared):
    import meshio

    try:
        # meshio's numpy overflows on a corrupt count or tag: the validation names what is wrong
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            return meshio.read(prepared.source, file_format=prepared.kind)
    except (Exception, SystemExit) as exc:  # meshio raises many types, and exits on unknown formats
        why = "it could not parse the file" if isinstance(exc, SystemExit) or not str(exc) else \
            f"{type(exc).__name__}: {exc}"
        raise MeshError(f"cannot read mesh file '{path}' (meshio: {why}); is it a valid Gmsh, Abaqus .inp or "
                        "VTU file?") from None


def read_mesh(path: str | Path, instance: str | None = None) -> TriMesh:
    """Read the linear triangles and quads of a mesh file (each quad as four triangles about its
    centre, :func:`.quads.split_quads`); physical groups and sets become named sets.  Of an Abaqus
    input with an assembly, the part ``instance`` is read (:mod:`.abaqus_input`).

    Gmsh physical groups on triangles or quads become element sets (and the node
    set of their nodes, quad centres included); groups on lines or points become
    node sets.  Abaqus and VTU point and cell sets are kept under their own names.
    """
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"mesh file '{path}' does not exist")
    prepared = _prepared(path, instance)
    m = prepared.mesh if prepared.mesh is not None else _meshio_read(path, prepared)
    blocks, points, tris = _surface_blocks(m, path)
    if prepared.kind == "abaqus":
        _warn_of_other_elements(path, m)
    node_sets: dict[str, np.ndarray] = {k: np.asarray(v) for k, v in m.point_sets.items()}
    element_sets: dict[str, list[np.ndarray]] = {}

    def add_cells(name: str, block: int, idx: np.ndarray) -> None:
        cell = m.cells[block]
        if not len(cell.data):
            return
        if block in blocks:
            element_sets.setdefault(name, []).append(blocks[block].triangles_of(idx))
            nodes = blocks[block].nodes_of(idx)
        else:
            nodes = cell.data[idx].ravel()
        node_sets[name] = np.union1d(node_sets.get(name, []), nodes).astype(int)

    for name, per_block in m.cell_sets.items():
        if name.startswith("gmsh:"):
            continue
        for block, idx in enumerate(per_block):
            if idx is not None and len(idx):
                add_cells(name, block, np.asarray(idx))
    # Gmsh physical groups and Nastran property ids tag each cell: one set per tag
    names = {int(tag): name for name, (tag, _dim) in m.field_data.items()}
    for key, name_of in (("gmsh:physical", lambda tag: names.get(tag, f"physical_{tag}")),
                         ("nastran:ref", property_set)):
        tagged = m.cell_data.get(key)
        if tagged is not None and len(tagged) == len(m.cells):
            for block, tags in enumerate(tagged):
                for tag in np.unique(tags):
                    add_cells(name_of(int(tag)), block, np.flatnonzero(tags == tag))
    node_labels, element_labels = _labels(path, prepared.text, m, blocks, len(points), prepared.labels)
    element_sets = {k: np.concatenate(v) for k, v in element_sets.items()}
    couplings = coupling_connectors(path, prepared.couplings, m, node_labels)
    mesh = TriMesh(
        nodes=points,
        triangles=tris,
        node_sets=node_sets,
        element_sets=element_sets,
        name=path.name,
        node_labels=node_labels,
        element_labels=element_labels if element_labels is not None and len(element_labels) == len(tris) else None,
        shell_sections=prepared.shell_sections,
        section_materials=prepared.section_materials,
        corner_thickness=_corner_thickness(path, m, blocks, prepared, node_labels, element_sets, len(tris)),
        point_masses=prepared.point_masses + node_masses(path, prepared.node_masses, points, node_labels)
        + coupled_masses(path, prepared.coupled_masses, couplings),
        section_nonstructural=prepared.nonstructural | per_area(path, prepared.nonstructural_by_units, points, tris,
                                                                 element_sets),
        connectors=prepared.connectors | couplings,
    )
    _refuse_collapsed_quads(mesh, blocks, path)
    return mesh


def _refuse_collapsed_quads(mesh: TriMesh, blocks: dict[int, _Block], path: Path) -> None:
    """A quad with a repeated corner (a triangle written as a quad) would give zero-area triangles;
    say what it is instead of what its split makes of it."""
    for block in blocks.values():
        if block.kind == "quad":
            repeated = np.flatnonzero((block.cells == np.roll(block.cells, -1, axis=1)).any(axis=1))
            if len(repeated):
                raise MeshError(f"mesh file '{path}': {mesh.element_name(block.triangles_of(repeated[:1])[0])} is a "
                                f"quad with a repeated corner node, a triangle written as a quad ({len(repeated)} in "
                                "the file): write them as triangles")
