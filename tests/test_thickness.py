"""Thickness per region: [bodies.NAME.thickness] with a default and a thickness per element set or
node selection, for every element, in statics, mass, rigid motions and reduced bodies."""
import dataclasses

import numpy as np
import pytest

from shellbody.analysis.discretize import body_operators
from shellbody.analysis.static import solve_static
from shellbody.errors import SceneError
from shellbody.reduction.reduced_body import ReducedBody, reduce_shell
from shellbody.scene.loader import load_scene, shipped_scene

from conftest import check_mass_and_rigid_modes

E, B, L, T_ROOT, T_TIP, P = 2.0e11, 0.2, 2.0, 0.02, 0.01, 30.0   # P: three tip nodes of 10 N
STEPPED = shipped_scene("stepped_cantilever").read_text()
REGIONS = "[bodies.strip.thickness]\ndefault = 0.01\nroot = 0.02"
ELEMENTS = ["mitc3", "ecss-mitc3", "dsg3", "ns-fem", "mitc3+", "mitc3+-flat", "ecss-mitc3+"]
SMOOTHED = {"ecss-mitc3", "ecss-mitc3+"}


def scene_text(element="ecss-mitc3", thickness=REGIONS) -> str:
    return STEPPED.replace('element = "ecss-mitc3"', f'element = "{element}"').replace(REGIONS, thickness)


def scene(tmp_path, element="ecss-mitc3", thickness=REGIONS):
    path = tmp_path / f"{element}.toml"
    path.write_text(scene_text(element, thickness))
    return load_scene(path)


@pytest.mark.parametrize("element", ELEMENTS)
def test_a_stepped_cantilever_deflects_as_the_stepped_beam(tmp_path, element):
    """Tip load P on a strip 0.02 thick over its first metre and 0.01 over its second (nu = 0):
    P/(3E) (7/I_1 + 1/I_2) by the unit-load method, shear deformation 3e-5 of it.  Smoothing across
    the step, where the strains jump, had ECSS-MITC3 3.3% low at this mesh (N = 20), 1.7% at N = 40."""
    tip = solve_static(scene(tmp_path, element)).probes["tip"]
    I1, I2 = B * T_ROOT**3 / 12, B * T_TIP**3 / 12
    ratio = tip / (P / (3 * E) * ((L**3 - 1) / I1 + 1 / I2))
    assert ratio == pytest.approx(1.0, abs=5e-3)
    if element in SMOOTHED:
        assert ratio == pytest.approx(1.0, abs=5e-4)


def test_one_thickness_given_as_a_table_gives_the_numbers_of_the_plain_key(tmp_path):
    plain = solve_static(scene(tmp_path, thickness="thickness = 0.01")).probes["tip"]
    table = solve_static(scene(tmp_path, thickness=REGIONS.replace("root = 0.02", "root = 0.01"))).probes["tip"]
    assert table == plain


def test_mass_and_rigid_motions_of_a_shell_of_two_thicknesses(tmp_path):
    body = scene(tmp_path).bodies["strip"]
    thickness = body.section.element_thickness(body.mesh.n_elements)
    assert sorted(np.unique(thickness)) == [T_TIP, T_ROOT] and np.sum(thickness == T_ROOT) == 40
    for element in ELEMENTS:
        check_mass_and_rigid_modes(body_operators(scene(tmp_path, element).bodies["strip"]),
                                   7850.0 * B * (T_ROOT + T_TIP), element)


def test_a_reduced_body_of_two_thicknesses_comes_back_from_the_cache(tmp_path):
    body = scene(tmp_path).bodies["strip"]
    red = reduce_shell(body.mesh, body.section, "ecss-mitc3", 4, use_cache=False)
    red.save(tmp_path / "red.npz")
    back = ReducedBody.load(tmp_path / "red.npz")
    assert np.array_equal(back.section.thickness, red.section.thickness)
    assert np.array_equal(back.omega2, red.omega2) and red.omega2.min() > 0
    uniform = reduce_shell(body.mesh, scene(tmp_path, thickness="thickness = 0.01").bodies["strip"].section,
                           "ecss-mitc3", 4, use_cache=False)
    assert red.omega2[0] > uniform.omega2[0]   # the thicker root stiffens the first bending mode


@pytest.mark.parametrize("table,match", [
    ("default = 0.01\nflange = 0.02", r"'bodies.strip.thickness.flange' names no element set of mesh"),
    ("default = 0.01\nroot = -0.02", r"'bodies.strip.thickness.root' must be > 0"),
    ("root = 0.02", r"missing key 'bodies.strip.thickness.default'"),
    ("default = 0.01\nu1 = 0.03", r"'bodies.strip.thickness.u1' holds no whole element"),
    ("default = 0.01\nroot = 0.02\nu0 = 0.03", r"'bodies.strip.thickness.u0' holds no whole element"),
])
def test_bad_thickness_tables_are_named(tmp_path, table, match):
    with pytest.raises(SceneError, match=match):
        scene(tmp_path, thickness=f"[bodies.strip.thickness]\n{table}")


