"""The command line: outputs, and one-line errors that name the key (no traceback)."""
import json
import subprocess
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest

from conftest import run_cli as run
from shellbody.scene.loader import shipped_scene

SCORDELIS = shipped_scene("scordelis_lo").read_text()


def test_static_json_and_vtu(capsys, tmp_path):
    code, out, _ = run(capsys, "static", "scordelis_lo", "--mesh", "8", "--element", "mitc3", "--json",
                       "--out", str(tmp_path))
    assert code == 0
    res = json.loads(out)
    assert set(res) == {"strain_energy", "probes", "dofs", "seconds", "bodies", "masses"}
    assert set(res["masses"]["roof"]) == {"shell", "nonstructural", "point_masses", "total", "centre_of_mass"}
    assert res["dofs"] == 6 * 81
    assert res["probes"]["energy"] == pytest.approx(res["strain_energy"])
    vtu = meshio.read(tmp_path / "roof_static.vtu")
    assert vtu.point_data["displacement"].shape == (81, 3)
    for s in ("top", "middle", "bottom"):
        assert np.all(np.isfinite(vtu.cell_data[f"von_mises_{s}"][0]))
    w = vtu.point_data["displacement"][:, 2].min()
    assert w == pytest.approx(min(res["probes"]["deflection"], w))


def test_results_say_which_element_variant_was_used(capsys, tmp_path):
    """The published element unless a setting says otherwise, and the summary says which, in words and
    in --json; the strain transfer only for elements that smooth across facets."""
    variant = write_scene(tmp_path, SCORDELIS.replace('element = "ecss-mitc3"', 'element = "ecss-mitc3"\n'
                                                       'shear_stabilization = 0.1\nnodal_director = false'))
    code, out, _ = run(capsys, "static", variant, "--mesh", "4", "--out", str(tmp_path))
    assert code == 0 and ("body 'roof': ecss-mitc3 on 32 triangles; shear stabilisation alpha = 0.1, six DOFs and "
                          "eps_d = 0.01 at every node, projection strain transfer") in out
    code, out, _ = run(capsys, "static", "scordelis_lo", "--mesh", "4", "--element", "mitc3", "--out", str(tmp_path))
    assert ("body 'roof': mitc3 on 32 triangles; no shear stabilisation, nodal directors (eps_d = 0.01 at six-DOF "
            "nodes)\n") in out
    code, out, _ = run(capsys, "static", variant, "--mesh", "4", "--json", "--out", str(tmp_path))
    assert json.loads(out)["bodies"] == {"roof": {"element": "ecss-mitc3", "triangles": 32, "drilling": 0.01,
                                                  "shear_stabilization": 0.1, "nodal_director": False,
                                                  "strain_transfer": "projection"}}


def test_default_job_is_a_static_analysis_of_the_default_scene(capsys, tmp_path):
    code, out, _ = run(capsys, "--out", str(tmp_path))
    assert code == 0 and "Scordelis-Lo roof" in out and "deflection" in out


def test_modes_json_counts_rigid_modes(capsys, tmp_path):
    code, out, _ = run(capsys, "modes", "fv12_free_plate", "--count", "8", "--mesh", "8", "--json",
                       "--out", str(tmp_path))
    res = json.loads(out)
    assert code == 0 and res["rigid_modes"] == 6 and len(res["frequencies_hz"]) == 8
    assert res["frequencies_hz"][:6] == [0.0] * 6 and 1.5 < res["elastic_frequencies_hz"][0] < 1.8
    assert len(meshio.read(tmp_path / "plate_modes.vtu").point_data) == 8


