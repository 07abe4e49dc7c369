import meshio
import numpy as np
import pytest

from shellbody.errors import MeshError, ShellbodyWarning
from shellbody.mesh import generators
from shellbody.mesh.io import read_mesh
from shellbody.mesh.trimesh import TriMesh, triangle_areas
from shellbody.mesh.validate import validate_mesh


@pytest.mark.parametrize("name,kwargs", [
    ("rectangular_plate", {"a": 2.0, "N": 6}),
    ("cylindrical_panel", {"radius": 25.0, "length": 25.0, "angle": 40.0, "N": 6}),
    ("cylinder_sector", {"radius": 1.0, "length": 1.0, "N": 6}),
    ("hyperboloid_octant", {"N": 6}),
    ("hyperboloid_octant", {"N": 6, "boundary_layer": 0.6}),
])
@pytest.mark.parametrize("distortion", [0.0, 0.3])
def test_generators_make_valid_meshes(name, kwargs, distortion):
    mesh = generators.GENERATORS[name](distortion=distortion, seed=4, **kwargs)
    validate_mesh(mesh)
    assert mesh.n_elements == 2 * 6 * 6 and mesh.n_nodes == 49
    assert {"u0", "u1", "v0", "v1"} <= set(mesh.node_sets)
    assert all(len(v) == 7 for v in mesh.node_sets.values())


@pytest.mark.parametrize("distortion", [0.0, 0.3])
def test_the_crossed_pattern_makes_four_triangles_a_cell_about_its_centre(distortion):
    mesh = generators.rectangular_plate(a=2.0, b=1.0, N=6, M=3, pattern="crossed", distortion=distortion, seed=4)
    validate_mesh(mesh)
    assert mesh.n_elements == 4 * 6 * 3 and mesh.n_nodes == 7 * 4 + 6 * 3
    areas = triangle_areas(mesh.nodes, mesh.triangles)
    assert areas.sum() == pytest.approx(2.0, rel=1e-12) and areas.min() > 0
    p = mesh.nodes[mesh.triangles]
    assert (np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2] > 0).all()   # normals along +z, as the others
    centres = mesh.triangles[:, 2].reshape(-1, 4)   # each cell's four triangles share its centre node
    assert (centres == centres[:, :1]).all() and len(np.unique(centres)) == 6 * 3
    corners = mesh.triangles[:, :2].reshape(-1, 8)
    np.testing.assert_allclose(mesh.nodes[centres[:, 0]], mesh.nodes[corners[:, [0, 1, 3, 5]]].mean(axis=1))
    assert all(len(mesh.node_sets[k]) == n for k, n in (("u0", 4), ("u1", 4), ("v0", 7), ("v1", 7)))


def test_the_alternating_patterns_meet_their_diagonals_at_even_or_odd_nodes():
    """Eight triangles about an interior node where the diagonals meet, four where they do not; the
    corner (0, 0) is a meeting node of `alternate` (two triangles) and not of the shifted one (one)."""
    for pattern, meeting in (("alternate", 0), ("alternate-shifted", 1)):
        mesh = generators.rectangular_plate(a=1.0, N=6, pattern=pattern)
        validate_mesh(mesh)
        count = np.bincount(mesh.triangles.ravel(), minlength=mesh.n_nodes).reshape(7, 7)
        i, j = np.meshgrid(np.arange(7), np.arange(7), indexing="ij")
        inner = (i > 0) & (i < 6) & (j > 0) & (j < 6)
        assert (count[inner & ((i + j) % 2 == meeting)] == 8).all()
        assert (count[inner & ((i + j) % 2 != meeting)] == 4).all()
        assert count[0, 0] == 2 - meeting


def test_curved_generators_lie_on_their_surfaces_with_outward_normals():
    hyp = generators.hyperboloid_octant(N=8, distortion=0.3, seed=1)
    x, y, z = hyp.nodes.T
    np.testing.assert_allclose(x**2 + z**2, 1 + y**2, atol=1e-12)
    cyl = generators.cylinder_sector(2.0, 1.0, N=8)
    np.testing.assert_allclose(np.hypot(cyl.nodes[:, 0], cyl.nodes[:, 1]), 2.0)
    for mesh, radial in ((hyp, lambda p: p * [1, 0, 1]), (cyl, lambda p: p * [1, 1, 0])):
        p = mesh.nodes[mesh.triangles]
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        assert (np.sum(n * radial(p.mean(axis=1)), axis=1) > 0).all()


def test_boundary_layer_packs_half_the_divisions_near_the_clamped_end():
    mesh = generators.hyperboloid_octant(N=8, boundary_layer=0.2)
    ys = np.unique(np.round(mesh.nodes[:, 1], 12))
    assert np.sum(ys >= 0.8 - 1e-12) == 5  # 4 divisions plus the knee


