"""The four-bar of models/four_bar.toml: a closed loop of hinges. Rigid, three of its constraint
equations repeat others (the out-of-plane ones), and its motion is the closed-form kinematics of
the linkage; with a flexible coupler `cosim` follows `run` (docs/limits.md, sections 3 and 4)."""
import numpy as np
import pytest

from shellbody.analysis.four_bar import four_bar_scene, rocker_angles
from shellbody.analysis.transient import Transient
from shellbody.errors import ShellbodyWarning


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))


def test_a_rigid_closed_four_bar_is_redundant_and_moves_as_its_closed_form_kinematics(tmp_path):
    with pytest.warns(ShellbodyWarning, match="3 of their constraint equations repeat others \\(rank 18 of 21\\)"):
        run = Transient(four_bar_scene(tmp_path, "rigid"), end=0.6)
        records = list(run.steps())
    drive = run.built.system.joints[0]
    expected = rocker_angles([drive.angle(r.t)[0] for r in records])
    worst = np.abs(np.array([r.values["rocker_angle"] for r in records]) - expected).max()
    print(f"\nrigid four-bar: rocker angle within {worst:.1e} rad of the closed form over 0.6 s")
    assert worst < 1e-8                      # 1.5e-15
    assert np.abs(expected).max() > 0.3      # through a good part of a turn


def rocker_history(run):
    records = list(run.steps())
    return np.array([r.t for r in records]), np.array([r.values["rocker_angle"] for r in records])


def test_the_craig_bampton_coupler_cosimulates_as_it_runs(tmp_path):
    from shellbody.fmu.cosim_run import CosimRun
    scene = four_bar_scene(tmp_path, "craig-bampton")
    t_run, run = rocker_history(Transient(scene, end=0.3))
    t, cosim = rocker_history(CosimRun(scene, end=0.3, macro_step=1e-3))
    error = np.abs(cosim - np.interp(t, t_run, run)).max()
    print(f"\nCraig-Bampton coupler: cosim within {error:.1e} rad of run over 0.3 s")
    assert t[-1] == pytest.approx(0.3) and error < 1e-6 and np.abs(run).max() > 0.1


def test_a_loop_force_no_mode_takes_is_warned_and_no_longer_derails_the_coupling(tmp_path):
    """The free coupler: before, its out-of-plane loop force followed round-off until the FMU
    discarded steps (from 16 ms) and the run stopped at 41 ms."""
    from shellbody.fmu.cosim_run import CosimRun
    scene = four_bar_scene(tmp_path, "free")
    with pytest.warns(ShellbodyWarning):
        t_run, run = rocker_history(Transient(scene, end=0.1))
    with pytest.warns(ShellbodyWarning, match="redundant through the bodies: 2 direction"):
        t, cosim = rocker_history(CosimRun(scene, end=0.1, macro_step=1e-3))
    assert t[-1] == pytest.approx(0.1)
    assert np.abs(cosim - np.interp(t, t_run, run)).max() < 1e-6
