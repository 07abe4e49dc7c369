"""`shellbody study`: points, reference, resume, failures, Dask against serial, the report."""
import json

import numpy as np
import pytest

from conftest import run_cli as run
from shellbody.study.run_study import run_study
from shellbody.scene.loader import shipped_scene

PENDULUM = shipped_scene("double_pendulum")


@pytest.fixture(autouse=True)
def restore_cache_variable(monkeypatch, tmp_path):
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))   # run_study points it at its own folder


def errors(summary):
    return {json.dumps(p["settings"], sort_keys=True): p["error"] for p in summary["points"]}


def test_points_are_measured_against_the_finest_reference_and_the_cheapest_good_one_is_named(tmp_path):
    s = run_study(PENDULUM, ["modes=2,5", "step=2e-3,1e-3"], end=0.1, tol=1e-3, out=tmp_path / "study")
    assert s["reference"] == {"settings": {"modes": 5, "step": 1e-3}, "chosen": "the finest value of every knob"}
    assert len(s["points"]) == 3 and all(p["status"] == "ok" for p in s["points"])
    by = {(p["settings"]["modes"], p["settings"]["step"]): p for p in s["points"]}
    assert by[(5, 2e-3)]["error"] < by[(2, 2e-3)]["error"]    # 2 modes are far off; 5 at twice the step are close
    assert all(p["error"] > 0 and p["solve_seconds"] > 0 and p["peak_memory_mb"] > 10 for p in s["points"])
    assert "peak_strain_energy" in by[(2, 2e-3)]["errors"]
    good = [p for p in s["points"] if p["error"] <= 1e-3]
    cheapest = min(good, key=lambda p: p["seconds"]) if good else None
    assert (s["recommendation"].startswith("the cheapest setting within 0.001") and
            f"modes = {cheapest['settings']['modes']}, step = {cheapest['settings']['step']}" in s["recommendation"]) \
        if good else s["recommendation"].startswith("no point reached")
    assert s["pareto"] and {"points.csv", "study.md", "study.png"} <= {f.split("/")[-1] for f in s["files"]}
    table = (tmp_path / "study" / "study.md").read_text()
    assert "Reference: modes = 5, step = 0.001 (the finest value of every knob)" in table


def test_a_stopped_sweep_started_again_skips_the_points_already_done(tmp_path):
    out = tmp_path / "study"
    first = run_study(PENDULUM, ["modes=2,5"], ["modes=5"], end=0.05, out=out)
    lines = (out / "points.jsonl").read_text().splitlines()
    assert len(lines) == 2                                  # the reference and modes = 2
    second = run_study(PENDULUM, ["modes=2,3,5"], ["modes=5"], end=0.05, out=out)
    new = (out / "points.jsonl").read_text().splitlines()[len(lines):]
    assert [json.loads(x)["settings"] for x in new] == [{"modes": 3}]   # only the new point ran
    assert errors(second)['{"modes": 2}'] == errors(first)['{"modes": 2}']


def test_a_failing_point_is_reported_and_the_others_complete(tmp_path):
    s = run_study(PENDULUM, ["step=1e-3,0.2"], ["step=1e-3"], end=0.4, out=tmp_path / "study")
    (failed,) = [p for p in s["points"] if p["status"] != "ok"]
    assert failed["settings"] == {"step": 0.2} and "SolveError" in failed["message"]
    assert "\n" not in failed["message"] and np.isnan(failed["error"])


def test_a_points_warnings_are_in_its_row_of_the_report(tmp_path):
    s = run_study(PENDULUM, ["step=1e-3,0.125"], ["step=1e-3"], end=0.5, out=tmp_path / "study")
    (coarse,) = s["points"]
    assert coarse["status"] == "ok" and any("cannot follow load" in w for w in coarse["warnings"])
    row = next(line for line in (tmp_path / "study" / "study.md").read_text().splitlines()
               if line.startswith("| 0.125 |"))
    assert "the step 0.125 s cannot follow load 'loads[0]'" in row


def test_a_local_dask_cluster_gives_the_serial_table(tmp_path):
    pytest.importorskip("dask.distributed")
    vary = ["modes=2,3,4,5,6", "step=2e-3"]
    serial = run_study(PENDULUM, vary, ["modes=6"], end=0.05, out=tmp_path / "serial")
    parallel = run_study(PENDULUM, vary, ["modes=6"], end=0.05, workers=2, out=tmp_path / "dask")
    assert errors(parallel) == errors(serial) and len(serial["points"]) == 4
    assert parallel["at_once"] == 2 and any(p["concurrent"] for p in parallel["points"])
    assert "at most 2 at once (concurrent points slow each other down)" in (tmp_path / "dask" / "study.md").read_text()