def write_scene(tmp_path: Path, text: str) -> str:
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("edit,message", [
    (lambda s: s.replace("thickness = 0.25", "thikness = 0.25"), "'bodies.roof.thikness' a misspelling"),
    (lambda s: s.replace('element = "ecss-mitc3"', 'element = "ecss-mitc3"\ncolour = "red"'),
     "'bodies.roof.colour' is not a known key"),
    (lambda s: s.replace('material = "roof"', 'material = "steel"'), "undefined material 'steel'"),
    (lambda s: s.replace("thickness = 0.25", "thickness = -0.25"), "'bodies.roof.thickness' must be > 0"),
    (lambda s: s.replace("nu = 0.0", "nu = 0.5"), "'materials.roof.nu' must be in (-1, 0.5)"),
    (lambda s: s.replace('crown = { set = "v0" }', 'crown = { box = { min = [90, 90, 90], max = [99, 99, 99] } }'),
     "selection 'bodies.roof.sets.crown' selects no node"),
    (lambda s: s.replace('fix = ["uy", "uz"]', 'fix = ["uy"]'), "rigid-body motion"),
    (lambda s: s.replace('type = "surface"', 'type = "pressure"').replace("value = [0.0, 0.0, -90.0]",
                                                                          'value = "90*cos(2*theta)"'),
     "unknown name 'theta'"),
    (lambda s: s.replace('set = "diaphragm"', 'set = "nowhere"'), "'supports[0].set' names no selection"),
    (lambda s: s.replace('generator = "cylindrical_panel"', 'generator = "sphere"'), "'bodies.roof.mesh.generator'"),
    (lambda s: s + "\n[solver]\n", "'solver' is not a known key"),
    (lambda s: s.replace("radius = 25.0", "radius = -25.0"), "[bodies.roof.mesh] radius must be > 0, got -25.0"),
    (lambda s: s.replace("angle = 40.0", "angle = 400.0"), "[bodies.roof.mesh] angle must be in (0, 360) degrees"),
    (lambda s: s.replace("E = 4.32e8", "E = inf"), "'materials.roof.E' must be a finite number, got inf"),
    (lambda s: s.replace("value = [0.0, 0.0, -90.0]", "value = [0.0, 0.0, nan]"),
     "'loads[0].value' must be a list of 3 finite numbers"),
    (lambda s: s.replace('type = "surface"', 'type = "pressure"').replace("value = [0.0, 0.0, -90.0]",
                                                                          'value = "90/(x - 25)"'),
     "'loads[0].value': expression '90/(x - 25)' is inf at x = 25"),
    (lambda s: s.replace("[materials.roof]", "[materials.roof\n"), "not valid TOML"),
    # numbers whose powers overflow, and meshes no machine holds (tracebacks before)
    (lambda s: s.replace("radius = 25.0", "radius = 1e308"),
     "'bodies.roof.mesh.radius' must be at most 1e50 in magnitude (powers of it overflow double precision)"),
    (lambda s: s.replace("value = [0.0, 0.0, -90.0]", "value = [0.0, 0.0, -9e60]"),
     "'loads[0].value' must be at most 1e50 in magnitude"),
    (lambda s: s.replace("N = 16", "N = 9000000000"), "mesh density 9000000000 x 9000000000 makes 8.1e+19 cells"),
    (lambda s: s.replace('crown = { set = "v0" }', 'crown = { union = [["v0"]] }'),
     "'bodies.roof.sets.crown.union' must be a list of selection names"),
])
def test_bad_scenes_fail_with_a_message_naming_the_key(capsys, tmp_path, edit, message):
    code, out, err = run(capsys, "static", write_scene(tmp_path, edit(SCORDELIS)), "--out", str(tmp_path))
    assert code == 2 and out == ""
    assert err.startswith("shellbody: error:") and message in err and len(err.strip().splitlines()) == 1


def test_a_body_thicker_than_its_surface_is_wide_gets_a_warning(capsys, tmp_path):
    code, _, err = run(capsys, "static", write_scene(tmp_path, SCORDELIS.replace("thickness = 0.25", "thickness = 25.0")),
                       "--out", str(tmp_path))
    assert code == 0 and "'bodies.roof.thickness' = 25 is 1.2 times the square root of the mid-surface area" in err


def test_unknown_element_override_is_named(capsys):
    code, _, err = run(capsys, "static", "scordelis_lo", "--element", "quad4")
    assert code == 2 and "unknown element 'quad4'" in err


def test_bad_mesh_file_is_named(capsys, tmp_path):
    scene = SCORDELIS.replace('generator = "cylindrical_panel"\nradius = 25.0\nlength = 25.0\nangle = 40.0\nN = 16',
                              'file = "missing.msh"')
    code, _, err = run(capsys, "static", write_scene(tmp_path, scene))
    assert code == 2 and "missing.msh" in err and "does not exist" in err