def test_double_pendulum_mesh_has_the_papers_size():
    mesh = generators.cylinder_sector(0.5, 0.2, 90.0, N=39, M=10)
    assert (mesh.n_elements, mesh.n_nodes) == (780, 440)


def _square() -> TriMesh:
    return generators.rectangular_plate(1.0, N=2)


@pytest.mark.parametrize("corrupt,match", [
    (lambda m: m.nodes.__setitem__((3, 0), np.nan), r"node 3 \(0-based\) has a non-finite"),
    (lambda m: m.nodes.__setitem__(4, m.nodes[0]), "coincide"),
    (lambda m: m.triangles.__setitem__((0, 2), m.triangles[0, 1]), r"element 0 \(0-based\) .* zero area"),
    (lambda m: m.triangles.__setitem__((5, 2), 99), "element 5 refers to a node index"),
])
def test_validation_names_the_defect(corrupt, match):
    mesh = _square()
    corrupt(mesh)
    with pytest.raises(MeshError, match=match):
        validate_mesh(mesh)


def test_validation_rejects_unused_nodes_inverted_elements_and_junctions():
    m = _square()
    with pytest.raises(MeshError, match=r"node 9 \(0-based\) is used by no element"):
        validate_mesh(TriMesh(np.vstack([m.nodes, [5.0, 5.0, 0.0]]), m.triangles))
    flipped = m.triangles.copy()
    flipped[3] = flipped[3, ::-1]
    with pytest.raises(MeshError, match="element .* is inverted"):
        validate_mesh(TriMesh(m.nodes, flipped))
    # a T-junction: three triangles on one edge
    nodes = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1.0]])
    tris = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    with pytest.raises(MeshError, match=r"edge between nodes \[0, 1\] is shared by 3 elements \[0, 1, 2\]"):
        validate_mesh(TriMesh(nodes, tris))
    junction = TriMesh(nodes, tris)
    topo = junction.edges
    assert (topo.neighbour[:, 0] == -1).all()  # a junction edge has no single neighbour


def test_edge_topology_pairs_neighbours():
    mesh = generators.rectangular_plate(1.0, N=3, distortion=0.2, seed=2)
    topo = mesh.edges
    assert topo.edge_count.max() == 2 and (topo.edge_count == 1).sum() == 12
    e, m = np.nonzero(topo.neighbour >= 0)
    k = topo.neighbour[e, m]
    # the neighbour's neighbour across the same edge is the element itself
    back = np.array([topo.neighbour[kk, np.flatnonzero(topo.element_edges[kk] == topo.element_edges[ee, mm])[0]]
                     for ee, mm, kk in zip(e, m, k)])
    np.testing.assert_array_equal(back, e)
    # neighbour_edge names the same edge in the neighbour, and its neighbour back is e
    mk = topo.neighbour_edge[e, m]
    np.testing.assert_array_equal(topo.element_edges[k, mk], topo.element_edges[e, m])
    np.testing.assert_array_equal(topo.neighbour[k, mk], e)
    assert np.all(topo.neighbour_edge[topo.neighbour < 0] == -1)
    assert np.isclose(triangle_areas(mesh.nodes, mesh.triangles).sum(), 1.0)


@pytest.mark.parametrize("fmt,ext", [("gmsh22", ".msh"), ("vtu", ".vtu"), ("abaqus", ".inp")])
def test_meshio_import_keeps_triangles_and_named_sets(tmp_path, fmt, ext):
    mesh = generators.cylinder_sector(1.0, 1.0, N=4)
    path = tmp_path / f"shell{ext}"
    cells = [("triangle", mesh.triangles)]
    if fmt == "gmsh22":
        left = np.flatnonzero(mesh.nodes[mesh.triangles].mean(axis=1)[:, 2] < 0.5)
        tags = np.full(mesh.n_elements, 2)
        tags[left] = 1
        edge = mesh.node_sets["v0"]
        lines = np.column_stack([edge[:-1], edge[1:]])
        out = meshio.Mesh(mesh.nodes, [("line", lines)] + cells,
                          cell_data={"gmsh:physical": [np.full(len(lines), 3), tags],
                                     "gmsh:geometrical": [np.full(len(lines), 3), tags]},
                          field_data={"lower": np.array([1, 2]), "upper": np.array([2, 2]),
                                      "bottom_edge": np.array([3, 1])})
        meshio.write(path, out, file_format=fmt, binary=False)
    else:
        out = meshio.Mesh(mesh.nodes, cells, point_sets={"bottom_edge": mesh.node_sets["v0"]})
        meshio.write(path, out, file_format=fmt) if fmt == "abaqus" else meshio.write(path, out)
    back = read_mesh(path)
    validate_mesh(back)
    np.testing.assert_allclose(back.nodes, mesh.nodes)
    np.testing.assert_array_equal(back.triangles, mesh.triangles)
    if fmt != "vtu":  # VTU has no named point sets in meshio
        np.testing.assert_array_equal(back.node_sets["bottom_edge"], mesh.node_sets["v0"])
    if fmt == "gmsh22":
        assert len(back.element_sets["lower"]) + len(back.element_sets["upper"]) == mesh.n_elements


