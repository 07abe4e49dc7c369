"""Point masses a shell carries ([bodies.NAME.masses.MASS]): their rigid-body inertia, gravity, modes
against a beam with a tip mass, reduced bodies, and the scenes that are refused."""
import re

import numpy as np
import pytest
from scipy.optimize import brentq

from shellbody.analysis.discretize import body_operators
from shellbody.analysis.modes import solve_modes
from shellbody.analysis.static import solve_static
from shellbody.errors import SceneError, ShellbodyWarning
from shellbody.reduction.reduced_body import reduce_shell
from shellbody.rigid_motion import rigid_body_modes, skew
from shellbody.scene.loader import load_scene, shipped_scene

STRIP = shipped_scene("two_material_strip").read_text().replace(
    '[bodies.strip.material]\ndefault = "aluminium"\nroot = "steel"', 'material = "steel"')
L, B, T, RHO, E = 2.0, 0.2, 0.01, 7850.0, 2.0e11
TIP_MASS = '''
[bodies.strip.masses.motor]
set = "u1"
mass = 12.0
'''


def scene(tmp_path, extra: str = TIP_MASS, name: str = "strip.toml", edit=lambda text: text):
    path = tmp_path / name
    path.write_text(edit(STRIP.replace("[bodies.strip.mesh]", extra + "\n[bodies.strip.mesh]")))
    return load_scene(path)


OFFSET = '''
[bodies.strip.masses.box]
box = { min = [0.9, -1.0, -1.0], max = [1.3, 1.0, 1.0] }
mass = 5.0
point = [1.1, 0.05, 0.3]
inertia = [[0.4, 0.05, 0.0], [0.05, 0.3, 0.02], [0.0, 0.02, 0.2]]
'''


def test_a_point_mass_moves_rigidly_with_the_shell(tmp_path):
    """R^T M R, R the six rigid motions about the origin, is the shell's rigid-body mass plus the
    point mass's: m [[I, -skew(d)], [skew(d), J/m + |d|^2 I - d d^T]], d = p - o, to round-off."""
    with_mass, bare = scene(tmp_path, OFFSET).bodies["strip"], scene(tmp_path, "", "bare.toml").bodies["strip"]
    origin = np.zeros(3)
    R = rigid_body_modes(with_mass.mesh.nodes, origin)
    added = R.T @ body_operators(with_mass).mass_matrix() @ R - R.T @ body_operators(bare).mass_matrix() @ R
    m, d, J = 5.0, np.array([1.1, 0.05, 0.3]), np.array([[0.4, 0.05, 0.0], [0.05, 0.3, 0.02], [0.0, 0.02, 0.2]])
    exact = np.block([[m * np.eye(3), -m * skew(d)], [m * skew(d), J + m * (d @ d * np.eye(3) - np.outer(d, d))]])
    assert np.abs(added - exact).max() < 1e-12 * np.abs(exact).max()


@pytest.mark.parametrize("extra,carriers", [
    ('[bodies.strip.masses.m]\nnear = [2.0, 0.0, 0.0]\nmass = 1.0\ninertia = [0.1, 0.2, 0.3]', "(1 node, 4 with"),
    ('[bodies.strip.masses.m]\nnear = [2.0, 0.0, 0.0]\nmass = 1.0\npoint = [2.0, 0.0, 0.1]', "(1 node, 4 with"),
    ('[bodies.strip.masses.m]\nset = "u1"\nmass = 1.0\npoint = [2.0, 0.1, 0.1]', "(3 nodes, 6 with"),
])
def test_a_mass_its_nodes_cannot_turn_is_spread_over_their_neighbours_and_moves_rigidly(tmp_path, extra, carriers):
    """One node, or the tip edge's line of nodes, cannot carry an inertia or an offset point: the mass
    is carried by them and their neighbours, warned of, and a rigid motion still moves it rigidly."""
    with pytest.warns(ShellbodyWarning, match=r"'bodies.strip.masses': m " + re.escape(carriers)):
        body = scene(tmp_path, extra).bodies["strip"]
    bare = scene(tmp_path, "", "bare.toml").bodies["strip"]
    (m,) = body.masses
    R = rigid_body_modes(body.mesh.nodes, np.zeros(3))
    added = R.T @ body_operators(body).mass_matrix() @ R - R.T @ body_operators(bare).mass_matrix() @ R
    d = m.point
    exact = np.block([[m.mass * np.eye(3), -m.mass * skew(d)],
                      [m.mass * skew(d), m.inertia + m.mass * (d @ d * np.eye(3) - np.outer(d, d))]])
    assert np.abs(added - exact).max() < 1e-12 * np.abs(exact).max()


