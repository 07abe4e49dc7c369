"""Mesh import through meshio (Gmsh .msh, VTU, Abaqus .inp and the rest)."""
from __future__ import annotations

import io
import logging
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MeshError
from .abaqus_input import flat_input
from .gmsh_input import check_binary, checked_labels
from .labels import file_labels, file_text
from .nastran_input import NASTRAN_SUFFIXES, meshio_bulk, property_set
from .quads import split_quads
from .trimesh import TriMesh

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


def _prepared(path: Path, instance: str | None) -> tuple[str | None, Path | io.StringIO, str | None,
                                                         dict[str, float], tuple | None]:
    """(the file's text, what meshio reads and its format, the shell sections' thicknesses, the labels
    read before meshio) of the mesh file ``path``: Abaqus input made flat, Nastran bulk data in
    basic coordinates with its shell cards trimmed, Gmsh counts and tags checked (:mod:`.abaqus_input`,
    :mod:`.nastran_input`, :mod:`.gmsh_input`); other formats as they are."""
    suffix, text = path.suffix.lower(), file_text(path)
    if instance is not None and suffix != ".inp":
        raise MeshError(f"mesh file '{path}': only Abaqus .inp files have part instances to choose from")
    if suffix == ".inp":
        flat = flat_input(path, text if text is not None else path.read_text(errors="replace"), instance)
        if flat.unread_sets:
            LOG.info("%s: read instance '%s'; the assembly's own sets %s (of reference points) are not shell "
                     "nodes and are not read", path, flat.instance, flat.unread_sets)
        return flat.text, io.StringIO(flat.text), "abaqus", flat.shell_sections, None
    if suffix in NASTRAN_SUFFIXES:
        bulk = meshio_bulk(path, path.read_text(errors="replace"))
        return bulk.text, io.StringIO(bulk.text), "nastran", bulk.shell_sections, None
    if suffix == ".msh" and text is None:
        check_binary(path, path.read_bytes())
    return text, path, None, {}, checked_labels(path, text) if suffix == ".msh" and text is not None else None


def read_mesh(path: str | Path, instance: str | None = None) -> TriMesh:
    """Read the linear triangles and quads of a mesh file (each quad as four triangles about its
    centre, :func:`.quads.split_quads`); physical groups and sets become named sets.  Of an Abaqus
    input with an assembly, the part ``instance`` is read (:mod:`.abaqus_input`).

    Gmsh physical groups on triangles or quads become element sets (and the node
    set of their nodes, quad centres included); groups on lines or points become
    node sets.  Abaqus and VTU point and cell sets are kept under their own names.
    """
    import meshio

    path = Path(path)
    if not path.is_file():
        raise MeshError(f"mesh file '{path}' does not exist")
    text, source, kind, sections, labels = _prepared(path, instance)
    try:
        # meshio's numpy overflows on a corrupt count or tag: the validation names what is wrong
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            m = meshio.read(source, file_format=kind)
    except (Exception, SystemExit) as exc:  # meshio raises many types, and exits on unknown formats
        why = "it could not parse the file" if isinstance(exc, SystemExit) or not str(exc) else \
            f"{type(exc).__name__}: {exc}"
        raise MeshError(f"cannot read mesh file '{path}' (meshio: {why}); is it a valid Gmsh, Abaqus .inp, Nastran "
                        "or VTU file?") from None
    blocks, points, tris = _surface_blocks(m, path)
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
    node_labels, element_labels = _labels(path, text, m, blocks, len(points), labels)
    mesh = TriMesh(
        nodes=points,
        triangles=tris,
        node_sets=node_sets,
        element_sets={k: np.concatenate(v) for k, v in element_sets.items()},
        name=path.name,
        node_labels=node_labels,
        element_labels=element_labels if element_labels is not None and len(element_labels) == len(tris) else None,
        shell_sections=sections,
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