def test_regions_that_give_one_element_two_thicknesses_are_refused(tmp_path):
    text = scene_text("mitc3", REGIONS + "\nall_of_it = 0.03").replace(
        'root = { box', 'all_of_it = { all = true }\nroot = { box')
    path = tmp_path / "overlap.toml"
    path.write_text(text)
    with pytest.raises(SceneError, match=r"'bodies.strip.thickness.all_of_it' gives element \d+ \(0-based\) a "
                                         r"thickness 0.03, and 'root' gives it a thickness 0.02"):
        load_scene(path)


def test_the_vtu_files_carry_each_elements_thickness(capsys, tmp_path, monkeypatch):
    import meshio

    from conftest import run_cli

    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))
    path = tmp_path / "stepped.toml"
    path.write_text(STEPPED)
    code, out, err = run_cli(capsys, "static", str(path), "--out", str(tmp_path / "out"))
    assert code == 0, err
    cells = meshio.read(tmp_path / "out" / "strip_static.vtu").cell_data["thickness"][0]
    assert sorted(np.unique(cells)) == [T_TIP, T_ROOT] and np.sum(cells == T_ROOT) == 40


def stepped_inp(tmp_path, sections: str):
    """The stepped strip as an Abaqus file: the generator's mesh, element sets ROOT and TIP, and
    ``sections`` appended."""
    import meshio

    mesh = scene(tmp_path).bodies["strip"].mesh
    root = np.flatnonzero(mesh.nodes[mesh.triangles][:, :, 0].max(axis=1) <= 1.0 + 1e-9)
    tip = np.setdiff1d(np.arange(mesh.n_elements), root)
    path = tmp_path / "strip.inp"
    meshio.write(path, meshio.Mesh(mesh.nodes, [("triangle", mesh.triangles)],
                                   cell_sets={"ROOT": [root], "TIP": [tip]}), file_format="abaqus")
    path.write_text(path.read_text().replace("R3D3", "S3") + sections)
    edges = "u0 = { plane = { point = [0.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0] } }\n" \
            "u1 = { plane = { point = [2.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0] } }\n"
    text = scene_text(thickness='thickness = "mesh"')
    text = text[:text.index("[bodies.strip.mesh]")] + '[bodies.strip.mesh]\nfile = "strip.inp"\n\n' \
        "[bodies.strip.sets]\n" + edges + text[text.index("[[supports]]"):]
    (tmp_path / "from_file.toml").write_text(text)
    return tmp_path / "from_file.toml"


SECTIONS = "*Shell Section, elset=ROOT, material=STEEL\n0.02, 5\n*Shell Section, elset=TIP, material=STEEL\n0.01, 5\n"


def test_thickness_mesh_takes_the_abaqus_shell_sections(tmp_path):
    from_file = solve_static(load_scene(stepped_inp(tmp_path, SECTIONS))).probes["tip"]
    assert from_file == solve_static(scene(tmp_path)).probes["tip"]
    # a section shellbody cannot use does not stop a scene that gives the thickness itself
    path = stepped_inp(tmp_path, SECTIONS.replace("elset=TIP,", "elset=TIP, composite,"))
    path.write_text(path.read_text().replace('thickness = "mesh"', "thickness = 0.01"))
    assert load_scene(path).bodies["strip"].section.thickness == 0.01


@pytest.mark.parametrize("sections,match", [
    (SECTIONS.split("*Shell Section, elset=TIP")[0],
     r"is \"mesh\", but no shell section of mesh 'strip.inp' holds element \d+ \(40 elements without one\)"),
    (SECTIONS.replace("elset=TIP,", "elset=TOP,"), r"the shell section of element set 'TOP' names no element set"),
    (SECTIONS.replace("elset=TIP,", "elset=TIP, composite,"),
     r"the shell section of element set 'TIP' gives no one thickness \(a composite"),
    (SECTIONS.replace("0.01, 5", "-0.01, 5"), r"the shell section of element set 'TIP' has thickness -0.01"),
    ("", r"is \"mesh\", but mesh 'strip.inp' gives no thickness"),
    (SECTIONS.replace("elset=TIP,", "elset=TIP, nodal thickness,"),
     r"the shell section of element set 'TIP' gives no one thickness \(a composite section, a nodal-thickness one "
     r"without a thickness at every node of element \d+"),
    (SECTIONS.replace("elset=TIP,", "elset=TIP, nodal thickness,") + "*Nodal Thickness\nNOPE, 0.01\n",
     r"\*Nodal Thickness names 'NOPE', which is no node or node set"),
    (SECTIONS.replace("elset=TIP,", "elset=TIP, nodal thickness,") + "*Nodal Thickness\n3, -0.01\n",
     r"\*Nodal Thickness gives '3' the thickness -0.01, which must be > 0"),
])
def test_shell_sections_that_do_not_give_every_element_one_thickness_are_refused(tmp_path, sections, match):
    with pytest.raises(SceneError, match=match):
        load_scene(stepped_inp(tmp_path, sections))