def test_gravity_on_a_tip_mass_is_its_weight_spread_over_the_nodes_that_carry_it(tmp_path):
    """The mass at its nodes' centroid: its weight m g on the three tip nodes, a third each."""
    gravity = '[[loads]]\ntype = "gravity"\nvalue = [0.0, 0.0, -9.81]\n'
    weight = '[[loads]]\ntype = "point"\nset = "u1"\nforce = [0.0, 0.0, %r]\n' % (-12.0 * 9.81 / 3)
    drop = lambda text: text.replace('[[loads]]\ntype = "point"\nset = "u1"\nforce = [0.0, 0.0, 10.0]\n', "")
    carried = solve_static(scene(tmp_path, TIP_MASS + gravity, edit=drop)).probes["tip"]
    loaded = solve_static(scene(tmp_path, gravity + weight, "loaded.toml", drop)).probes["tip"]
    assert carried == pytest.approx(loaded, rel=1e-12)


def cantilever_with_tip_mass(ratio: float) -> float:
    """beta L of the first bending mode of a clamped Euler-Bernoulli beam with a tip mass of
    ``ratio`` times its own: 1 + cos cosh + ratio beta L (cos sinh - sin cosh) = 0."""
    f = lambda x: 1 + np.cos(x) * np.cosh(x) + ratio * x * (np.cos(x) * np.sinh(x) - np.sin(x) * np.cosh(x))
    return brentq(f, 0.1, 1.875105)


@pytest.mark.parametrize("tip", [6.0, 31.4, 120.0])
def test_the_first_mode_with_a_tip_mass_is_the_beams(tmp_path, tip):
    """The strip's first bending frequency with a tip mass of 0.2, 1 and 3.8 times its own (N = 40,
    nu = 0) against the Euler-Bernoulli beam's: measured 4e-5, 2e-5 and 1e-5 below it (the bare
    strip 6e-5 below); left out, the tip mass would give 1.33 to 4.1 times the frequency."""
    s = scene(tmp_path, TIP_MASS.replace("mass = 12.0", f"mass = {tip}"), edit=lambda t: t.replace("N = 20", "N = 40"))
    first = solve_modes(s, s.bodies["strip"], 6).frequencies[0]
    beam = cantilever_with_tip_mass(tip / (RHO * B * T * L)) ** 2 / (2 * np.pi * L**2) * np.sqrt(E * B * T**3 / 12
                                                                                                    / (RHO * B * T))
    assert first == pytest.approx(beam, rel=1e-4)


def test_a_reduced_body_carries_its_point_masses(tmp_path):
    body = scene(tmp_path, OFFSET).bodies["strip"]
    red = reduce_shell(body.mesh, body.section, "ecss-mitc3", 4, masses=body.masses, use_cache=False)
    bare = reduce_shell(body.mesh, body.section, "ecss-mitc3", 4, use_cache=False)
    assert red.invariants.mass == pytest.approx(bare.invariants.mass + 5.0, rel=1e-12)
    assert red.invariants.mass == pytest.approx(body.mass, rel=1e-12)
    centre = (bare.invariants.mass * bare.origin + 5.0 * np.array([1.1, 0.05, 0.3])) / red.invariants.mass
    assert np.allclose(red.origin, centre, rtol=0, atol=1e-12)
    assert np.abs(red.invariants.S0).max() < 1e-10 * red.invariants.mass   # the origin is the centre of mass
    assert red.key != bare.key and red.omega2[0] < bare.omega2[0]


@pytest.mark.parametrize("extra,match", [
    ('[bodies.strip.masses.m]\nset = "u1"\nmass = -1.0', r"'bodies.strip.masses.m.mass' must be > 0"),
    ('[bodies.strip.masses.m]\nset = "u1"\nmass = 1.0\ninertia = [1.0, -1.0, 1.0]',
     r"'bodies.strip.masses.m.inertia' must be three non-negative principal moments"),
    ('[bodies.strip.masses.m]\nbox = { min = [0.9, -1.0, -1.0], max = [1.3, 1.0, 1.0] }\nmass = 1.0\n'
     'point = [1000.0, 0.0, 0.0]', r"'bodies.strip.masses.m.point' is 999 from the mass's nearest node"),
    ('[bodies.strip.masses.m]\nmass = 1.0', r"selection 'bodies.strip.masses.m' needs exactly one of"),
])
def test_bad_point_masses_are_refused_naming_the_key(tmp_path, extra, match):
    with pytest.raises(SceneError, match=match):
        scene(tmp_path, extra)


