"""Constraint-coupled co-simulation of the shell double pendulum against the monolithic solver."""
import json

import numpy as np
import pytest

from conftest import run_cli as run
from shellbody.analysis.transient import Transient
from shellbody.fmu.orchestrator import ConstraintCoupling
from shellbody.scene.loader import load_scene, shipped_scene


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))


def test_cosim_matches_the_monolithic_double_pendulum():
    scene = load_scene(shipped_scene("double_pendulum"))
    end, H = 0.3, 1e-3
    scene.simulation.end = end
    co = ConstraintCoupling(scene, substeps=1)
    angles, drift = [], 0.0
    for _ in range(int(round(end / H))):
        step = co.step(H)
        drift = max(drift, step.position_residual)
        angles.append((co.joint_angle("ground_hinge"), co.joint_angle("plate_hinge")))
    reference = [(r.values["shell_angle"], r.values["plate_angle"]) for r in Transient(scene).steps()][1:]
    err = np.abs(np.array(angles) - np.array(reference)).max()
    print(f"\ncosim vs monolithic, H = 1 ms, {end} s: max joint-angle error {err:.1e} rad, "
          f"position drift {drift:.1e} m, {co.fmu_calls()} FMU doSteps")
    assert np.ptp(np.array(reference)[:, 0]) > 0.1
    assert err <= 1e-3
    assert drift <= 1e-6


def test_cosim_command_writes_results_and_a_summary(capsys, tmp_path):
    code, out, err = run(capsys, "cosim", "double_pendulum", "--end", "0.02", "--macro-step", "1e-3", "--json",
                         "--out", str(tmp_path))
    assert code == 0, err
    summary = json.loads(out)
    assert set(summary) == {"probes_final", "constraint_drift", "energy_drift", "macro_steps", "fmu_calls",
                            "seconds"}
    assert summary["macro_steps"] == 20 and summary["constraint_drift"] <= 1e-6
    assert summary["fmu_calls"] >= 20
    lines = (tmp_path / "cosim_timeseries.csv").read_text().splitlines()
    assert len(lines) == 22 and "shell_angle" in lines[0]
