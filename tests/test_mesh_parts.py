"""A mesh in parts that share no node: each part is supported, or moves rigidly, on its own; a
flexible body must be one connected shell."""
import json

import meshio
import numpy as np
import pytest

from conftest import run_cli as run
from shellbody.mesh.generators import rectangular_plate
from shellbody.mesh.trimesh import TriMesh

MATERIAL = """
[materials.steel]
E = 200.0e9
nu = 0.3
rho = 8000.0

[bodies.plate]
material = "steel"
thickness = 0.05
element = "ecss-mitc3"

[bodies.plate.mesh]
file = "plates.vtu"
"""


def clamped(x0: float) -> str:
    return f'{{ box = {{ min = [{x0 - 0.01}, -0.01, -0.01], max = [{x0 + 0.01}, 5.01, 0.01] }} }}'


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))


def write_plates(folder, count: int) -> None:
    """``count`` 5 m plates side by side along x, 1 m apart, as one VTU file."""
    plate = rectangular_plate(5.0, N=8)
    nodes = np.vstack([plate.nodes + [6.0 * i, 0.0, 0.0] for i in range(count)])
    tris = np.vstack([plate.triangles + i * plate.n_nodes for i in range(count)])
    meshio.write(folder / "plates.vtu", meshio.Mesh(nodes, [("triangle", tris)]))


def scene(folder, count: int, extra: str) -> str:
    write_plates(folder, count)
    path = folder / "plates.toml"
    path.write_text('[scene]\nname = "plates"\n' + MATERIAL + extra)
    return str(path)


def test_the_parts_of_a_mesh_are_the_nodes_joined_through_elements():
    plate = rectangular_plate(1.0, N=2)
    two = TriMesh(np.vstack([plate.nodes, plate.nodes + [2.0, 0.0, 0.0]]),
                  np.vstack([plate.triangles, plate.triangles + plate.n_nodes]))
    count, labels = two.parts
    assert count == 2 and (labels[:plate.n_nodes] == labels[0]).all() and (labels[plate.n_nodes:] != labels[0]).all()
    assert two.part_names() == ["8 elements from element 0 (0-based)", "8 elements from element 8 (0-based)"]
    assert plate.parts[0] == 1


LOAD = """
[[loads]]
type = "surface"
value = [0.0, 0.0, 1000.0]

[probes.energy]
type = "strain_energy"
"""


def test_each_part_must_be_supported_and_two_supported_plates_hold_twice_the_energy_of_one(capsys, tmp_path):
    one = scene(tmp_path, 1, f"[bodies.plate.sets]\nleft = {clamped(0.0)}\n[[supports]]\nset = \"left\"\nfix = \"all\"\n"
                + LOAD)
    code, out, err = run(capsys, "static", one, "--json", "--out", str(tmp_path / "one"))
    assert code == 0, err
    single = json.loads(out)["probes"]["energy"]
    sets = f"[bodies.plate.sets]\nleft = {clamped(0.0)}\nright = {clamped(6.0)}\n"
    half = scene(tmp_path, 2, sets + "[[supports]]\nset = \"left\"\nfix = \"all\"\n" + LOAD)
    code, _, err = run(capsys, "static", half, "--out", str(tmp_path / "half"))
    assert code == 2
    assert ("the supports leave 6 rigid-body motion(s) of 1 of its 2 disconnected parts (128 elements from "
            "element 128 (0-based)) free") in err
    both = scene(tmp_path, 2, sets + "[[supports]]\nset = \"left\"\nfix = \"all\"\n"
                 "[[supports]]\nset = \"right\"\nfix = \"all\"\n" + LOAD)
    code, out, err = run(capsys, "static", both, "--json", "--out", str(tmp_path / "both"))
    assert code == 0, err
    assert json.loads(out)["probes"]["energy"] == pytest.approx(2 * single, rel=1e-9)


def test_free_parts_have_six_rigid_modes_each_and_the_elastic_ones_of_each_part(capsys, tmp_path):
    frequencies = {}
    for count in (1, 2):
        code, out, err = run(capsys, "modes", scene(tmp_path, count, ""), "--count", str(6 * count + 4), "--json",
                             "--out", str(tmp_path / str(count)))
        assert code == 0, err
        result = json.loads(out)
        frequencies[count] = np.array(result["frequencies_hz"])
        assert result["rigid_modes"] == 6 * count
    assert np.allclose(frequencies[2][12:], np.repeat(frequencies[1][6:8], 2), rtol=1e-8)


def test_a_flexible_body_in_parts_is_refused_naming_them(capsys, tmp_path):
    path = scene(tmp_path, 2, f"""[bodies.plate.interfaces]
hinge = {{ box = {{ min = [-0.01, -0.01, -0.01], max = [0.01, 5.01, 0.01] }}, point = [0.0, 2.5, 0.0] }}
[[joints]]
name = "h"
type = "revolute"
a = "plate.hinge"
b = "ground"
axis = [0.0, 1.0, 0.0]
[simulation]
end = 0.01
step = 1e-3
""")
    code, _, err = run(capsys, "run", path, "--no-plot", "--out", str(tmp_path / "run"))
    assert code == 2
    assert ("body 'plate': its mesh 'plates.vtu' falls into 2 parts that share no node (128 elements from element 0 "
            "(0-based); 128 elements from element 128 (0-based)): a flexible body is one connected shell") in err