@pytest.mark.parametrize("args,message", [
    (["--vary", "colour=red,blue"], "unknown key 'colour' for the run runner (valid keys: basis, element, mesh, modes, "
                                    "pattern, step, tolerance)"),
    (["--vary", "macro_step=1e-3,2e-3"], "unknown key 'macro_step' for the run runner"),
    (["--vary", "modes=2,5", "--reference", "stepp=1e-3"], "--reference: unknown key 'stepp'"),
    (["--vary", "modes=two"], "--vary: modes takes int values, got 'two'"),
    (["--vary", "modes=2.5"], "--vary: modes takes int values, got '2.5'"),
    (["--vary", "element=mitc4,mitc3"], "--vary: element 'mitc4' is not one of mitc3, ecss-mitc3"),
    (["--vary", "step=0,1e-3"], "--vary: step must be a finite number > 0, got '0'"),
    (["--vary", "modes=2,5", "--reference", "basis=rigid"], "--reference: basis 'rigid' is not one of free, "
                                                           "craig-bampton"),
    (["--vary", "modes=2,5", "--probes", "shell_angle,colour"], "has no probe 'colour' (its probes: shell_angle,"),
    (["--runner", "modes", "--vary", "mesh=1,2", "--probes", "shell_angle"], "the modes runner compares the bodies' "
                                                                              "frequencies; it takes no probes"),
    ([], "a study needs at least one --vary"),
])
def test_bad_study_settings_are_refused_with_the_valid_keys(capsys, tmp_path, args, message):
    code, out, err = run(capsys, "study", "double_pendulum", *args, "--out", str(tmp_path))
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_a_reference_that_fails_stops_the_study_before_its_points_and_says_why(capsys, tmp_path):
    """Every error would be NaN against it: the study stops (exit 2) naming it, its record kept,
    the points not run; started again, it stops at once."""
    args = ("study", "double_pendulum", "--vary", "step=2e-3,1e-3", "--reference", "step=0.2", "--end", "0.4",
            "--out", str(tmp_path))
    code, out, err = run(capsys, *args)
    assert code == 2 and "the reference (step = 0.2) failed: SolveError: " in err and "Traceback" not in err
    assert "so the study stops" in err and "state one that runs with --reference KEY=VALUE" in err
    (record,) = [json.loads(x) for x in (tmp_path / "points.jsonl").read_text().splitlines()]
    assert record["reference"] and record["status"] == "failed"
    code, out, again = run(capsys, *args)
    assert code == 2 and "the reference (step = 0.2) failed" in again
    assert len((tmp_path / "points.jsonl").read_text().splitlines()) == 1


def test_an_unreachable_scheduler_is_a_clear_error(capsys, tmp_path):
    dask = pytest.importorskip("dask")
    pytest.importorskip("dask.distributed")
    with dask.config.set({"distributed.comm.timeouts.connect": "2s"}):   # the default waits 30 s
        code, out, err = run(capsys, "study", "double_pendulum", "--vary", "modes=2,3", "--end", "0.05",
                             "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path))
    assert code == 2 and "--scheduler tcp://127.0.0.1:9: cannot reach the Dask scheduler" in err
    assert "Traceback" not in err


def test_the_static_runner_compares_elements_and_meshes(capsys, tmp_path):
    code, out, err = run(capsys, "study", "scordelis_lo", "--runner", "static", "--vary", "element=mitc3,ecss-mitc3",
                         "--vary", "mesh=0.5,1", "--reference", "element=ecss-mitc3", "--json", "--out", str(tmp_path))
    assert code == 0, err
    s = json.loads(out)
    assert s["unit"] == "relative" and len(s["points"]) == 3
    coarse = [p for p in s["points"] if p["settings"]["mesh"] == 0.5]
    assert all(p["error"] > 1e-4 for p in coarse)   # a coarser mesh differs from the reference


def test_the_diagonal_pattern_is_a_knob(tmp_path):
    """Each point's meshes get its pattern: the point's error is its own static solve's against the
    reference pattern's (the pinched cylinder's loaded corner sees the phase, docs/elements.md)."""
    from shellbody.analysis.static import solve_static
    from shellbody.scene.loader import load_scene

    scene = shipped_scene("pinched_cylinder")
    s = run_study(scene, ["pattern=alternate,alternate-shifted,crossed", "mesh=0.5"], ["pattern=alternate"],
                  runner="static", probes=["radial_displacement"], out=tmp_path / "study")
    w = {p: solve_static(load_scene(scene, mesh_density=8, mesh_options={"pattern": p})).probes["radial_displacement"]
         for p in ("alternate", "alternate-shifted", "crossed")}
    assert len({round(v, 12) for v in w.values()}) == 3
    for point in s["points"]:
        p = point["settings"]["pattern"]
        assert point["status"] == "ok" and point["error"] == pytest.approx(abs(w[p] / w["alternate"] - 1), rel=1e-6)


def test_cosim_points_get_fmus_of_their_own_settings(tmp_path):
    """The FMUs of a cosim point are built from the scene with the point's modes, not the file's."""
    s = run_study(PENDULUM, ["modes=2,5"], ["modes=5"], runner="cosim", end=0.03, out=tmp_path / "study")
    (two,) = s["points"]
    assert two["status"] == "ok" and two["error"] > 1e-6   # 2 modes differ from the reference's 5



def test_the_coupling_tolerance_is_a_cosim_knob(tmp_path):
    """A looser coupling tolerance is a point against the tighter reference; a penalty point given one
    fails with the reason and the others complete."""
    s = run_study(PENDULUM, ["coupling_tolerance=1e-3,1e-7"], [], runner="cosim", end=0.03, out=tmp_path / "study")
    assert s["reference"]["settings"] == {"coupling_tolerance": 1e-7}
    (loose,) = s["points"]
    assert loose["status"] == "ok" and loose["error"] > 0
    s = run_study(PENDULUM, ["coupling=constraint,penalty", "coupling_tolerance=1e-4"], ["coupling=constraint"],
                  runner="cosim", end=0.01, out=tmp_path / "penalty")
    (penalty,) = s["points"]
    assert penalty["status"] == "failed" and "the penalty coupling has no iteration" in penalty["message"]


def test_the_help_names_every_knob(capsys):
    from shellbody.study.knobs import KNOBS

    with pytest.raises(SystemExit):
        run(capsys, "study", "--help")
    text = " ".join(capsys.readouterr().out.split())
    assert all(name in text for name in KNOBS)