def test_unreadable_and_triangle_free_files_are_named(tmp_path):
    bad = tmp_path / "broken.msh"
    bad.write_text("not a mesh")
    with pytest.raises(MeshError, match="broken.msh"):
        read_mesh(bad)
    lines = tmp_path / "lines.vtu"
    meshio.write(lines, meshio.Mesh(np.zeros((2, 3)) + [[0, 0, 0], [1, 0, 0]], [("line", np.array([[0, 1]]))]))
    with pytest.raises(MeshError, match="no linear triangles"):
        read_mesh(lines)
    boundary_only = tmp_path / "boundary_only.msh"   # physical groups on lines only: Gmsh saved no surface
    meshio.write(boundary_only, meshio.Mesh(np.array([[0.0, 0, 0], [1, 0, 0]]), [("line", np.array([[0, 1]]))],
                                            cell_data={"gmsh:physical": [np.array([1])],
                                                       "gmsh:geometrical": [np.array([1])]}),
                 file_format="gmsh22", binary=False)
    with pytest.raises(MeshError, match=r"cell types: \['line'\]\); Gmsh saves only the elements of physical groups"):
        read_mesh(boundary_only)


def quad_grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The unit square in z = 0 as n x n quads, counter-clockwise seen from +z."""
    x, y = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1), indexing="ij")
    points = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    corner = (i * (n + 1) + j).ravel()
    return points, np.column_stack([corner, corner + n + 1, corner + n + 2, corner + 1])


@pytest.mark.parametrize("fmt,ext", [("gmsh22", "msh"), ("abaqus", "inp"), ("vtu", "vtu")])
def test_quads_are_read_as_four_triangles_about_their_centres(tmp_path, fmt, ext):
    """Before, quads were dropped in silence: a mesh of quads and triangles lost its quads."""
    points, quads = quad_grid(3)
    extra = np.array([[2.0, 0, 0], [3, 0, 0], [2, 1, 0]])   # a triangle beside the quads
    upper = np.flatnonzero(points[quads].mean(axis=1)[:, 1] > 0.5)
    cells = [("quad", quads), ("triangle", np.array([[0, 1, 2]]) + len(points))]
    path = tmp_path / f"mixed.{ext}"
    if fmt == "gmsh22":   # a physical group on the upper quads
        tags = [np.where(np.isin(np.arange(9), upper), 1, 2), np.array([2])]
        out = meshio.Mesh(np.vstack([points, extra]), cells, cell_data={"gmsh:physical": tags, "gmsh:geometrical": tags},
                          field_data={"upper": np.array([1, 2]), "rest": np.array([2, 2])})
        meshio.write(path, out, file_format=fmt, binary=False)
    else:
        out = meshio.Mesh(np.vstack([points, extra]), cells, cell_sets={"upper": [upper, np.zeros(0, int)]})
        meshio.write(path, out, file_format=fmt) if fmt != "vtu" else meshio.write(path, out)
    back = read_mesh(path)
    assert back.n_elements == 4 * 9 + 1 and back.n_nodes == len(points) + len(extra) + 9
    centres = back.nodes[len(points) + len(extra):]
    np.testing.assert_allclose(centres, points[quads].mean(axis=1))
    e1 = back.nodes[back.triangles[:, 1]] - back.nodes[back.triangles[:, 0]]
    e2 = back.nodes[back.triangles[:, 2]] - back.nodes[back.triangles[:, 0]]
    np.testing.assert_allclose(np.cross(e1, e2)[:, 2], np.r_[np.full(36, 1 / 18), 1.0])   # the quads' orientation
    if fmt != "vtu":   # meshio keeps no cell sets in VTU
        quad_of = np.repeat(np.arange(9), 4)
        np.testing.assert_array_equal(np.unique(quad_of[back.element_sets["upper"]]), upper)
        assert set(len(points) + len(extra) + upper) <= set(back.node_sets["upper"])   # their centres
    if fmt != "vtu":   # the file's own labels
        assert back.element_list([0, 3, 4, 36]) == [1, 1, 2, 10]
        assert back.node_name(len(points) + len(extra)) == "node at the centre of element 1"


GMSH41_QUAD_AND_TRIANGLE = """$MeshFormat
4.1 0 8
$EndMeshFormat
$Nodes
1 5 1 50
2 1 0 5
10
20
30
40
50
0 0 0
1 0 0
1 1 0
0 1 0
2 0 0
$EndNodes
$Elements
2 2 3 9
2 1 2 1
9 20 50 30
2 1 3 1
7 10 20 30 40
$EndElements
"""


def test_a_quad_with_a_repeated_corner_is_named_as_such(tmp_path):
    points, quads = quad_grid(2)
    quads[3, 3] = quads[3, 2]   # a triangle written as a quad
    path = tmp_path / "collapsed.inp"
    meshio.write(path, meshio.Mesh(points, [("quad", quads)]), file_format="abaqus")
    with pytest.raises(MeshError, match=r"collapsed.inp': element 4 is a quad with a repeated corner node, a triangle written as a quad \(1 in"):
        read_mesh(path)


def test_gmsh41_quads_and_triangles_keep_their_labels(tmp_path):
    """Gmsh 4.1 lists its element blocks by type; a quad's four triangles take its tag."""
    path = tmp_path / "mixed41.msh"
    path.write_text(GMSH41_QUAD_AND_TRIANGLE)
    mesh = read_mesh(path)
    assert mesh.n_elements == 5 and mesh.n_nodes == 6
    by_label = dict(zip(mesh.element_list(range(5)), map(sorted, mesh.triangles.tolist())))
    assert sorted(mesh.element_list(range(5))) == [7, 7, 7, 7, 9] and by_label[9] == [1, 2, 4]
    assert mesh.node_name(5) == "node at the centre of element 7"