def test_the_shipped_tip_mass_strip_reports_its_mass_and_the_beams_frequency(capsys, tmp_path, monkeypatch):
    import json

    from conftest import run_cli

    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))
    code, out, err = run_cli(capsys, "modes", "tip_mass_strip", "--out", str(tmp_path / "out"), "--json")
    assert code == 0, err
    first, mass = json.loads(out)["frequencies_hz"][0], json.loads(out)["mass"]
    assert mass["total"] == pytest.approx(62.8, rel=1e-12) and mass["point_masses"] == 31.4
    assert mass["centre_of_mass"] == pytest.approx([1.5, 0.1, 0.0], abs=1e-12)
    beam = cantilever_with_tip_mass(31.4 / (RHO * B * T * L)) ** 2 / (2 * np.pi * L**2) * np.sqrt(E * T**2 / 12 / RHO)
    assert first == pytest.approx(beam, rel=1e-4)   # measured 2e-5 below it at the scene's N = 20
    code, out, err = run_cli(capsys, "modes", "tip_mass_strip", "--out", str(tmp_path / "out"))
    assert "body 'strip': mass 62.8 kg (shell 31.4, point masses 31.4), centre of mass (1.5, 0.1, 0)" in out


def strip_bdf(tmp_path, cards: str, masses: str = 'masses = "mesh"\n'):
    """The strip as a Nastran file (grid ids 1.., CTRIA3, a PSHELL and MAT1) with ``cards`` added,
    and its scene with ``masses`` in the body table."""
    mesh = scene(tmp_path, "", "bare.toml").bodies["strip"].mesh
    lines = ["BEGIN BULK", "PSHELL,1,1,.01,1", "MAT1,1,2.0e11,,0.,7850."]
    lines += [f"GRID,{i + 1},,{x!r},{y!r},{z!r}" for i, (x, y, z) in enumerate(mesh.nodes.tolist())]
    lines += [f"CTRIA3,{e + 1},1,{a + 1},{b + 1},{c + 1}" for e, (a, b, c) in enumerate(mesh.triangles.tolist())]
    (tmp_path / "strip.bdf").write_text("\n".join(lines) + "\n" + cards + "ENDDATA\n")
    edges = "u0 = { plane = { point = [0.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0] } }\n" \
            "u1 = { plane = { point = [2.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0] } }\n"
    assert 'thickness = 0.01\n' in STRIP and 'material = "steel"' in STRIP
    text = STRIP.replace('thickness = 0.01\n', 'thickness = "mesh"\n' + masses).replace('material = "steel"',
                                                                                     'material = "mesh"')
    text = text[:text.index("[bodies.strip.mesh]")] + '[bodies.strip.mesh]\nfile = "strip.bdf"\n\n' \
        "[bodies.strip.sets]\n" + edges + text[text.index("[[supports]]"):]
    (tmp_path / "from_file.toml").write_text(text)
    return tmp_path / "from_file.toml", mesh


def free_field(name: str, fields: list) -> str:
    """A free-field card, eight data fields a line (the tenth field of a line marks its continuation)."""
    text = [str(f) for f in fields]
    return "\n".join((name if k == 0 else "") + "," + ",".join(text[k:k + 8]) for k in range(0, len(text), 8)) + "\n"


def tip_grids(mesh) -> list[int]:
    return [int(i) + 1 for i in np.flatnonzero(np.isclose(mesh.nodes[:, 0], 2.0))]


def strip_with_tip_cards(tmp_path, cards_of, masses: str = 'masses = "mesh"\n'):
    """:func:`strip_bdf` with the cards ``cards_of`` makes of the tip grids' ids."""
    _, mesh = strip_bdf(tmp_path, "")
    return strip_bdf(tmp_path, cards_of(tip_grids(mesh)), masses)[0]


