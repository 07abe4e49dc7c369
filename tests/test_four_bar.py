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


def test_a_cosimulated_joint_reaction_is_the_steps_mean_and_matches_run(tmp_path):
    """The constraint scheme's multipliers at a step's two ends alternate about the reaction (the
    drive's torque 2.78 and 0.60 N m a step about 1.7 at 0.5 s); `joint_reaction` reported the end
    value, 82% of the peak off a run at h = 1e-4 over 0.3 s (23% over 1 s), and is now the step's
    mean (3.2%; 0.7% over 1 s)."""
    from shellbody.fmu.cosim_run import CosimRun
    scene = four_bar_scene(tmp_path, "craig-bampton")
    run = Transient(scene, end=0.3, step=1e-4)
    names = [j.name for j in run.built.system.joints for _ in range(j.size)]
    rows = [k for k, n in enumerate(names) if n == "crank_drive"]
    reference = {round(s.t, 6): s.lam[rows].copy() for s, *_ in run._advance()}
    cosim = CosimRun(scene, end=0.3, macro_step=1e-3)
    co, got, expected = cosim.coupling, [], []
    for record in cosim.steps():
        t = round(record.t, 6)
        if t in reference and t >= 0.05:
            _, _, frame_rows = co.constraint_values(co.frame_poses(), co.t)
            ra = next(r for j, r, _ in frame_rows if j.name == "crank_drive")
            got.append(co.joint_reaction("crank_drive"))
            expected.append(-ra.T @ reference[t])
    got, expected = np.array(got), np.array(expected)
    error = np.abs(got - expected).max() / np.abs(expected).max()
    print(f"\ncrank drive's reaction: cosim within {error:.1e} of the peak of run at h = 1e-4")
    assert len(got) > 200 and error < 0.05


def test_fmu_substeps_keep_the_coupling_stable_with_continuous_quadratic_multipliers(tmp_path):
    """The shipped four-bar with 4 and 10 FMU substeps a macro step. With multipliers linear over the
    step and both ends solved for, its motion grew about 4 times a macro step from about 7 ms on with
    10 substeps (Newton gave up near 41 ms at H = 1 ms) and blew up at 0.6 s with 4. With several
    substeps the coupling now takes the multipliers quadratic over the step and continuous through its
    start (docs/cosim.md; `benchmarks/coupling_stability.py`: spectral radius 9.1 for the linear
    scheme with 10 substeps on a linear four-bar, at most 1 for the quadratic one)."""
    from shellbody.fmu.cosim_run import CosimRun
    from shellbody.fmu.step_loads import LINEAR, QUADRATIC
    from shellbody.scene.loader import load_scene, shipped_scene

    scene = load_scene(shipped_scene("four_bar"))
    t_run, run = rocker_history(Transient(scene, end=0.1))
    for substeps in (4, 10):
        cosim_run = CosimRun(scene, end=0.1, macro_step=1e-3, substeps=substeps)
        t, cosim = rocker_history(cosim_run)
        assert cosim_run.coupling.scheme is QUADRATIC
        error = np.abs(cosim - np.interp(t, t_run, run)).max()
        print(f"\nfour-bar, {substeps} substeps: cosim within {error:.1e} rad of run over 0.1 s")
        assert t[-1] == pytest.approx(0.1) and error < 1e-6
        assert np.abs(cosim_run.coupling.reactions).max() < 10   # N, N m: the joints' loads stay physical
    assert CosimRun(scene, end=0.1, macro_step=1e-3, substeps=1).coupling.scheme is LINEAR


def test_a_step_returns_converged_and_a_failure_reports_an_unconverged_residual():
    """Newton checks its last iteration: before, the (max_iter + 1)-th trial was made and not checked,
    and a converged one was reported as the failure ("residual 6.8e-05" against the tolerance 1e-4)."""
    from shellbody.errors import SolveError
    from shellbody.fmu.constraint_coupling import NEWTON_TOLERANCE, ConstraintCoupling
    from shellbody.scene.loader import load_scene, shipped_scene
    import re

    co = ConstraintCoupling(load_scene(shipped_scene("four_bar")), max_iter=1)
    try:
        with pytest.raises(SolveError, match="did not converge in 1 iterations") as err:
            for _ in range(20):
                step = co.step(1e-3)
                assert step.residual <= NEWTON_TOLERANCE and step.iterations <= 1
        assert float(re.search(r"residual ([0-9.e+-]+)\)", str(err.value)).group(1)) > NEWTON_TOLERANCE
    finally:
        co.close()


def test_the_scenes_rho_inf_reaches_the_fmus_and_without_damping_one_substep_is_refused(tmp_path):
    """Before, a co-simulation kept its FMUs' and master's default rho_inf (0.9) whatever the scene
    said. Without numerical damping (rho_inf = 1) the linear multipliers of one substep diverged (the
    four-bar's coupler FMU failed at 9 ms); the quadratic ones of several substeps run."""
    from shellbody.dynamics.generalized_alpha import AlphaParameters
    from shellbody.errors import SceneError
    from shellbody.fmu.constraint_coupling import ConstraintCoupling
    from shellbody.fmu.stepping import advance
    from shellbody.scene.loader import load_scene, shipped_scene

    def with_rho(rho):
        path = tmp_path / f"four_bar_{rho}.toml"
        path.write_text(shipped_scene("four_bar").read_text().replace("rho_inf = 0.9", f"rho_inf = {rho}"))
        return load_scene(path)

    co = ConstraintCoupling(with_rho(0.6))
    try:
        fmu = co.fmus["coupler"]
        assert fmu.fmu.getReal([fmu.vr["rho_inf"]])[0] == pytest.approx(0.6)
        assert co.master.solver.p == AlphaParameters.from_rho(0.6)
    finally:
        co.close()
    undamped = with_rho(1.0)
    with pytest.raises(SceneError, match="rho_inf = 1 .* unstable with one substep"):
        ConstraintCoupling(undamped)
    co = ConstraintCoupling(undamped, substeps=4)
    try:
        for _ in range(30):
            advance(co, 1e-3)
        assert np.abs(co.reactions).max() < 10   # N, N m
    finally:
        co.close()


def test_the_drives_work_is_counted_as_the_bodies_take_it(capsys, tmp_path):
    """The four-bar's energy balance over 0.6 s: 6.1e-3 of the peak energy when the drive's work was
    counted by the trapezoidal rule of the alternating multipliers, 1.2e-3 with generalized-alpha's
    impulse weights (over 1 s: 1.2e-2 and 1.4e-3; docs/cosim.md)."""
    import json
    from conftest import run_cli

    code, out, err = run_cli(capsys, "cosim", "four_bar", "--end", "0.6", "--json", "--out", str(tmp_path / "out"))
    assert code == 0, err
    assert json.loads(out)["energy_drift"] < 2e-3