@pytest.mark.parametrize("kind,cells", [("triangle6", [[0, 1, 2, 3, 4, 5]]), ("quad8", [[0, 1, 2, 3, 4, 5, 6, 7]]),
                                        ("tetra", [[0, 1, 2, 3]])])
def test_cells_that_are_not_linear_triangles_or_quads_are_refused_not_dropped(tmp_path, kind, cells):
    points = np.random.default_rng(0).random((8, 3))
    path = tmp_path / "other.vtu"
    meshio.write(path, meshio.Mesh(points, [("triangle", np.array([[0, 1, 2]])), (kind, np.array(cells))]))
    with pytest.raises(MeshError, match=rf"other.vtu' has cells of type \['{kind}'\], which shellbody cannot use"):
        read_mesh(path)


def test_a_quad_mesh_file_gives_the_crossed_generators_answer(tmp_path):
    """The clamped plate as 16 x 16 quads in an Abaqus file equals the generator's crossed pattern."""
    from shellbody.analysis.static import solve_static
    from shellbody.scene.loader import load_scene, shipped_scene

    points, quads = quad_grid(16)
    meshio.write(tmp_path / "plate.inp", meshio.Mesh(points, [("quad", quads)]), file_format="abaqus")
    text = shipped_scene("plate_clamped").read_text()
    crossed = tmp_path / "crossed.toml"
    crossed.write_text(text.replace('a = 1.0\nN = 16', 'a = 1.0\nN = 16\npattern = "crossed"'))
    from_file = tmp_path / "from_file.toml"
    from_file.write_text(text.replace('generator = "rectangular_plate"\na = 1.0\nN = 16', 'file = "plate.inp"')
                         .replace('edges = { union = ["edges_x", "edges_y"] }', 'edges = { union = ["x0", "x1", "y0", "y1"] }')
                         .replace('edges_x = { union = ["u0", "u1"] }\nedges_y = { union = ["v0", "v1"] }\n',
                                  "".join(f'{c}{v} = {{ plane = {{ point = [{v}, {v}, 0.0], normal = {n} }} }}\n'
                                          for c, n in (("x", "[1.0, 0.0, 0.0]"), ("y", "[0.0, 1.0, 0.0]"))
                                          for v in (0, 1))))
    a, b = solve_static(load_scene(crossed)).probes, solve_static(load_scene(from_file)).probes
    assert a["centre_deflection"] == pytest.approx(b["centre_deflection"], rel=1e-10)
    assert a["centre_deflection"] == pytest.approx(1.267e-3, rel=0.02)   # not locked (one-way diagonals: 0.24)
    # the same plate as the second instance of a part, lifted to z = 5 and turned a quarter about its centre
    (tmp_path / "assembly.inp").write_text(
        "*Part, name=PLATE\n" + (tmp_path / "plate.inp").read_text() + "*End Part\n*Assembly, name=A\n"
        "*Instance, name=PLATE-1, part=PLATE\n*End Instance\n*Instance, name=PLATE-2, part=PLATE\n0., 0., 5.\n"
        "0.5, 0.5, 5., 0.5, 0.5, 6., 90.\n*End Instance\n*End Assembly\n")
    second = tmp_path / "second.toml"
    second.write_text(from_file.read_text().replace('file = "plate.inp"', 'file = "assembly.inp"\ninstance = "PLATE-2"'))
    scene = load_scene(second)
    assert np.ptp(scene.bodies["plate"].mesh.nodes[:, 2]) < 1e-12 and scene.bodies["plate"].mesh.nodes[0, 2] == 5.0
    c = solve_static(scene).probes
    assert c["centre_deflection"] == pytest.approx(b["centre_deflection"], rel=1e-9)


