"""The triangle-mesh type: nodes, connectivity, named sets and edge topology."""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

# Local edge m of triangle (i, j, k) joins these local nodes: E1 = ij, E2 = jk,
# E3 = ki, the order of the edge centres in the paper's Eq. 55-56.
LOCAL_EDGES = np.array([[0, 1], [1, 2], [2, 0]])


def triangle_areas(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Area of each triangle (half the norm of the edge cross product)."""
    p = nodes[triangles]
    return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)


def _labelled(labels: np.ndarray | None, indices) -> list[int]:
    indices = np.asarray(indices, dtype=np.int64)
    return (labels[indices] if labels is not None else indices).tolist()


@dataclass(frozen=True)
class FileMaterial:
    """The material a mesh file gives an element set: its name there, and E, nu and rho, or why
    shellbody cannot use it (``unusable``, empty where it can)."""

    name: str
    E: float = float("nan")
    nu: float = float("nan")
    rho: float = 0.0
    unusable: str = ""


@dataclass(frozen=True, eq=False)
class FileMass:
    """A point mass a mesh file gives (a Nastran CONM2): the nodes that carry it (indices), its
    centre of mass, mass and inertia about it (global axes), its name and place in the file, and
    how the file carries it (on a grid, or through a rigid element, ``connector``)."""

    name: str
    nodes: np.ndarray
    point: np.ndarray
    mass: float
    inertia: np.ndarray
    where: str
    carrier: str
    connector: str = ""   # the name of the rigid element that carries it, if one does


@dataclass(frozen=True, eq=False)
class FileConnector:
    """A rigid element a mesh file gives (a Nastran RBE2 or RBE3, an Abaqus coupling), where a model
    attaches joints and masses: the shell nodes it ties (indices), the point it ties them to, its
    interface kind ('rigid' or 'average'), its place in the file, what shellbody does otherwise than
    it ('' for nothing), and why it cannot be an interface ('' where it can)."""

    name: str
    nodes: np.ndarray
    point: np.ndarray
    kind: str
    where: str
    otherwise: str = ""
    unusable: str = ""


@dataclass
class TriMesh:
    """A triangulated mid-surface.

    ``nodes`` is (n, 3) float, ``triangles`` is (e, 3) int with node indices.
    ``node_sets`` and ``element_sets`` map names to sorted index arrays.
    ``node_labels`` and ``element_labels`` are the file's own numbers of the
    nodes and triangles (:mod:`.labels`), which messages give; without them,
    messages give 0-based indices.  ``shell_sections`` maps element sets to the thickness the file
    gives them (Abaqus ``*Shell Section``, Nastran PSHELL); ``corner_thickness`` (E, 3) the thickness
    it gives at each triangle's corners (NaN: none), which overrides them (:mod:`.corner_thickness`);
    ``section_materials`` maps element sets to the material their section names; ``point_masses``
    are the point masses it gives; ``section_nonstructural`` maps element sets to the non-structural
    mass per area their sections add; ``connectors`` are its rigid elements by name.
    """

    nodes: np.ndarray
    triangles: np.ndarray
    node_sets: dict[str, np.ndarray] = field(default_factory=dict)
    element_sets: dict[str, np.ndarray] = field(default_factory=dict)
    name: str = "mesh"
    node_labels: np.ndarray | None = None
    element_labels: np.ndarray | None = None
    shell_sections: dict[str, float] = field(default_factory=dict)
    corner_thickness: np.ndarray | None = None
    section_materials: dict[str, FileMaterial] = field(default_factory=dict)
    point_masses: list[FileMass] = field(default_factory=list)
    section_nonstructural: dict[str, float] = field(default_factory=dict)   # element set -> mass per area
    connectors: dict[str, FileConnector] = field(default_factory=dict)

    def node_name(self, i: int) -> str:
        return f"node {self.node_labels[i]}" if self.node_labels is not None else f"node {i} (0-based)"

    def element_name(self, e: int) -> str:
        if self.element_labels is None:
            return f"element {e} (0-based)"
        return f"element {self.element_labels[e]}"

    def node_list(self, nodes) -> list[int]:
        """Nodes as the file numbers them (0-based indices without labels)."""
        return _labelled(self.node_labels, nodes)

    def element_list(self, elements) -> list[int]:
        return _labelled(self.element_labels, elements)

    def __post_init__(self) -> None:
        self.nodes = np.ascontiguousarray(self.nodes, dtype=float)
        if self.nodes.ndim == 2 and self.nodes.shape[1] == 2:
            self.nodes = np.column_stack([self.nodes, np.zeros(len(self.nodes))])
        self.triangles = np.ascontiguousarray(self.triangles, dtype=np.int64)
        self.node_sets = {k: np.unique(np.asarray(v, dtype=np.int64)) for k, v in self.node_sets.items()}
        self.element_sets = {k: np.unique(np.asarray(v, dtype=np.int64)) for k, v in self.element_sets.items()}

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    @property
    def n_elements(self) -> int:
        return len(self.triangles)

    @cached_property
    def edges(self) -> "EdgeTopology":
        return EdgeTopology.build(self.triangles, self.n_nodes)

    @cached_property
    def parts(self) -> tuple[int, np.ndarray]:
        """(count, the part of each node) of the connected parts: nodes joined through elements.
        Each part moves rigidly on its own, so each has six rigid-body motions."""
        # here, not at the top: csgraph loads scipy.linalg, which an FMU's Python must not (docs/fmu.md)
        from scipy.sparse.csgraph import connected_components

        t = self.triangles
        rows, cols = np.concatenate([t[:, 0], t[:, 1]]), np.concatenate([t[:, 1], t[:, 2]])
        graph = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(self.n_nodes, self.n_nodes))
        count, labels = connected_components(graph, directed=False)
        return int(count), labels

    def part_names(self) -> list[str]:
        """One line per connected part: its size and its first element."""
        count, labels = self.parts
        first = labels[self.triangles[:, 0]]
        return [f"{int(np.sum(first == p))} elements from {self.element_name(int(np.argmax(first == p)))}"
                for p in range(count)]


@dataclass(frozen=True)
class EdgeTopology:
    """Unique edges and the elements on each side.

    ``element_edges[e, m]`` is the edge id of local edge m of element e;
    ``edge_nodes[g]`` its two nodes (sorted); ``edge_elements`` lists, in CSR
    form (``edge_ptr``), the elements that share edge g.  ``neighbour[e, m]``
    is the one element across a manifold edge, or -1 on a boundary or a
    junction edge (more than two elements); ``neighbour_edge[e, m]`` the local
    index of that edge in the neighbour (-1 likewise).
    """

    element_edges: np.ndarray
    edge_nodes: np.ndarray
    edge_count: np.ndarray
    edge_ptr: np.ndarray
    edge_elements: np.ndarray
    neighbour: np.ndarray
    neighbour_edge: np.ndarray
    same_direction: np.ndarray

    @staticmethod
    def build(triangles: np.ndarray, n_nodes: int) -> "EdgeTopology":
        n_el = len(triangles)
        a = triangles[:, LOCAL_EDGES[:, 0]].ravel()
        b = triangles[:, LOCAL_EDGES[:, 1]].ravel()
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        key = lo * np.int64(n_nodes) + hi
        uniq, inverse, count = np.unique(key, return_inverse=True, return_counts=True)
        edge_nodes = np.column_stack([uniq // n_nodes, uniq % n_nodes])
        order = np.argsort(inverse, kind="stable")
        ptr = np.concatenate([[0], np.cumsum(count)])
        half_elem = np.repeat(np.arange(n_el), 3)
        edge_elements = half_elem[order]

        # For a manifold edge the neighbour of one half-edge is the other one.
        neighbour = np.full(3 * n_el, -1, dtype=np.int64)
        neighbour_edge = np.full(3 * n_el, -1, dtype=np.int64)
        same_dir = np.zeros(3 * n_el, dtype=bool)
        two = np.flatnonzero(count == 2)
        h0, h1 = order[ptr[two]], order[ptr[two] + 1]
        neighbour[h0], neighbour[h1] = half_elem[h1], half_elem[h0]
        neighbour_edge[h0], neighbour_edge[h1] = h1 % 3, h0 % 3
        # Consistently oriented neighbours traverse a shared edge in opposite senses.
        same = a[h0] == a[h1]
        same_dir[h0], same_dir[h1] = same, same
        return EdgeTopology(
            element_edges=inverse.reshape(n_el, 3),
            edge_nodes=edge_nodes,
            edge_count=count,
            edge_ptr=ptr,
            edge_elements=edge_elements,
            neighbour=neighbour.reshape(n_el, 3),
            neighbour_edge=neighbour_edge.reshape(n_el, 3),
            same_direction=same_dir.reshape(n_el, 3),
        )

    def boundary_nodes(self) -> np.ndarray:
        """Nodes on edges used by exactly one element."""
        return np.unique(self.edge_nodes[self.edge_count == 1])
