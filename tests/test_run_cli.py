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
                            "reduction_seconds", "bodies", "masses"}
    assert summary["bodies"]["shell"]["element"] == "ecss-mitc3" and summary["bodies"]["shell"]["triangles"] == 780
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
    (lambda s: s.replace("rho = 7850.0", "rho = inf"), "'materials.steel.rho' must be a finite number, got inf"),
    (lambda s: s.replace("axis = [0.0, 0.0, 1.0]", "axis = [0.0, 0.0, nan]", 1),
     "'joints[0].axis' must be a list of 3 finite numbers"),
    (lambda s: s.replace('"-200*sin(8*pi*t)"', "nan"), "'loads[0].value[2]': must be a finite number, got nan"),
    (lambda s: s.replace("snapshots = [0.25, 0.5, 0.75, 1.0]", "snapshots = [0.5, 2.0]"),
     "'simulation.snapshots' must lie in [0, end = 1.0], got 2.0"),
    (lambda s: s.replace('basis = "free"', 'basis = "free"\ndamping = [0.01, nan, 0.01, 0.01, 0.01]'),
     "'bodies.shell.damping' must be a list of finite numbers"),
    (lambda s: s.replace('"-200*sin(8*pi*t)"', '"-2e9*sin(8*pi*t)"'), "t = 0.001: Newton did not converge"),
    (lambda s: s.replace("snapshots = [0.25, 0.5, 0.75, 1.0]", 'snapshots = ["end"]'),
     "'simulation.snapshots' must be a list of finite numbers"),
    (lambda s: s.replace('box = { material = "steel", centre = [-0.25, 0.5, 0.1], size = [0.5, 0.01, 0.2] }',
                         'mass = 7.85\ninertia = ["a", 1, 1]\ncentre = [-0.25, 0.5, 0.1]'),
     "'bodies.plate.inertia' must be three positive principal moments"),
])
def test_bad_multibody_scenes_name_the_key(capsys, tmp_path, edit, message):
    code, out, err = run(capsys, "run", write(tmp_path, edit(PENDULUM)), "--out", str(tmp_path))
    assert code == 2 and out == ""
    assert message in err and len(err.strip().splitlines()) == 1


def test_snapshots_off_the_steps_are_written_from_the_next_step_and_say_so(capsys, tmp_path):
    scene = write(tmp_path, PENDULUM.replace("snapshots = [0.25, 0.5, 0.75, 1.0]", "snapshots = [0.002, 0.0055]"))
    code, out, err = run(capsys, "run", scene, "--end", "0.01", "--out", str(tmp_path / "out"))
    assert code == 0
    assert "no step ended at snapshot time(s) 0.0055; each was written from the first step after it (t = 0.006" in err
    collection = (tmp_path / "out" / "shell_snapshots.pvd").read_text()   # ParaView plays them at these times
    assert 'timestep="0.002" part="0" file="shell_t0.0020.vtu"' in collection
    assert 'timestep="0.006" part="0" file="shell_t0.0055.vtu"' in collection


def test_snapshots_after_a_shortened_end_are_named_as_not_written(capsys, tmp_path):
    code, out, err = run(capsys, "run", "double_pendulum", "--end", "0.3", "--out", str(tmp_path))
    assert code == 0
    assert "snapshot time(s) 0.5, 0.75, 1 lie after the run's end (t = 0.3); no VTU file was written" in err
    assert sorted(p.name for p in tmp_path.glob("*.vtu")) == ["shell_t0.2500.vtu"]


def test_adaptive_steps_end_on_the_snapshot_times(capsys, tmp_path):
    scene = write(tmp_path, PENDULUM.replace("snapshots = [0.25, 0.5, 0.75, 1.0]",
                                             "snapshots = [0.0025, 0.0055]\nadaptive = true\ntolerance = 1e-6"))
    code, out, err = run(capsys, "run", scene, "--end", "0.01", "--out", str(tmp_path / "out"))
    assert code == 0 and "no step ended at snapshot" not in err
    collection = (tmp_path / "out" / "shell_snapshots.pvd").read_text()
    assert 'timestep="0.0025" part="0"' in collection and 'timestep="0.0055" part="0"' in collection


def test_a_step_too_coarse_for_the_motion_is_warned_with_its_energy_error(capsys, tmp_path):
    code, out, err = run(capsys, "run", "double_pendulum", "--step", "0.05", "--end", "0.1", "--out", str(tmp_path))
    assert code == 0
    assert "the energy balance error reached 18.8% of the peak kinetic + strain energy; the step is too coarse" in err


def test_a_load_that_is_not_finite_stops_the_run_naming_the_expression_and_the_time(capsys, tmp_path):
    scene = write(tmp_path, PENDULUM.replace('"-200*sin(8*pi*t)"', '"-200*sin(8*pi*t) + 1/(t < 0.0045)"'))
    code, out, err = run(capsys, "run", scene, "--end", "0.01", "--out", str(tmp_path / "out"))
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "'loads[0].value[2]': expression '-200*sin(8*pi*t) + 1/(t < 0.0045)' is inf at t = 0.005" in err
    rows = (tmp_path / "out" / "timeseries.csv").read_text().splitlines()
    assert float(rows[-1].split(",")[0]) == pytest.approx(0.004) and "results up to t = 0.004" in err


@pytest.mark.parametrize("scene,end", [("double_pendulum", 0.05), ("single_pendulum", 0.002), ("manipulator", 0.05),
                                       ("four_bar", 0.1), ("spin_up", 1.0)])
def test_shipped_scenes_keep_constraints_to_1e_8(capsys, tmp_path, scene, end):
    code, out, err = run(capsys, "run", scene, "--end", str(end), "--json", "--out", str(tmp_path))
    assert code == 0, err
    summary = json.loads(out)
    assert summary["constraint_drift"] <= 1e-8
    assert summary["energy_drift"] < 1e-3