ABAQUS_ASSEMBLY = """*Heading
** PARTS
*Part, name=PLATE
*Node
1, 0., 0., 0.
2, 1., 0., 0.
3, 1., 1., 0.
4, 0., 1., 0.
*Element, type=S4R
1, 1, 2, 3, 4
*Nset, nset=EDGE
 1, 2
*End Part
** ASSEMBLY
*Assembly, name=Assembly
{instances}*Node
1, 0.5, 0.5, 1.
*Nset, nset=RP, internal
 1,
*Nset, nset=FIX, instance=PLATE-1
 1, 4
*End Assembly
"""
CORNERS = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])


@pytest.mark.parametrize("placement,corners", [
    ("", CORNERS),
    ("0., 0., 0.\n", CORNERS),
    ("5., 0., 0.\n", CORNERS + [5, 0, 0]),
    # translated to x = 5, then turned 90 degrees about the vertical through (5, 0): x goes to y
    ("5., 0., 0.\n5., 0., 0., 5., 0., 1., 90.\n", [[5.0, 0, 0], [5, 1, 0], [4, 1, 0], [4, 0, 0]]),
])
def test_an_abaqus_instance_is_read_where_the_assembly_places_it(tmp_path, placement, corners):
    """Before, meshio read the part in its own coordinates (a moved instance in the wrong place, in
    silence), and the assembly's reference point replaced the part's nodes (a KeyError)."""
    path = tmp_path / "assembly.inp"
    path.write_text(ABAQUS_ASSEMBLY.format(instances=f"*Instance, name=PLATE-1, part=PLATE\n{placement}*End Instance\n"))
    mesh = read_mesh(path)
    assert mesh.n_elements == 4 and mesh.n_nodes == 5   # the quad in four about its centre
    assert np.allclose(mesh.nodes[:4], corners, atol=1e-12) and np.allclose(mesh.nodes[4], np.mean(corners, axis=0))
    assert mesh.node_list(mesh.node_sets["FIX"]) == [1, 4] and mesh.node_list(mesh.node_sets["EDGE"]) == [1, 2]
    assert "RP" not in mesh.node_sets   # a reference point is no shell node


def test_an_abaqus_part_may_come_through_an_include_file(tmp_path):
    part = ABAQUS_ASSEMBLY.split("*End Part")[0].split("*Part, name=PLATE\n")[1]
    (tmp_path / "plate_mesh.inp").write_text(part)
    path = tmp_path / "assembly.inp"
    path.write_text(ABAQUS_ASSEMBLY.replace(part, "*Include, input=plate_mesh.inp\n").format(
        instances="*Instance, name=PLATE-1, part=PLATE\n0., 0., 2.\n*End Instance\n"))
    mesh = read_mesh(path)
    assert np.allclose(mesh.nodes[:4], CORNERS + [0, 0, 2]) and mesh.node_list(mesh.node_sets["FIX"]) == [1, 4]


@pytest.mark.parametrize("instances,match", [
    ("*Instance, name=PLATE-1, part=PLATE\n*End Instance\n*Instance, name=PLATE-2, part=PLATE\n0., 5., 0.\n"
     "*End Instance\n", r"has 2 part instances \['PLATE-1', 'PLATE-2'\]; shellbody reads one instance as a mesh "
                         r".*: name it with instance = \"...\" in the mesh table"),
    ("", "has 0 part instances; shellbody reads one instance"),
    ("*Instance, name=PLATE-1, part=SHELL\n*End Instance\n",
     "instance 'PLATE-1' is of part 'SHELL', which the file does not define"),
    ("*Instance, name=PLATE-1, part=PLATE\n5., 0.\n*End Instance\n",
     "instance 'PLATE-1' has placement lines that are not a translation"),
    ("*Instance, name=PLATE-1, part=PLATE\n0., 0., 0.\n1., 1., 1., 1., 1., 1., 30.\n*End Instance\n",
     "instance 'PLATE-1' is rotated about an axis whose two points coincide"),
])
def test_abaqus_assemblies_that_are_not_one_placed_instance_are_refused(tmp_path, instances, match):
    path = tmp_path / "assembly.inp"
    path.write_text(ABAQUS_ASSEMBLY.format(instances=instances))
    with pytest.raises(MeshError, match=match):
        read_mesh(path)