def assert_the_scenes_pad_mass(tmp_path, from_file, name: str) -> None:
    """``from_file`` carries one mass, ``name``, which is the scene's 5 kg at (1.9, 0.15, 0.3) with
    OFFSET's inertia, carried by the nodes of the last 0.4 m: the same mesh and mass matrix."""
    box = OFFSET.replace("min = [0.9, -1.0, -1.0], max = [1.3, 1.0, 1.0]", "min = [1.6, -1.0, -1.0], max = [2.1, 1.0, 1.0]") \
        .replace("point = [1.1, 0.05, 0.3]", "point = [1.9, 0.15, 0.3]")
    own = scene(tmp_path, box).bodies["strip"]
    assert from_file.mesh.n_nodes == own.mesh.n_nodes and [m.name for m in from_file.masses] == [name]
    a, b = body_operators(from_file).mass_matrix(), body_operators(own).mass_matrix()
    assert abs(a - b).max() < 1e-12 * abs(b).max()


def test_a_conm2_on_an_rbe3_is_the_scenes_point_mass_of_the_same_numbers(tmp_path):
    """CONM2 on grid 900 off the shell, offset (0.1, 0.05, 0.3) and the inertia's negative products,
    carried by an RBE3 of weight 1 on components 123 over the nodes of the last 0.4 m: the mass
    matrix of the scene's own mass of those numbers, and grid 900 is no node of the mesh."""
    _, mesh = strip_bdf(tmp_path, "")
    nodes = [int(i) + 1 for i in np.flatnonzero(mesh.nodes[:, 0] >= 1.6 - 1e-9)]
    rbe3 = free_field("RBE3", [7, "", 900, 123, "1.0", 123, *nodes])
    conm2 = "CONM2,5,900,,5.0,0.1,0.05,0.3\n,0.4,-0.05,0.3,0.,-0.02,0.2\n"
    path, _ = strip_bdf(tmp_path, "GRID,900,,1.8,0.1,0.0\n" + rbe3 + conm2)
    assert_the_scenes_pad_mass(tmp_path, load_scene(path).bodies["strip"], "CONM2 5")


def test_conm2_offsets_in_a_cylindrical_system_and_the_basic_one(tmp_path):
    """CID = 3, a cylindrical system about the global z axis: the offset (0.1, 0, 0) is along the
    radius through the grid (2.0, 0.1, 0.0); CID = -1: X1 to X3 are the point itself; CID = 8, a
    rectangular system turned 90 degrees about z, turns the offset and the inertia.  On one grid,
    the offset ones are spread over it and its neighbours, and said."""
    _, mesh = strip_bdf(tmp_path, "")
    tip = tip_grids(mesh)[1]                                           # (2.0, 0.1, 0.0)
    cards = "CORD2C,3,0,0.,0.,0.,0.,0.,1.\n,1.,0.,0.\n" + f"CONM2,5,{tip},3,2.0,0.1,0.,0.\nCONM2,6,{tip},-1,3.0,2.0,0.1,0.\n" \
        + "CORD2R,8,0,0.,0.,0.,0.,0.,1.\n,0.,1.,0.\n" + f"CONM2,7,{tip},8,1.0,0.1,0.,0.\n,0.4,,0.3,,,0.2\n"
    path, _ = strip_bdf(tmp_path, cards)
    masses = read_mesh_masses(tmp_path / "strip.bdf")
    radial = np.array([2.0, 0.1, 0.0]) / np.hypot(2.0, 0.1)
    np.testing.assert_allclose(masses["CONM2 5"].point, np.array([2.0, 0.1, 0.0]) + 0.1 * radial, atol=1e-14)
    np.testing.assert_allclose(masses["CONM2 6"].point, [2.0, 0.1, 0.0], atol=1e-14)
    np.testing.assert_allclose(masses["CONM2 7"].point, [2.0, 0.2, 0.0], atol=1e-14)   # system 8's x is y
    np.testing.assert_allclose(masses["CONM2 7"].inertia, np.diag([0.3, 0.4, 0.2]), atol=1e-14)
    with pytest.warns(ShellbodyWarning, match=r"'bodies.strip.masses': CONM2 5 \(1 node, 4 with their neighbours\), "
                                              r"CONM2 7 \(1 node, 4 with their neighbours\): these point masses have an "
                                              r"offset point or an inertia"):
        body = load_scene(path).bodies["strip"]
    assert [len(m.nodes) for m in body.masses] == [4, 1, 4]   # CONM2 6 has neither


def read_mesh_masses(path) -> dict:
    from shellbody.mesh.io import read_mesh

    return {m.name: m for m in read_mesh(path).point_masses}


