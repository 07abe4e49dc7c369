"""A mesh file's rigid elements as interfaces (connector = "RBE2 401", "RBE3 7", "coupling MOUNT"):
their nodes, point and kind, the same as the scene's own interface; those the scene leaves out are
warned of, and those it cannot take refused."""
import numpy as np
import pytest

from shellbody.errors import SceneError, ShellbodyWarning
from shellbody.scene.loader import load_scene

from test_point_masses import free_field, strip_assembly, strip_bdf, strip_with_tip_cards, tip_grids


def with_interface(path, table: str):
    path.write_text(path.read_text().replace("[bodies.strip.sets]", table + "\n[bodies.strip.sets]"))
    return path


def test_an_rbe2_and_an_rbe3_are_the_scenes_own_interfaces(tmp_path):
    """An RBE2 from grid 900 (off the shell, 0.1 m beyond the tip) to the tip grids, and an RBE3 to
    grid 901 from the root grids: the rigid and average interfaces of the scene on those nodes and
    points; the two grids are no nodes of the mesh."""
    _, mesh = strip_bdf(tmp_path, "")
    tip, root = tip_grids(mesh), [int(i) + 1 for i in np.flatnonzero(np.isclose(mesh.nodes[:, 0], 0.0))]
    cards = "GRID,900,,2.1,0.1,0.0\nGRID,901,,-0.1,0.1,0.0\n" + free_field("RBE2", [401, 900, 123456, *tip]) \
        + free_field("RBE3", [7, "", 901, 123456, "1.0", 123, *root])
    path, _ = strip_bdf(tmp_path, cards, masses="")
    with_interface(path, '[bodies.strip.interfaces]\ntip = { connector = "RBE2 401" }\n'
                         'root = { connector = "RBE3 7" }\n')
    from_file = load_scene(path).bodies["strip"]
    own = with_interface(strip_bdf(tmp_path, "", masses="")[0],
                         '[bodies.strip.interfaces]\ntip = { set = "u1", point = [2.1, 0.1, 0.0] }\n'
                         'root = { set = "u0", point = [-0.1, 0.1, 0.0], kind = "average" }\n')
    scene_body = load_scene(own).bodies["strip"]
    assert from_file.mesh.n_nodes == scene_body.mesh.n_nodes
    for name in ("tip", "root"):
        a, b = from_file.interfaces[name], scene_body.interfaces[name]
        assert (sorted(a.nodes), a.point.tolist(), a.kind) == (sorted(b.nodes), b.point.tolist(), b.kind)


def tip_coupling(tmp_path, reference: str, name: str, ref: str):
    """The strip as a CAE assembly with ``reference`` (its reference node's lines) and a distributing
    coupling ``name`` of ``ref`` to the tip nodes; its scene takes no masses."""
    _, mesh = strip_bdf(tmp_path, "")
    assembly = (reference + "*Nset, nset=TIP, instance=STRIP-1\n" + ", ".join(map(str, tip_grids(mesh)))
                + f"\n*Surface, type=NODE, name=T\nTIP, 1.\n*Coupling, constraint name={name}, ref node={ref}, "
                "surface=T\n*Distributing, weighting method=UNIFORM\n")
    path, _ = strip_assembly(tmp_path, assembly)
    path.write_text(path.read_text().replace('masses = "mesh"\n', ""))
    return path


def test_a_cae_coupling_is_an_interface(tmp_path):
    path = tip_coupling(tmp_path, "*Node\n1, 2.1, 0.1, 0.0\n", "HUB", "1")
    with_interface(path, '[bodies.strip.interfaces]\ntip = { connector = "coupling HUB", kind = "rigid" }\n')
    tie = load_scene(path).bodies["strip"].interfaces["tip"]
    assert (len(tie.nodes), tie.point.tolist(), tie.kind) == (3, [2.1, 0.1, 0.0], "rigid")   # kind as the scene says


def test_rigid_elements_no_interface_takes_are_warned_of(tmp_path):
    path = strip_with_tip_cards(tmp_path, lambda tip: "GRID,900,,2.1,0.1,0.0\n"
                                + free_field("RBE2", [401, 900, 123456, *tip]), masses="")
    with pytest.warns(ShellbodyWarning, match=r"mesh 'strip.bdf' ties nodes by RBE2 401, which no interface of "
                                              r"'bodies.strip' takes: what they tie is left out"):
        load_scene(path)