def test_abaqus_plane_stress_elements_beside_shells_are_refused(tmp_path):
    """meshio reads CPS3 (plane stress) as triangles: before, one beside a shell became a shell element."""
    path = tmp_path / "plane.inp"
    path.write_text(ABAQUS_TWO_NODE_BLOCKS.replace("*Element, type=S3\n3, 5, 7, 8", "*Element, type=CPS3\n3, 5, 7, 8"))
    with pytest.raises(MeshError, match=r"elements of type CPS3 \(from element 3\) are plane stress elements beside"):
        read_mesh(path)


def test_abaqus_beams_beside_shells_are_warned_of_and_offset_sections_refused(tmp_path):
    """Before, beams (read by meshio as lines) were dropped in silence, and a section whose reference
    surface is offset from the mid-surface was read as a mid-surface shell."""
    path = tmp_path / "beams.inp"
    path.write_text(ABAQUS_ZERO_AREA.replace("9, 101, 102, 105\n", "*ELEMENT, TYPE=B31, ELSET=BEAM\n11, 102, 105\n"))
    with pytest.warns(ShellbodyWarning, match=r"its 1 line elements \(beams, trusses, springs\) carry stiffness or "
                                              "mass that the shell's mesh leaves out"):
        assert read_mesh(path).n_elements == 1
    for offset, refused in (("SPOS", True), ("0.5", True), ("0.", False)):
        path.write_text(ABAQUS_ZERO_AREA.replace("9, 101, 102, 105\n", "")
                        + f"*Shell Section, elset=SHELL, material=STEEL, offset={offset}\n0.01, 5\n")
        if refused:
            with pytest.raises(MeshError, match=rf"puts the shell's reference surface off its mid-surface "
                                                rf"\(offset={offset}\)"):
                read_mesh(path)
        else:
            assert read_mesh(path).shell_sections == {"SHELL": 0.01}


@pytest.mark.parametrize("kind,family", [("R3D3", "rigid"), ("CAX4P", "axisymmetric")])
def test_abaqus_elements_that_meshio_reads_as_surfaces_but_are_no_shells_are_refused(tmp_path, kind, family):
    """meshio reads R3D3 as triangles and CAX4P as quads: before, a rigid triangle beside a shell
    one became a shell element, in silence.  Alone they are what meshio writes for a surface mesh."""
    path = tmp_path / "rigid.inp"
    path.write_text(ABAQUS_TWO_NODE_BLOCKS.replace("*Element, type=S3\n3, 5, 7, 8\n4, 5, 8, 6",
                                                   f"*Element, type={kind}\n3, 5, 7, 8, 6"
                                                   if kind.startswith("CAX") else f"*Element, type={kind}\n3, 5, 7, 8"))
    with pytest.raises(MeshError, match=rf"elements of type {kind} \(from element 3\) are {family} elements beside "
                                        "the shell's"):
        read_mesh(path)
    path.write_text(path.read_text().replace("type=S3", f"type={kind}", 1) if kind == "R3D3" else
                    path.read_text().replace("*Element, type=S3\n1, 1, 2, 3\n2, 1, 3, 4", "*Element, type=CAX4P\n1, 1, 2, 3, 4"))
    assert read_mesh(path).n_elements == (3 if kind == "R3D3" else 8)


def test_the_named_instance_of_several_is_read(tmp_path):
    path = tmp_path / "assembly.inp"
    path.write_text(ABAQUS_ASSEMBLY.format(instances="*Instance, name=PLATE-1, part=PLATE\n*End Instance\n"
                                                     "*Instance, name=PLATE-2, part=PLATE\n0., 5., 0.\n*End Instance\n"))
    mesh = read_mesh(path, instance="plate-2")   # Abaqus names are case-insensitive
    assert np.allclose(mesh.nodes[:4], CORNERS + [0, 5, 0]) and "FIX" not in mesh.node_sets   # PLATE-1's set
    assert mesh.node_list(mesh.node_sets["EDGE"]) == [1, 2]
    with pytest.raises(MeshError, match=r"has no part instance 'PLATE-3' \(it has \['PLATE-1', 'PLATE-2'\]\)"):
        read_mesh(path, instance="PLATE-3")
    flat = tmp_path / "flat.inp"
    flat.write_text(ABAQUS_TWO_NODE_BLOCKS)
    with pytest.raises(MeshError, match="has no parts and assembly, so no instance 'PLATE-1' to read"):
        read_mesh(flat, instance="PLATE-1")
    points, quads = quad_grid(1)
    meshio.write(tmp_path / "q.vtu", meshio.Mesh(points, [("quad", quads)]))
    with pytest.raises(MeshError, match="only Abaqus .inp files have part instances"):
        read_mesh(tmp_path / "q.vtu", instance="PLATE-1")