def test_a_files_masses_left_out_of_the_scene_are_warned_of(tmp_path):
    path = strip_with_tip_cards(tmp_path, lambda tip: f"CONM2,5,{tip[0]},,2.0\n", masses="")
    with pytest.warns(ShellbodyWarning, match=r"mesh 'strip.bdf' gives 1 point masses \(CONM2 5; 2 in all\) that "
                                              r"'bodies.strip.masses' leaves out: masses = \"mesh\" takes them"):
        load_scene(path)


def test_rigid_elements_carried_otherwise_than_an_rbe3_of_equal_weights_are_warned_of(tmp_path):
    path = strip_with_tip_cards(tmp_path, lambda tip: "GRID,900,,2.0,0.1,0.0\nGRID,901,,2.0,0.1,0.0\n"
                                f"RBE2,8,900,123456,{tip[0]},{tip[1]},{tip[2]}\nCONM2,5,900,,2.0\n"
                                f"RBE3,9,,901,123,1.0,123,{tip[0]},{tip[1]}\n,2.0,123,{tip[2]}\nCONM2,6,901,,1.0\n")
    with pytest.warns(ShellbodyWarning, match=r"RBE2 8 \(.*\) ties its grids rigidly, which also stiffens the shell "
                                              r"there; RBE3 9 \(.*\) has weights \[1.0, 2.0\]"):
        body = load_scene(path).bodies["strip"]
    assert [(m.name, len(m.nodes)) for m in body.masses] == [("CONM2 5", 3), ("CONM2 6", 3)]


@pytest.mark.parametrize("cards,match", [
    ("GRID,900,,2.5,0.1,0.0\nCONM2,5,900,,2.0\n",
     r"CONM2 5 at .* is on GRID 900, which is on no shell element, and no RBE3 or RBE2 ties it to shell grids"),
    ("GRID,900,,2.5,0.1,0.0\nGRID,901,,2.6,0.1,0.0\nRBE3,9,,900,123,1.0,123,901,1,2\nCONM2,5,900,,2.0\n",
     r"CONM2 5 at .* is carried through RBE3 9 by GRID 901, which is on no shell element"),
    ("CONM2,5,1,,-2.0\n", r"CONM2 5 at .* has mass -2: it must be > 0 \(or 0 with an inertia\)"),
    ("CONM2,5,1,4,2.0\n", r"CONM2 5 \(.*\) is given in coordinate system 4, which no CORD1R/C/S or CORD2R/C/S card"),
])
def test_conm2_cards_shellbody_cannot_carry_are_refused(tmp_path, cards, match):
    path, _ = strip_bdf(tmp_path, cards)
    with pytest.raises(SceneError, match=match):
        load_scene(path)


def strip_inp(tmp_path, cards: str, masses: str = 'masses = "mesh"\n'):
    """The strip as an Abaqus input (node labels 1..) with ``cards`` added, and its scene with
    ``masses`` in the body table."""
    import meshio

    mesh = scene(tmp_path, "", "bare.toml").bodies["strip"].mesh
    meshio.write(tmp_path / "strip.inp", meshio.Mesh(mesh.nodes, [("triangle", mesh.triangles)]), file_format="abaqus")
    (tmp_path / "strip.inp").write_text((tmp_path / "strip.inp").read_text().replace("R3D3", "S3") + cards)
    bdf, _ = strip_bdf(tmp_path, "", masses)
    text = bdf.read_text().replace('file = "strip.bdf"', 'file = "strip.inp"')
    text = text.replace('material = "mesh"', 'material = "steel"').replace('thickness = "mesh"', "thickness = 0.01")
    path = tmp_path / "from_inp.toml"
    path.write_text(text)
    return path, mesh


def test_abaqus_mass_elements_are_the_scenes_point_masses_on_their_nodes(tmp_path):
    """A MASS element of 10 kg on each tip node (one set, and one by an *Elset) gives the scene's
    masses of 10 kg at those nodes, to the bit."""
    _, mesh = strip_inp(tmp_path, "")
    tip = tip_grids(mesh)
    cards = (f"*Element, type=MASS, elset=TIPS\n9001, {tip[0]}\n9002, {tip[1]}\n*Element, type=MASS\n9003, {tip[2]}\n"
             "*Elset, elset=LAST\n9003\n*Mass, elset=TIPS\n10.,\n*Mass, elset=LAST\n10.\n")
    path, _ = strip_inp(tmp_path, cards)
    from_file = load_scene(path).bodies["strip"]
    own = "".join(f"[bodies.strip.masses.m{g}]\nnear = {mesh.nodes[g - 1].tolist()}\nmass = 10.0\n" for g in tip)
    scene_body = scene(tmp_path, own).bodies["strip"]
    assert sorted(m.name for m in from_file.masses) == [f"mass on node {g}" for g in sorted(tip)]
    a, b = body_operators(from_file).mass_matrix(), body_operators(scene_body).mass_matrix()
    assert abs(a - b).max() == 0.0