def test_an_rbe3_of_unequal_weights_as_an_interface_is_warned_of(tmp_path):
    path = strip_with_tip_cards(tmp_path, lambda tip: "GRID,900,,2.1,0.1,0.0\n" + free_field(
        "RBE3", [7, "", 900, 123456, "1.0", 123, tip[0], tip[1], "2.0", 123, tip[2]]), masses="")
    with_interface(path, '[bodies.strip.interfaces]\ntip = { connector = "RBE3 7" }\n')
    with pytest.warns(ShellbodyWarning, match=r"takes RBE3 7 \(.*\), which has weights \[1.0, 2.0\]: shellbody's "
                                              r"average interface weighs the translations of its nodes equally"):
        assert load_scene(path).bodies["strip"].interfaces["tip"].kind == "average"


@pytest.mark.parametrize("cards,table,match", [
    ("", 'tip = { connector = "RBE2 9" }', r"'bodies.strip.interfaces.tip.connector' names no rigid element of mesh "
                                           r"'strip.bdf' \(it has \[\]\)"),
    # a chain of spiders: 401 ties grid 902, which 402 ties to the tip
    ("GRID,900,,2.1,0.1,0.0\nGRID,902,,3.0,0.0,0.0\nRBE2,401,900,123456,902\nRBE2,402,902,123456,61,62,63\n",
     'tip = { connector = "RBE2 401" }', r"names RBE2 401 \(.*\), which reaches GRID 902, which is on no shell element"),
    ("GRID,900,,2.1,0.1,0.0\nRBE2,401,900,123456,63\n", 'tip = { connector = "RBE2 401", set = "u1" }',
     r"'bodies.strip.interfaces.tip.set' is not a known key here"),
])
def test_rigid_elements_an_interface_cannot_take_are_refused(tmp_path, cards, table, match):
    path, _ = strip_bdf(tmp_path, cards, masses="")
    with_interface(path, "[bodies.strip.interfaces]\n" + table + "\n")
    with pytest.raises(SceneError, match=match):
        load_scene(path)


def test_the_shipped_nastran_panel_takes_everything_its_file_gives(capsys, tmp_path, monkeypatch):
    """Material, thickness, paint (NSM), the instrument (CONM2 on an RBE3) and the hinge (RBE2) all
    from the file, with no warning of anything left out; it runs."""
    import json
    import warnings

    from shellbody.scene.loader import shipped_scene

    from conftest import run_cli

    with warnings.catch_warnings():
        warnings.simplefilter("error", ShellbodyWarning)
        body = load_scene(shipped_scene("nastran_panel")).bodies["panel"]
    assert body.mass == pytest.approx((2700.0 * 0.003 + 0.5) * 0.6 * 0.4 + 2.0, rel=1e-12)
    hinge = body.interfaces["hinge"]
    assert (len(hinge.nodes), hinge.point.tolist(), hinge.kind) == (9, [0.0, 0.2, 0.0], "rigid")
    assert [(m.name, len(m.nodes)) for m in body.masses] == [("CONM2 1", 9)]
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))
    code, out, err = run_cli(capsys, "run", "nastran_panel", "--end", "0.05", "--out", str(tmp_path / "out"), "--json")
    assert code == 0, err
    result = json.loads(out)
    assert result["energy_drift"] < 1e-3 and result["probes_final"]["angle"] > 0


def test_a_coupling_of_no_one_reference_node_is_refused_only_where_it_is_taken(tmp_path):
    """Its reference node set is empty (found by the fuzz test: an IndexError while reading)."""
    path = tip_coupling(tmp_path, "*Nset, nset=EMPTY\n", "C", "EMPTY")
    with pytest.warns(ShellbodyWarning, match=r"ties nodes by coupling C, which no interface"):
        load_scene(path)
    with_interface(path, '[bodies.strip.interfaces]\ntip = { connector = "coupling C" }\n')
    with pytest.raises(SceneError, match=r"names coupling C \(.*\), which has the reference node 'EMPTY', which is no "
                                         r"one node of the assembly"):
        load_scene(path)


def test_the_nastran_panels_fmu_carries_what_its_file_gives(capsys, tmp_path, monkeypatch):
    """`cosim` (the shell as an FMU, its masses, paint and RBE2 hinge in its reduced body) follows
    `run` over 0.1 s: measured 6.7e-6 rad apart on the hinge angle of 0.1149 rad."""
    import json

    from conftest import run_cli

    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))
    angles = []
    for command in ("run", "cosim"):
        code, out, err = run_cli(capsys, command, "nastran_panel", "--end", "0.1", "--out", str(tmp_path / command),
                                 "--json")
        assert code == 0, err
        angles.append(json.loads(out)["probes_final"]["angle"])
    assert angles[1] == pytest.approx(angles[0], abs=1e-4) and angles[0] == pytest.approx(0.1149, abs=1e-3)