def test_cli_error_exits_non_zero_without_traceback(tmp_path):
    bad = write_scene(tmp_path, SCORDELIS.replace("E = 4.32e8", "E = -1.0"))
    proc = subprocess.run([sys.executable, "-m", "shellbody.cli", "static", bad], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and "'materials.roof.E' must be > 0" in proc.stderr


def test_scene_with_a_gmsh_mesh_and_its_physical_groups(capsys, tmp_path):
    from shellbody.mesh.generators import rectangular_plate

    plate = rectangular_plate(1.0, 0.2, N=10, M=2)
    edge = plate.node_sets["u0"]
    meshio.write(tmp_path / "strip.msh", meshio.Mesh(
        plate.nodes, [("line", np.column_stack([edge[:-1], edge[1:]])), ("triangle", plate.triangles)],
        cell_data={"gmsh:physical": [np.full(len(edge) - 1, 1), np.full(plate.n_elements, 2)],
                   "gmsh:geometrical": [np.full(len(edge) - 1, 1), np.full(plate.n_elements, 2)]},
        field_data={"root": np.array([1, 1]), "strip": np.array([2, 2])}), file_format="gmsh22", binary=False)
    scene = tmp_path / "strip.toml"
    scene.write_text("""
[materials.steel]
E = 2.0e11
nu = 0.0
[bodies.strip]
material = "steel"
thickness = 0.01
element = "mitc3"
mesh = { file = "strip.msh" }
[[supports]]
set = "root"
fix = "all"
[[loads]]
type = "surface"
value = [0.0, 0.0, -100.0]
elements = "strip"
[probes.tip]
type = "displacement"
at = [1.0, 0.1, 0.0]
component = "uz"
""")
    code, out, err = run(capsys, "static", str(scene), "--json", "--out", str(tmp_path))
    assert code == 0, err
    tip = json.loads(out)["probes"]["tip"]
    # cantilever under uniform load q b: w = q b L^4 / (8 E I) plus shear, I = b t^3 / 12
    w_beam = 100.0 * 0.2 / (8 * 2.0e11 * 0.2 * 0.01**3 / 12)
    assert tip == pytest.approx(-w_beam, rel=0.02)


def test_a_negative_poissons_ratio_is_accepted_and_gives_the_plate_its_deflection(capsys, tmp_path):
    # Navier: the centre deflection of the simply supported square plate, 4.062e-3 q a^4 / D, does not
    # depend on nu; E is chosen for D = 1 at nu = -0.5 as the shipped scene does at nu = 0.3
    text = shipped_scene("plate_simply_supported").read_text()
    path = tmp_path / "auxetic.toml"
    path.write_text(text.replace("E = 1.092e10\nnu = 0.3", "E = 9.0e9\nnu = -0.5"))
    deflections = []
    for scene in (shipped_scene("plate_simply_supported"), path):
        code, out, err = run(capsys, "static", str(scene), "--json", "--out", str(tmp_path / "out"))
        assert code == 0, err
        deflections.append(abs(next(iter(json.loads(out)["probes"].values()))))
    assert deflections[1] == pytest.approx(4.062e-3, rel=0.02)
    assert deflections[1] == pytest.approx(deflections[0], rel=0.01)


def test_a_terminal_sees_each_stage_as_it_starts(capsys, monkeypatch, tmp_path):
    """On a terminal (as the progress bars) the library's stages reach stderr with the seconds since the
    command began; with --json, or off a terminal, they do not; the handler is gone afterwards."""
    import logging
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)   # capsys's stderr, for this test
    code, out, err = run(capsys, "modes", "cylinder_free", "--mesh", "8", "--out", str(tmp_path))
    stages = [line.split(None, 3) for line in err.splitlines() if line.startswith("shellbody: ")]
    assert code == 0 and [words[2] for words in stages] == ["s"] * len(stages)
    seconds, messages = [float(words[1]) for words in stages], [words[3] for words in stages]
    assert seconds == sorted(seconds)
    for start in ("element operators: ecss-mitc3 on 128 triangles", "stiffness matrix", "mass matrix",
                  "factorising (modes of body 'shell')", "Lanczos (modes of body 'shell'): ", "writing "):
        assert any(m.startswith(start) for m in messages), start
    assert not logging.getLogger("shellbody").handlers
    code, out, err = run(capsys, "modes", "cylinder_free", "--mesh", "8", "--out", str(tmp_path), "--json")
    assert code == 0 and "factorising" not in err and json.loads(out)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False)
    code, out, err = run(capsys, "modes", "cylinder_free", "--mesh", "8", "--out", str(tmp_path))
    assert code == 0 and "factorising" not in err