@pytest.mark.parametrize("cards,match", [
    ("*Element, type=MASS, elset=M\n9001, 5\n*Mass, elset=M, type=ANISOTROPIC\n1., 2., 3.\n",
     r"gives element set 'M' an anisotropic mass or a local orientation"),
    ("*Element, type=MASS, elset=M\n9001, 999\n*Mass, elset=M\n1.\n",
     r"MASS element 9001 is on node 999, which is no node of the shell's mesh"),
    ("*Mass, elset=NONE\n1.\n", r"names element set 'NONE', which holds no MASS element"),
    ("", r"'bodies.strip.masses' is \"mesh\", but mesh 'strip.inp' gives no point mass"),
])
def test_abaqus_masses_shellbody_cannot_carry_are_refused(tmp_path, cards, match):
    path, _ = strip_inp(tmp_path, cards)
    with pytest.raises(SceneError, match=match):
        load_scene(path)


def test_a_files_mass_of_an_indefinite_inertia_is_refused(tmp_path):
    _, mesh = strip_bdf(tmp_path, "")
    nodes = [int(i) + 1 for i in np.flatnonzero(mesh.nodes[:, 0] >= 1.6 - 1e-9)]
    cards = "GRID,900,,1.8,0.1,0.0\n" + free_field("RBE3", [7, "", 900, 123, "1.0", 123, *nodes]) \
        + "CONM2,5,900,,5.0\n,0.1,0.5,0.1,,,0.1\n"   # I21 = 0.5 > I11, I22: not an inertia
    path, _ = strip_bdf(tmp_path, cards)
    with pytest.raises(SceneError, match=r"but CONM2 5 at .* has the inertia .* which is not positive semi-definite"):
        load_scene(path)


def strip_assembly(tmp_path, assembly: str):
    """The strip as Abaqus/CAE writes it: a part, one instance of it, and ``assembly`` added to the
    assembly (reference points, couplings, masses); its scene takes the file's masses."""
    path, mesh = strip_inp(tmp_path, "")
    text = (tmp_path / "strip.inp").read_text()
    (tmp_path / "strip.inp").write_text("*Part, name=STRIP\n" + text + "*End Part\n*Assembly, name=A\n"
                                        "*Instance, name=STRIP-1, part=STRIP\n*End Instance\n" + assembly
                                        + "*End Assembly\n")
    return path, mesh


def test_a_cae_point_mass_on_a_coupled_reference_point_is_the_scenes(tmp_path):
    """Abaqus/CAE's point mass: a MASS and a ROTARYI element on a reference point that a distributing
    coupling ties to a node set of the last 0.4 m; the scene's mass of those numbers, to round-off."""
    _, mesh = strip_inp(tmp_path, "")
    nodes = [int(i) + 1 for i in np.flatnonzero(mesh.nodes[:, 0] >= 1.6 - 1e-9)]
    assembly = ("*Node\n1, 1.9, 0.15, 0.3\n*Nset, nset=RP\n1,\n*Nset, nset=PAD, instance=STRIP-1\n"
                + ", ".join(map(str, nodes)) + "\n*Surface, type=NODE, name=PAD_CNS_, internal\nPAD, 1.\n"
                "*Coupling, constraint name=MOUNT, ref node=RP, surface=PAD_CNS_\n*Distributing, weighting "
                "method=UNIFORM\n*Element, type=MASS, elset=PM\n2, 1\n*Mass, elset=PM\n5.,\n*Element, type=ROTARYI, "
                "elset=PR\n3, 1\n*Rotary Inertia, elset=PR\n0.4, 0.3, 0.2, 0.05, 0., 0.02\n")
    path, _ = strip_assembly(tmp_path, assembly)
    assert_the_scenes_pad_mass(tmp_path, load_scene(path).bodies["strip"], "mass of coupling MOUNT")


