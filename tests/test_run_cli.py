"""`shellbody run`: outputs written as the run goes, a JSON summary, and one-line scene errors."""
import json

import meshio
import numpy as np
import pytest

from conftest import run_cli as run
from shellbody.output.timeseries import read_timeseries
from shellbody.scene.loader import shipped_scene

PENDULUM = shipped_scene("double_pendulum").read_text()


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))


def test_run_writes_timeseries_snapshots_plot_and_json(capsys, tmp_path):
    code, out, err = run(capsys, "run", "double_pendulum", "--end", "0.26", "--modes", "3", "--json",
                         "--out", str(tmp_path))
    assert code == 0, err
    summary = json.loads(out)
    assert set(summary) == {"probes_final", "energy_drift", "constraint_drift", "steps", "seconds",
                            "reduction_seconds"}
    assert summary["steps"] == 260 and summary["constraint_drift"] <= 1e-8
    assert summary["energy_drift"] < 1e-3
    series = read_timeseries(tmp_path / "timeseries.csv")
    assert len(series["t"]) == 261 and series["t"][-1] == pytest.approx(0.26)
    assert series["shell_angle"][-1] == pytest.approx(summary["probes_final"]["shell_angle"], rel=1e-9)
    assert np.abs(series["shell_angle"]).max() > 0.1
    snap = meshio.read(tmp_path / "shell_t0.2500.vtu")
    assert snap.points.shape == (440, 3) and "von_mises_top" in snap.point_data
    assert (tmp_path / "timeseries.png").stat().st_size > 1000


def write(tmp_path, text):
    path = tmp_path / "pendulum.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("edit,message", [
    (lambda s: s.replace('b = "shell.tip"', 'b = "shell.elbow"'), "missing frame 'elbow' of body 'shell'"),
    (lambda s: s.replace('a = "plate.hinge"', 'a = "wing.hinge"'), "undefined body 'wing'"),
    (lambda s: s.replace('hinge = { set = "u0"', 'hinge = { box = { min = [9, 9, 9], max = [9.5, 9.5, 9.5] }'),
     "selects no node"),
    (lambda s: s.replace('"-200*sin(8*pi*t)"', '"-200*sin(8*pi*t"'), "cannot parse expression"),
    (lambda s: s.replace("modes = 5", "modes = 5000"), "'bodies.shell.modes' asks for 5000 modes"),
    (lambda s: s.replace("step = 1.0e-3", "step = -1.0e-3"), "'simulation.step' must be in (0, end"),
])
def test_bad_multibody_scenes_name_the_key(capsys, tmp_path, edit, message):
    code, out, err = run(capsys, "run", write(tmp_path, edit(PENDULUM)), "--out", str(tmp_path))
    assert code == 2 and out == ""
    assert message in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("scene,end", [("double_pendulum", 0.05), ("single_pendulum", 0.002), ("manipulator", 0.05),
                                       ("four_bar", 0.1), ("spin_up", 1.0)])
def test_shipped_scenes_keep_constraints_to_1e_8(capsys, tmp_path, scene, end):
    code, out, err = run(capsys, "run", scene, "--end", str(end), "--json", "--out", str(tmp_path))
    assert code == 0, err
    summary = json.loads(out)
    assert summary["constraint_drift"] <= 1e-8
    assert summary["energy_drift"] < 1e-3