def test_thickness_mesh_takes_the_nastran_pshell_cards(tmp_path):
    mesh = scene(tmp_path).bodies["strip"].mesh
    root = mesh.nodes[mesh.triangles][:, :, 0].max(axis=1) <= 1.0 + 1e-9
    lines = ["BEGIN BULK", "PSHELL,1,1,2.-2,1", "PSHELL,2,1,.01,1"]   # Nastran's exponent without E
    lines += [f"GRID,{i + 1},,{x!r},{y!r},{z!r}" for i, (x, y, z) in enumerate(mesh.nodes.tolist())]
    lines += [f"CTRIA3,{e + 1},{1 if r else 2},{a + 1},{b + 1},{c + 1}"
              for e, ((a, b, c), r) in enumerate(zip(mesh.triangles.tolist(), root))]
    (tmp_path / "strip.bdf").write_text("\n".join(lines + ["ENDDATA"]) + "\n")
    path = stepped_inp(tmp_path, SECTIONS)
    path.write_text(path.read_text().replace('file = "strip.inp"', 'file = "strip.bdf"'))
    from_file = load_scene(path)
    assert from_file.bodies["strip"].mesh.shell_sections == {"property_1": 0.02, "property_2": 0.01}
    assert solve_static(from_file).probes["tip"] == solve_static(scene(tmp_path)).probes["tip"]


def tapered(x):
    """The tapered strip's thickness, T_ROOT at the root to T_TIP at the tip."""
    return T_ROOT + (T_TIP - T_ROOT) * np.asarray(x) / L


def tapered_beam_tip() -> float:
    """Tip deflection of the tapered cantilever by the unit-load method, bending and shear:
    int_0^L P (L - x)^2 / (E I(x)) + P / (kappa G B t(x)) dx, kappa = 5/6, G = E/2 (nu = 0)."""
    from scipy.integrate import quad

    integrand = lambda x: P * (L - x) ** 2 / (E * B * tapered(x) ** 3 / 12) + P / (5 / 6 * E / 2 * B * tapered(x))
    return quad(integrand, 0.0, L, epsabs=0, epsrel=1e-13)[0]


def tapered_scene(tmp_path, kind: str, N: int, element: str):
    """The strip of N x 2 cells tapered by corner thicknesses: Nastran CTRIA3 T1 to T3, or an Abaqus
    nodal-thickness section with *Nodal Thickness."""
    import meshio

    path = stepped_inp(tmp_path, "")
    generated = tmp_path / "generated.toml"
    generated.write_text(STEPPED.replace("N = 20", f"N = {N}"))
    mesh = load_scene(generated).bodies["strip"].mesh
    t = tapered(mesh.nodes[:, 0]).tolist()
    if kind == "nastran":
        lines = ["BEGIN BULK", "PSHELL,1,1,.015,1"]   # T, which every element's corners override
        lines += [f"GRID,{i + 1},,{x!r},{y!r},{z!r}" for i, (x, y, z) in enumerate(mesh.nodes.tolist())]
        lines += [f"CTRIA3,{e + 1},1,{a + 1},{b + 1},{c + 1}\n,,0,{t[a]!r},{t[b]!r},{t[c]!r}"
                  for e, (a, b, c) in enumerate(mesh.triangles.tolist())]
        name = "strip.bdf"
        (tmp_path / name).write_text("\n".join(lines + ["ENDDATA"]) + "\n")
    else:
        name = "strip.inp"
        meshio.write(tmp_path / name, meshio.Mesh(mesh.nodes, [("triangle", mesh.triangles)],
                                                  cell_sets={"STRIP": [np.arange(mesh.n_elements)]}),
                     file_format="abaqus")
        nodal = "".join(f"{i + 1}, {v!r}\n" for i, v in enumerate(t))
        (tmp_path / name).write_text((tmp_path / name).read_text().replace("R3D3", "S3")
                                     + "*Shell Section, elset=STRIP, material=STEEL, nodal thickness\n0.015, 5\n"
                                     + "*Nodal Thickness\n" + nodal)
    path.write_text(path.read_text().replace('file = "strip.inp"', f'file = "{name}"')
                    .replace('element = "ecss-mitc3"', f'element = "{element}"'))
    return load_scene(path)