@pytest.mark.parametrize("assembly,match", [
    ("*Node\n1, 1.9, 0.15, 0.3\n*Element, type=MASS, elset=PM\n2, 1\n*Mass, elset=PM\n5.,\n",
     r"MASS element 2 is on the reference point 1, which no \*Coupling ties to the shell"),
    ("*Node\n1, 1.9, 0.15, 0.3\n*Surface, name=S\nE, SPOS\n*Coupling, constraint name=C, ref node=1, surface=S\n"
     "*Distributing\n*Element, type=MASS, elset=PM\n2, 1\n*Mass, elset=PM\n5.,\n",
     r"coupling 'C' of MASS element 2 ties its reference node to the element-based surface of '\*Surface, name=S'"),
    ("*Element, type=MASS, elset=PM\n2, 77\n*Mass, elset=PM\n5.,\n",
     r"MASS element 2 is on node 77, which is neither a node of instance 'STRIP-1' nor a reference point"),
])
def test_cae_masses_shellbody_cannot_carry_are_refused(tmp_path, assembly, match):
    path, _ = strip_assembly(tmp_path, assembly)
    with pytest.raises(SceneError, match=match):
        load_scene(path)


def test_a_cae_point_mass_on_a_shell_node_and_a_kinematic_coupling(tmp_path):
    """A MASS element of the assembly on the instance's node (STRIP-1.5); a kinematic coupling is
    carried as a distributing one and warned of."""
    assembly = ("*Node\n1, 2.0, 0.1, 0.0\n*Nset, nset=TIP, instance=STRIP-1\n61, 62, 63\n*Surface, type=NODE, "
                "name=T\nTIP, 1.\n*Coupling, constraint name=K, ref node=1, surface=T\n*Kinematic\n"
                "*Element, type=MASS, elset=PM\n2, 1\n3, STRIP-1.5\n*Mass, elset=PM\n5.,\n")
    path, _ = strip_assembly(tmp_path, assembly)
    with pytest.warns(ShellbodyWarning, match=r"kinematic couplings \['K'\] tie their reference points rigidly"):
        masses = load_scene(path).bodies["strip"].masses
    assert sorted((m.name, len(m.nodes)) for m in masses) == [("mass of coupling K", 3), ("mass on node 5", 1)]


def test_a_flat_files_point_mass_on_a_coupled_reference_node_is_the_scenes(tmp_path):
    """The input written without parts and assembly (what Abaqus/CAE's 'Do not use parts and
    assemblies' writes): the reference node is among the file's nodes and is no node of the mesh."""
    _, mesh = strip_inp(tmp_path, "")
    nodes = [int(i) + 1 for i in np.flatnonzero(mesh.nodes[:, 0] >= 1.6 - 1e-9)]
    cards = ("*Node\n9001, 1.9, 0.15, 0.3\n*Nset, nset=RP\n9001\n*Nset, nset=PAD\n" + ", ".join(map(str, nodes))
             + "\n*Surface, type=NODE, name=S\nPAD, 1.\n*Coupling, constraint name=MOUNT, ref node=RP, surface=S\n"
             "*Distributing, weighting method=UNIFORM\n*Element, type=MASS, elset=PM\n9002, 9001\n*Mass, elset=PM\n"
             "5.,\n*Element, type=ROTARYI, elset=PR\n9003, 9001\n*Rotary Inertia, elset=PR\n"
             "0.4, 0.3, 0.2, 0.05, 0., 0.02\n")
    path, _ = strip_inp(tmp_path, cards)
    assert_the_scenes_pad_mass(tmp_path, load_scene(path).bodies["strip"], "mass of coupling MOUNT")


def test_a_point_mass_on_too_many_nodes_is_refused(tmp_path):
    """A mass matrix that couples more than 1000 nodes' translations (a mass over 2000 nodes of a
    3721-node plate had 3.6e7 nonzeros against the shell's 1.3e5) is refused, with the way out."""
    extra = "[bodies.strip.masses.m]\nall = true\nmass = 1.0\n"
    with pytest.raises(SceneError, match=r"'bodies.strip.masses.m.mass' is carried by 1284 nodes, more than 1000: "
                                         r"its mass matrix would couple all their translations"):
        scene(tmp_path, extra, edit=lambda text: text.replace("N = 20", "N = 320").replace("M = 2", "M = 3"))