def test_a_bad_node_line_of_an_instanced_part_is_named(tmp_path):
    path = tmp_path / "assembly.inp"
    path.write_text(ABAQUS_ASSEMBLY.replace("3, 1., 1., 0.", "3, 1., one, 0.").format(
        instances="*Instance, name=PLATE-1, part=PLATE\n*End Instance\n"))
    with pytest.raises(MeshError, match="a \\*Node line of the instanced part is not a label and up to three "
                                        "coordinates: '3, 1., one, 0.'"):
        read_mesh(path)


ABAQUS_TWO_NODE_BLOCKS = """*Heading
*Node
1, 0., 0., 0.
2, 1., 0., 0.
3, 1., 1., 0.
4, 0., 1., 0.
*Element, type=S3
1, 1, 2, 3
2, 1, 3, 4
*Node, nset=FAR
5, 2., 0., 0.
6, 2., 1., 0.
7, 3., 0., 0.
8, 3., 1., 0.
*Element, type=S3
3, 5, 7, 8
4, 5, 8, 6
"""


def test_abaqus_nodes_in_several_blocks_are_all_read(tmp_path):
    """meshio's reader makes each *Node block replace the ones before: before, the first plate's
    nodes were lost and its elements took the second block's nodes by index, in silence."""
    path = tmp_path / "two.inp"
    path.write_text(ABAQUS_TWO_NODE_BLOCKS)
    mesh = read_mesh(path)
    assert mesh.n_nodes == 8 and np.allclose(mesh.nodes[[0, 7]], [[0, 0, 0], [3, 1, 0]])
    assert mesh.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [4, 6, 7], [4, 7, 5]]
    assert mesh.node_list(mesh.node_sets["FAR"]) == [5, 6, 7, 8]   # the nset of a *Node block
    path.write_text(ABAQUS_TWO_NODE_BLOCKS.replace("7, 3., 0., 0.", "2, 3., 0., 0."))
    with pytest.raises(MeshError, match="node 2 is defined 2 times"):
        read_mesh(path)


ABAQUS_ZERO_AREA = """*HEADING
two triangles, the second with collinear nodes
*NODE
101, 0.0, 0.0, 0.0
102, 1.0, 0.0, 0.0
103, 0.0, 1.0, 0.0
105, 2.0, 0.0, 0.0
*ELEMENT, TYPE=S3, ELSET=SHELL
7, 101, 102, 103
9, 101, 102, 105
"""

GMSH41_ZERO_AREA = """$MeshFormat
4.1 0 8
$EndMeshFormat
$Nodes
1 4 1 40
2 1 0 4
10
20
30
40
0 0 0
1 0 0
0 1 0
2 0 0
$EndNodes
$Elements
2 3 1 12
1 1 1 1
11 10 20
2 1 2 2
5 10 20 30
12 10 20 40
$EndElements
"""

GMSH22_ZERO_AREA = """$MeshFormat
2.2 0 8
$EndMeshFormat
$Nodes
4
10 0 0 0
20 1 0 0
30 0 1 0
40 2 0 0
$EndNodes
$Elements
3
11 1 2 0 1 10 20
5 2 2 0 1 10 20 30
12 2 2 0 1 10 20 40
$EndElements
"""


@pytest.mark.parametrize("name,text,match", [
    ("plate.inp", ABAQUS_ZERO_AREA, r"element 9 \(nodes \[101, 102, 105\]\) has zero area"),
    ("plate41.msh", GMSH41_ZERO_AREA, r"element 12 \(nodes \[10, 20, 40\]\) has zero area"),
    ("plate22.msh", GMSH22_ZERO_AREA, r"element 12 \(nodes \[10, 20, 40\]\) has zero area"),
])
def test_mesh_errors_give_the_files_own_node_and_element_labels(tmp_path, name, text, match):
    path = tmp_path / name
    path.write_text(text)
    mesh = read_mesh(path)
    assert mesh.n_elements == 2
    with pytest.raises(MeshError, match=rf"mesh '{name}': {match}"):
        validate_mesh(mesh)


def test_a_huge_coordinate_is_named_and_a_repeated_element_header_is_read(tmp_path):
    """Found by corrupting mesh files at random: a coordinate of 1e308 overflowed in the validation
    (a ValueError from the node-distance search), and a repeated *ELEMENT line gave meshio an empty
    block that np.concatenate could not join (a ValueError)."""
    huge = tmp_path / "huge.inp"
    huge.write_text(ABAQUS_ZERO_AREA.replace("103, 0.0, 1.0, 0.0", "103, 0.0, 1e308, 0.0"))
    with pytest.raises(MeshError, match=r"node 103's coordinates .* must be at most 1e50 in magnitude"):
        validate_mesh(read_mesh(huge))
    repeated = tmp_path / "repeated.inp"
    repeated.write_text(ABAQUS_ZERO_AREA.replace("*ELEMENT, TYPE=S3, ELSET=SHELL\n", "*ELEMENT, TYPE=S3, ELSET=SHELL\n" * 2))
    assert read_mesh(repeated).n_elements == 2