@pytest.mark.parametrize("element", ["mitc3", "ecss-mitc3"])
def test_corner_thicknesses_taper_the_strip_as_the_tapered_beam(tmp_path, element):
    """A strip tapered from 0.02 to 0.01 by its corner thicknesses: each triangle takes their mean,
    the thickness is one continuous part (so ECSS smooths across every edge), and the tip
    deflection converges to the tapered beam's (before, the corners were cut away and every
    element took the PSHELL's T = 0.015, 1.45 times as flexible).  Measured errors at N = 10, 20,
    40: MITC3 6.5e-4, 1.5e-4, 1.6e-5; ECSS-MITC3 5.4e-4, 2.1e-4, 9.4e-5.  Nastran corners and
    Abaqus nodal thickness give one answer."""
    reference, errors = tapered_beam_tip(), []
    for N in (10, 20, 40):
        nastran = tapered_scene(tmp_path, "nastran", N, element)
        assert np.unique(nastran.bodies["strip"].section.parts).tolist() == [0]
        tip = solve_static(nastran).probes["tip"]
        errors.append(abs(tip / reference - 1))
        if N == 20:
            abaqus = solve_static(tapered_scene(tmp_path, "abaqus", N, element)).probes["tip"]
            assert abaqus == pytest.approx(tip, rel=1e-12)
    assert errors[0] > errors[1] > errors[2] and errors[2] < errors[0] / 4 and errors[2] < 1.5e-4


def test_a_step_in_the_corner_thicknesses_splits_the_smoothing_parts():
    """Corners continuous over x < 1 and over x > 1, with a step of 0.002 at x = 1: two parts."""
    from shellbody.mesh import generators
    from shellbody.mesh.corner_thickness import continuous_parts

    mesh = generators.rectangular_plate(2.0, 0.2, N=20, M=2)
    at = mesh.nodes[mesh.triangles]
    right = at[:, :, 0].mean(axis=1) > 1.0
    corners = tapered(at[:, :, 0]) - 0.002 * right[:, None]
    parts = continuous_parts(mesh, corners)
    assert len(np.unique(parts)) == 2 and len(np.unique(parts[right])) == 1 and parts[right][0] != parts[0]
    assert len(np.unique(continuous_parts(mesh, tapered(at[:, :, 0])))) == 1


def test_a_tapered_reduced_body_keeps_its_smoothing_parts_through_the_cache(tmp_path):
    """The parts decide where ECSS smooths, so they are saved with the body and key its cache."""
    from shellbody.reduction.reduced_body import input_key

    body = tapered_scene(tmp_path, "nastran", 10, "ecss-mitc3").bodies["strip"]
    section, mesh = body.section, body.mesh
    red = reduce_shell(mesh, section, "ecss-mitc3", 3, use_cache=False)
    red.save(tmp_path / "red.npz")
    back = ReducedBody.load(tmp_path / "red.npz")
    assert np.array_equal(back.section.parts, section.parts) and np.array_equal(back.omega2, red.omega2)
    apart = dataclasses.replace(section, parts=np.arange(mesh.n_elements))
    assert input_key(mesh, apart, "ecss-mitc3", 3, "free", [], red.options) != \
        input_key(mesh, section, "ecss-mitc3", 3, "free", [], red.options)


def test_a_nodal_thickness_section_through_a_node_set_gives_the_stepped_strips_answer(tmp_path):
    """TIP's thickness from *Nodal Thickness on a node set (named in another case, as Abaqus allows)."""
    path = stepped_inp(tmp_path, "")
    labels = range(1, scene(tmp_path).bodies["strip"].mesh.n_nodes + 1)   # meshio numbers the nodes from 1
    nodal = SECTIONS.replace("elset=TIP,", "elset=TIP, nodal thickness,") + "*Nset, nset=TipNodes\n" \
        + "\n".join(map(str, labels)) + "\n*Nodal Thickness\ntipnodes, 0.01\n"
    (tmp_path / "strip.inp").write_text((tmp_path / "strip.inp").read_text() + nodal)
    nodal = solve_static(load_scene(path)).probes["tip"]
    assert nodal == pytest.approx(solve_static(scene(tmp_path)).probes["tip"], rel=1e-12)


def test_the_shipped_nastran_strip_is_the_tapered_strip(tmp_path):
    """`tapered_strip` brings the taper as a Nastran file would: grids in a cylindrical system,
    corner thicknesses, a MAT1 steel; it gives the generated tapered strip's deflection."""
    shipped = load_scene(shipped_scene("tapered_strip"))
    material = shipped.bodies["strip"].section.material
    assert (material.E, material.nu, material.rho) == (E, 0.0, 7850.0)
    tip = solve_static(shipped).probes["tip"]
    assert tip == pytest.approx(solve_static(tapered_scene(tmp_path, "nastran", 20, "ecss-mitc3")).probes["tip"],
                                rel=1e-9)
    assert tip / tapered_beam_tip() == pytest.approx(1.000211, abs=1e-6)   # docs/elements.md, N = 20