def test_an_unused_node_is_named_by_its_abaqus_label(tmp_path):
    path = tmp_path / "unused.inp"
    path.write_text(ABAQUS_ZERO_AREA.replace("9, 101, 102, 105\n", ""))
    with pytest.raises(MeshError, match="node 105 is used by no element"):
        validate_mesh(read_mesh(path))


def test_a_triangle_folded_over_its_neighbour_is_refused_with_its_label():
    mesh = generators.rectangular_plate(1.0, N=8, pattern="right", distortion=0.45, seed=0)   # folds one
    with pytest.raises(MeshError, match=r"element 27 \(0-based\) is folded over its neighbour element 28 "
                                        r"\(0-based\): their normals differ by 180 degrees"):
        validate_mesh(mesh)
    validate_mesh(generators.box_beam(1.0, 0.5, 4.0, N=8))   # a real 90-degree fold is not refused


@pytest.mark.parametrize("card,match", [
    ("*NGEN, NSET=EDGE\n1, 4, 1\n", r"\*NGEN makes or moves nodes or elements, which meshio does not do"),
    ("*SYSTEM\n0., 0., 1.\n", r"\*SYSTEM makes or moves nodes"),
    (None, r"'\*NODE, SYSTEM=C' gives its nodes in a cylindrical or spherical system"),
])
def test_abaqus_node_generation_and_local_systems_are_refused(tmp_path, card, match):
    """meshio carries out none of these: the nodes they make were missing, or came in at the wrong
    place (cylindrical coordinates read as Cartesian), in silence."""
    path = tmp_path / "generated.inp"
    text = ABAQUS_ZERO_AREA.replace("*NODE\n", "*NODE, SYSTEM=C\n") if card is None else \
        ABAQUS_ZERO_AREA.replace("*ELEMENT", card + "*ELEMENT", 1)
    path.write_text(text)
    with pytest.raises(MeshError, match=match):
        read_mesh(path)


@pytest.mark.parametrize("line,changed,match", [
    (5, "1 25 1 25", r"its \$Nodes section declares 1000000000 entries but holds 52 lines: the count is corrupt"),
    (7, "1", r"node tag 1000000000 among 25 nodes; meshio maps the tags through an array that long \(7.5 GiB\)"),
])
def test_gmsh_counts_and_tags_meshio_would_take_all_memory_for_are_refused(tmp_path, line, changed, match):
    """meshio sizes its arrays by a file's counts and its largest node tag: before, a count or a tag
    of 1e9 in a 4.1 file of 25 nodes took 7.8 to 24 GB, and the process was killed."""
    path, plate = tmp_path / "plate41.msh", generators.rectangular_plate(N=4)
    meshio.write_points_cells(path, plate.nodes, [("triangle", plate.triangles)], file_format="gmsh", binary=False)
    lines = path.read_text().splitlines()
    assert lines[line - 1] == changed
    lines[line - 1] = changed.replace("25", "1000000000", 1) if line == 5 else "1000000000"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(MeshError, match=match):
        read_mesh(path)


@pytest.mark.parametrize("fmt,where,match", [
    ("gmsh", "total", r"declares 1000000000 entries of at least 32 bytes but 1931 bytes are left"),
    ("gmsh", "tag", r"node tag 1000000000 among 25 nodes"),
    ("gmsh22", "total", r"declares 1000000000 entries of at least 28 bytes but 1519 bytes are left"),
])
def test_binary_gmsh_counts_and_tags_meshio_would_take_all_memory_for_are_refused(tmp_path, fmt, where, match):
    path, plate = tmp_path / "plate.msh", generators.rectangular_plate(N=4)
    meshio.write_points_cells(path, plate.nodes, [("triangle", plate.triangles)], file_format=fmt, binary=True)
    data = bytearray(path.read_bytes())
    start = data.index(b"$Nodes\n") + len(b"$Nodes\n")
    if fmt == "gmsh22":
        data = data.replace(b"$Nodes\n25\n", b"$Nodes\n1000000000\n")
    else:   # the total after the block count; the first tag after the 4 header words and a block header
        at = start + (8 if where == "total" else 4 * 8 + 12 + 8)
        data[at:at + 8] = np.array([10**9], "<u8").tobytes()
    path.write_bytes(bytes(data))
    with pytest.raises(MeshError, match=match):
        read_mesh(path)
