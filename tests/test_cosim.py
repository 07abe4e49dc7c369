"""Constraint-coupled co-simulation of the shell double pendulum against the monolithic solver."""
import json

import numpy as np
import pytest

from conftest import run_cli as run
from shellbody.analysis.transient import Transient
from shellbody.fmu.constraint_coupling import ConstraintCoupling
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
    assert set(summary) == {"probes_final", "constraint_drift", "energy_drift", "macro_steps", "split_macro_steps",
                            "fmu_calls", "seconds", "bodies", "masses"}
    assert summary["bodies"]["shell"]["shear_stabilization"] == 0.0
    assert summary["macro_steps"] == 20 and summary["constraint_drift"] <= 1e-6
    assert summary["energy_drift"] is not None and summary["energy_drift"] < 1e-2
    assert summary["fmu_calls"] >= 20
    lines = (tmp_path / "cosim_timeseries.csv").read_text().splitlines()
    assert len(lines) == 22 and "shell_angle" in lines[0]


FAULTY = '''
from pythonfmu.enums import Fmi2Status

from shellbody.fmu.slave import ShellBodySlave

FAULT_TIME, KIND = {fault_time!r}, {kind!r}


class FaultySlave(ShellBodySlave):
    """The shell slave, failing on purpose from FAULT_TIME on."""

    def do_step(self, current_time, step_size):
        if current_time >= FAULT_TIME - 1e-12:
            if KIND == "error":
                raise RuntimeError("injected failure")          # pythonfmu reports it as fmi2Fatal
            if step_size > 2.6e-4 and current_time < FAULT_TIME + 2e-3:
                self.log("injected discard: step too large", Fmi2Status.discard)
                return False
        return super().do_step(current_time, step_size)
'''


def scene_with_faulty_shell(tmp_path, kind):
    from shellbody.fmu.builder import build_fmu

    script = tmp_path / f"faulty_{kind}.py"
    script.write_text(FAULTY.format(fault_time=0.005, kind=kind))
    # with energies: the scene has a kinetic-energy probe
    fmu = build_fmu(shipped_scene("double_pendulum"), "shell", tmp_path / f"faulty_{kind}.fmu", slave=script,
                    energies=True)
    text = shipped_scene("double_pendulum").read_text().replace('basis = "free"', f'basis = "free"\nfmu = "{fmu.name}"')
    path = tmp_path / f"faulty_{kind}.toml"
    path.write_text(text)
    return path


def test_a_shell_fmu_without_the_second_rate_inputs_is_refused_with_what_to_do(capsys, tmp_path):
    """An FMU built before the loads' second rates came (its variables renamed here, as it had none)."""
    import zipfile
    from shellbody.fmu.builder import build_fmu

    built = build_fmu(shipped_scene("double_pendulum"), "shell", tmp_path / "built.fmu", energies=True)
    old = tmp_path / "old.fmu"
    with zipfile.ZipFile(built) as src, zipfile.ZipFile(old, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'.ddF', b'.gone_ddF').replace(b'.ddM', b'.gone_ddM')
            dst.writestr(item, data)
    text = shipped_scene("double_pendulum").read_text().replace('basis = "free"', f'basis = "free"\nfmu = "{old.name}"')
    (tmp_path / "old.toml").write_text(text)
    code, out, err = run(capsys, "cosim", str(tmp_path / "old.toml"), "--end", "0.01", "--out", str(tmp_path / "out"))
    assert code == 2 and "it has no variable 'hinge.ddFx'" in err and "build it again with `shellbody build-fmu`" in err
    assert len(err.strip().splitlines()) == 1


def test_a_discarded_step_is_retried_with_smaller_steps(capsys, tmp_path):
    path = scene_with_faulty_shell(tmp_path, "discard")
    code, out, err = run(capsys, "cosim", str(path), "--end", "0.01", "--macro-step", "1e-3", "--json",
                         "--out", str(tmp_path / "out"))
    assert code == 0, err
    summary = json.loads(out)
    assert summary["macro_steps"] > 10      # the steps near the fault were split, down to H/4
    assert summary["split_macro_steps"] >= 1   # and the summary says so, with a warning
    assert "macro steps of 0.001 s were split into smaller ones" in err
    rows = (tmp_path / "out" / "cosim_timeseries.csv").read_text().splitlines()
    assert float(rows[-1].split(",")[0]) == pytest.approx(0.01)


@pytest.mark.parametrize("kind", ["native", "python"])
def test_an_fmus_log_goes_to_stderr_and_json_stays_json(capsys, tmp_path, monkeypatch, kind):
    """The shell FMU discards macro steps of 50 ms (its Newton fails) and logs why; with --json the
    reason reaches stderr, in the warning that steps were split, and stdout holds the JSON summary
    alone.  Before the master asked for the status log categories, the python kind's reason was lost
    (pythonfmu logs only with logging on) and the native kind's came as fmpy's raw lines."""
    monkeypatch.setenv("SHELLBODY_FMU_KIND", kind)
    code, out, err = run(capsys, "cosim", "double_pendulum", "--end", "0.1", "--macro-step", "0.05", "--json",
                         "--out", str(tmp_path / "out"))
    assert code == 0, err
    assert json.loads(out)["split_macro_steps"] >= 1
    assert "returned fmi2Discard from doStep at t = 0 (H = 0.05): doStep from t = 0" in err
    assert "with h = 0.05 failed" in err


def test_an_fmu_error_stops_the_run_with_a_message_and_keeps_the_results(capsys, tmp_path):
    path = scene_with_faulty_shell(tmp_path, "error")
    code, out, err = run(capsys, "cosim", str(path), "--end", "0.01", "--macro-step", "1e-3",
                         "--out", str(tmp_path / "out"))
    assert code == 2
    assert "FMU 'shell'" in err and "t = 0.005" in err and len(err.strip().splitlines()) == 1
    rows = (tmp_path / "out" / "cosim_timeseries.csv").read_text().splitlines()
    assert len(rows) == 1 + 6 and float(rows[-1].split(",")[0]) == pytest.approx(0.005)


def test_penalty_coupling_is_the_explicit_baseline():
    from shellbody.fmu.penalty_coupling import PenaltyCoupling

    scene = load_scene(shipped_scene("double_pendulum"))
    end, H = 0.05, 2.5e-4
    scene.simulation.end, scene.simulation.step = end, H
    co = PenaltyCoupling(scene, stiffness=1e6, damping_time=1e-3)
    angles, drift = [], 0.0
    for _ in range(int(round(end / H))):
        drift = max(drift, co.step(H).position_residual)
        angles.append(co.joint_angle("ground_hinge"))
    reference = [r.values["shell_angle"] for r in Transient(scene).steps()][1:]
    err = np.abs(np.array(angles) - np.array(reference)).max()
    print(f"\npenalty k = 1e6, H = 0.25 ms: angle error {err:.1e} rad, joint gap {drift:.1e} m")
    # one doStep per macro step, no rollback; the joints open by about F / k
    assert co.fmu_calls() == int(round(end / H))
    assert 1e-6 < drift < 1e-2
    assert err < 1e-2


def test_a_diverging_penalty_coupling_stops_naming_the_joint_that_opened(capsys, tmp_path):
    """Penalty coupling with 4 substeps at H = 1 ms diverges. Before, the run went on to its end (exit 0)
    with the joints 1.34 m open and the shell at 2670 rad/s, after warnings only; now it stops once a
    joint opens by more than 1% of the model's size, keeping the results up to there."""
    code, out, err = run(capsys, "cosim", "double_pendulum", "--coupling", "penalty", "--substeps", "4",
                         "--end", "0.1", "--out", str(tmp_path / "out"))
    assert code == 2 and "penalty coupling: joint '" in err and "the explicit exchange diverged" in err
    assert "one substep" in err and "Traceback" not in err
    rows = (tmp_path / "out" / "cosim_timeseries.csv").read_text().splitlines()
    assert 10 < len(rows) and float(rows[-1].split(",")[0]) < 0.05


PD_CONTROLLER = '''
import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class PdController(Fmi2Slave):
    """torque = kp (amplitude sin(2 pi t) - theta) - kd omega, from the inputs at the step's start."""

    description = "PD joint controller for tests"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.theta = self.omega = self.torque = 0.0
        self.kp, self.kd, self.amplitude = 100.0, 10.0, 0.3
        for name, unit in (("theta", "rad"), ("omega", "rad/s")):
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        start=0.0, description=f"joint {name} ({unit})"))
        for name in ("kp", "kd", "amplitude"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable, description=name))
        self.register_variable(Real("torque", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.exact, start=0.0, description="drive torque (N.m)"))

    def do_step(self, current_time, step_size):
        target = self.amplitude * math.sin(2 * math.pi * current_time)
        self.torque = self.kp * (target - self.theta) - self.kd * self.omega
        return True
'''


def test_mixed_scene_with_a_controller_fmu_matches_the_monolithic_controller(capsys, tmp_path):
    from pythonfmu.builder import FmuBuilder

    script = tmp_path / "pd_controller.py"
    script.write_text(PD_CONTROLLER)
    FmuBuilder.build_FMU(script, dest=tmp_path / "pd.fmu")
    base = shipped_scene("double_pendulum").read_text()
    drive = base[base.index("[[loads]]"):base.index("[simulation]")]
    gains = "kp = 100.0\nkd = 10.0\n"
    monolithic = base.replace(drive, '[[controllers]]\nname = "pd"\njoint = "ground_hinge"\nframe = "shell.hinge"\n'
                                     + gains + 'target = "0.3*sin(2*pi*t)"\n\n')
    cosim = base.replace(drive, '[[fmus]]\nname = "pd"\nfile = "pd.fmu"\nparameters = { kp = 100.0, kd = 10.0 }\n\n'
                                '[[connections]]\nfrom = "joint.ground_hinge.angle"\nto = "pd.theta"\n\n'
                                '[[connections]]\nfrom = "joint.ground_hinge.rate"\nto = "pd.omega"\n\n'
                                '[[connections]]\nfrom = "pd.torque"\nto = "load.shell.hinge.Mz"\n\n')
    (tmp_path / "mono.toml").write_text(monolithic)
    (tmp_path / "cosim.toml").write_text(cosim)
    end = 0.3
    code, out, err = run(capsys, "run", str(tmp_path / "mono.toml"), "--end", str(end), "--json",
                         "--out", str(tmp_path / "mono"))
    assert code == 0, err
    code, out, err = run(capsys, "cosim", str(tmp_path / "cosim.toml"), "--end", str(end), "--macro-step", "1e-3",
                         "--json", "--out", str(tmp_path / "co"))
    assert code == 0, err
    import csv
    read = lambda p: list(csv.DictReader(open(p)))
    mono = read(tmp_path / "mono" / "timeseries.csv")
    co = read(tmp_path / "co" / "cosim_timeseries.csv")
    a = np.array([float(r["shell_angle"]) for r in mono])
    b = np.array([float(r["shell_angle"]) for r in co])
    assert len(a) == len(b)
    err = np.abs(a - b).max()
    print(f"\nPD controller: monolithic vs co-simulated (controller FMU, Gauss-Seidel, H = 1 ms): {err:.1e} rad")
    assert np.abs(a).max() > 0.1     # the controller really drives the pendulum
    assert err < 5e-3


def test_a_signal_fmu_that_outputs_nan_stops_the_run_naming_it(capsys, tmp_path):
    """The PD controller's torque turns NaN in its doStep from t = 5 ms: the run stops there naming
    the controller and its output (the NaN would otherwise reach the shell FMU, whose refusal names
    the shell)."""
    from pythonfmu.builder import FmuBuilder

    script = tmp_path / "nan_controller.py"   # its own module name: pythonfmu's slaves share the process
    script.write_text(PD_CONTROLLER.replace("        return True",
                                            "        self.torque = self.torque if current_time < 0.0045 else "
                                            "math.nan\n        return True"))
    FmuBuilder.build_FMU(script, dest=tmp_path / "pd.fmu")
    base = shipped_scene("double_pendulum").read_text()
    scene = base.replace(base[base.index("[[loads]]"):base.index("[simulation]")],
                         '[[fmus]]\nname = "pd"\nfile = "pd.fmu"\n\n'
                         '[[connections]]\nfrom = "joint.ground_hinge.angle"\nto = "pd.theta"\n\n'
                         '[[connections]]\nfrom = "pd.torque"\nto = "load.shell.hinge.Mz"\n\n')
    (tmp_path / "cosim.toml").write_text(scene)
    code, out, err = run(capsys, "cosim", str(tmp_path / "cosim.toml"), "--end", "0.01", "--macro-step", "1e-3",
                         "--out", str(tmp_path / "co"))
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "FMU 'pd' gave nan for 'torque' after 6 doSteps" in err and "results up to t = 0.005" in err


def test_non_finite_kinematics_from_a_shell_fmu_stop_the_step_naming_it(monkeypatch):
    """A foreign shell FMU whose kinematics turn NaN (ours discard such a step themselves)."""
    from shellbody.fmu.fmus import CouplingError

    co = ConstraintCoupling(load_scene(shipped_scene("double_pendulum")))
    try:
        shell = co.fmus["shell"]
        def second_interface_nan(component, refs, n, values):
            values[:n] = [0.0] * 13 + [float("nan")] * (n - 13)
            return 0

        monkeypatch.setattr(shell.fmu, "fmi2GetReal", second_interface_nan)
        with pytest.raises(CouplingError, match="FMU 'shell' gave non-finite kinematics for interface 'tip'"):
            co.step(1e-3)
    finally:
        monkeypatch.undo()
        co.close()


def test_kinematics_are_read_again_after_a_call_that_may_change_them_and_only_then(monkeypatch):
    """A shell FMU's interface kinematics and the master's frame poses are kept between the calls
    that may change them (a doStep, new loads, a restore): probes and coupling iterations read them
    once, and a restored state gives the poses from before the step."""
    co = ConstraintCoupling(load_scene(shipped_scene("double_pendulum")))
    try:
        shell, reads = co.fmus["shell"], []
        real = shell.fmu.fmi2GetReal
        monkeypatch.setattr(shell.fmu, "fmi2GetReal",
                            lambda c, refs, n, values: reads.append(list(refs[:n])) or real(c, refs, n, values))
        kinematics = lambda: sum(r == list(shell.kin.refs) for r in reads)
        before = co.frame_poses()
        co.frame_poses(), co.joint_angle_and_rate("plate_hinge"), co.joint_angle_and_rate("ground_hinge")
        assert kinematics() <= 1 and co.master.poses() is co.master.poses()
        snap, master_before = co.snapshot(), co.master.poses()
        co.step(1e-3)
        read = kinematics()
        after = co.frame_poses()
        assert kinematics() == read and co.master.poses() is not master_before
        tip = lambda poses: poses[("shell", "tip")][0].p
        assert np.abs(tip(after) - tip(before)).max() > 1e-9
        co.restore(snap)
        assert np.array_equal(tip(co.frame_poses()), tip(before)) and kinematics() == read + 1
        co.release(snap)
    finally:
        monkeypatch.undo()
        co.close()


def test_the_manipulator_co_simulates_like_the_monolithic_run():
    scene = load_scene(shipped_scene("manipulator"))
    end, H = 0.2, 1e-3
    scene.simulation.end = end
    co = ConstraintCoupling(scene)
    angles, drift = [], 0.0
    for _ in range(int(round(end / H))):
        drift = max(drift, co.step(H).position_residual)
        angles.append(co.joint_angle("shaft"))
    reference = [r.values["shaft_angle"] for r in Transient(scene).steps()][1:]
    err = np.abs(np.array(angles) - np.array(reference)).max()
    print(f"\nmanipulator cosim vs monolithic, H = 1 ms, {end} s: {err:.1e} rad, drift {drift:.1e} m")
    assert np.ptp(reference) > 0.01
    assert err <= 1e-3 and drift <= 1e-6


STAGE = '''
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class Stage(Fmi2Slave):
    """y = the input x read at the step's start; steps counts the doSteps that were kept."""

    description = "pass-through stage for tests"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x = self.y = self.steps = 0.0
        self.register_variable(Real("x", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                    start=0.0, description="input (1)"))
        for name in ("y", "steps"):
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.exact, start=0.0, description=f"{name} (1)"))

    def do_step(self, current_time, step_size):
        self.y, self.steps = self.x, self.steps + 1
        return True
'''


def scene_with_two_stages(tmp_path, base_text, order):
    """The scene plus two chained signal FMUs: joint angle -> a -> b (pythonfmu state = their variables)."""
    from pythonfmu.builder import FmuBuilder

    for name in ("a", "b"):
        script = tmp_path / f"stage_{name}.py"     # one module name per FMU: they share a process
        script.write_text(STAGE)
        FmuBuilder.build_FMU(script, dest=tmp_path / f"{name}.fmu", canGetAndSetFMUstate=True)
    extra = ('[[fmus]]\nname = "a"\nfile = "a.fmu"\n\n[[fmus]]\nname = "b"\nfile = "b.fmu"\n\n'
             '[[connections]]\nfrom = "joint.ground_hinge.angle"\nto = "a.x"\n\n'
             '[[connections]]\nfrom = "a.y"\nto = "b.x"\n\n')
    text = base_text.replace("[simulation]", extra + f'[simulation]\nsignal_order = "{order}"')
    path = tmp_path / f"stages_{order}.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("order", ["gauss-seidel", "jacobi"])
def test_signal_fmus_in_gauss_seidel_or_jacobi_order(tmp_path, order):
    from shellbody.fmu.stepping import advance

    co = ConstraintCoupling(load_scene(scene_with_two_stages(tmp_path, shipped_scene("double_pendulum").read_text(),
                                                               order)))
    angles = []
    for _ in range(4):
        angles.append(co.joint_angle("ground_hinge"))
        advance(co, 1e-3)
    b = co.signals.fmus["b"].get("y")
    # Gauss-Seidel: b reads a's output of this step; Jacobi: a's output of the step before
    expected = angles[-1] if order == "gauss-seidel" else angles[-2]
    assert b == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert angles[-1] != pytest.approx(angles[-2], rel=1e-6)


def test_a_retried_step_rolls_back_the_signal_fmus_too(capsys, tmp_path):
    faulty = scene_with_faulty_shell(tmp_path, "discard")
    path = scene_with_two_stages(tmp_path, faulty.read_text(), "gauss-seidel")
    co = ConstraintCoupling(load_scene(path))
    from shellbody.fmu.stepping import advance

    kept = 0
    while co.t < 0.01 - 1e-12:
        kept += len(advance(co, 1e-3))
    assert kept > 10        # steps near the fault were split and retried
    # each stage stepped exactly once per kept macro step: the discarded attempts were rolled back
    assert co.signals.fmus["a"].get("steps") == kept == co.signals.fmus["b"].get("steps")
    assert co.signals.fmus["a"].calls > kept


def test_adaptive_macro_steps_end_at_an_end_off_their_dyadic_sizes(capsys, tmp_path):
    """Macro steps of 3 ms to an end of 10 ms: the last one is the 1 ms left (rounded down to the
    dyadic sizes, what was left fell by quarters, 0.75, 0.19, 0.047 ms ... to 7e-10 s, where the
    coupling failed)."""
    code, out, err = run(capsys, "cosim", "double_pendulum", "--end", "0.01", "--macro-step", "3e-3", "--adaptive",
                         "--tolerance", "1e-4", "--json", "--out", str(tmp_path))
    assert code == 0, err
    rows = (tmp_path / "cosim_timeseries.csv").read_text().splitlines()[1:]
    times = [float(r.split(",")[0]) for r in rows]
    assert times[-1] == pytest.approx(0.01) and np.diff(times).min() > 5e-4


def test_adaptive_macro_steps_by_step_doubling(capsys, tmp_path):
    code, out, err = run(capsys, "cosim", "double_pendulum", "--end", "0.04", "--macro-step", "4e-3", "--adaptive",
                         "--tolerance", "1e-5", "--json", "--out", str(tmp_path / "adaptive"))
    assert code == 0, err
    import csv
    rows = list(csv.DictReader(open(tmp_path / "adaptive" / "cosim_timeseries.csv")))[1:]
    sizes = {round(float(r["macro_step"]) / 4e-3, 9) for r in rows[:-1]}
    assert all(np.log2(1 / s) == int(np.log2(1 / s)) for s in sizes)   # dyadic sizes 4 ms / 2^k
    assert max(sizes) < 1                                              # 4 ms was rejected
    assert float(rows[-1]["t"]) == pytest.approx(0.04)
    code, out, err = run(capsys, "cosim", "double_pendulum", "--end", "0.04", "--macro-step", "2.5e-4", "--json",
                         "--out", str(tmp_path / "fine"))
    fine = list(csv.DictReader(open(tmp_path / "fine" / "cosim_timeseries.csv")))[-1]
    diff = abs(float(rows[-1]["tip_x"]) - float(fine["tip_x"]))
    print(f"\nadaptive (tol 1e-5 m): {len(rows)} accepted steps of sizes {sorted(sizes)} x 4 ms; "
          f"tip x differs from H = 0.25 ms by {diff:.1e} m")
    assert diff < 1e-5     # below the per-step tolerance


def moving_double_pendulum(substeps: int = 1):
    """The co-simulated double pendulum after 30 ms (moving, deformed, turned), with what a macro
    step from there uses: the joint rows, each body's axes and the saved start state."""
    from shellbody.fmu.stepping import advance

    co = ConstraintCoupling(load_scene(shipped_scene("double_pendulum")), substeps=substeps)
    for _ in range(30):
        advance(co, 1e-3)
    poses = co.frame_poses()
    rows = co.constraint_values(poses, co.t)[2]
    axes = {b: poses[(b, frames[0])][0].A for b, frames in co.coupled_frames.items()}
    saved = co._save_bodies()
    return co, rows, axes, saved


@pytest.mark.parametrize("substeps", [1, 4])   # the linear scheme, and the continuous quadratic one
def test_the_assembled_interface_jacobian_matches_finite_differences_of_the_residual(substeps):
    from shellbody.fmu.interface_jacobian import InterfaceJacobian, step_geometry

    co, rows, axes, saved = moving_double_pendulum(substeps)
    H, scheme = 1e-3, co.scheme
    loads = co.step_loads(rows, co.t, H, scheme, co.lam_end)
    base = co._trial(co._predictor(H, scheme), loads, saved, H)
    jac = InterfaceJacobian(co.coupled_frames, H)
    geometry = step_geometry(co.coupled_frames, loads, co.m, axes, H)
    co._measure_responses(jac, base, saved, H, geometry, exact=True)
    J = jac.assemble(geometry)
    full = np.empty_like(J)
    for i in range(len(base.x)):
        d = 1e-3 * max(1.0, abs(base.x[i]))
        x = base.x.copy()
        x[i] += d
        full[:, i] = (co._trial(x, loads, saved, H).r - base.r) / d
    rel = np.linalg.norm(J - full) / np.linalg.norm(full)
    print(f"\nassembled vs full finite-difference Jacobian ({scheme.name}): relative difference {rel:.1e}")
    assert rel < 1e-2


def test_responses_from_directional_derivatives_cost_no_steps_and_approach_the_measured_ones():
    from shellbody.fmu.interface_jacobian import InterfaceJacobian, step_geometry

    co, rows, axes, saved = moving_double_pendulum()
    assert co.fmus["shell"].directional
    differences = []
    for H in (1e-3, 2.5e-4):
        loads = co.step_loads(rows, co.t, H)
        base = co._trial(co._predictor(1e-3, co.scheme), loads, saved, H)
        J = {}
        for exact in (True, False):
            jac, calls = InterfaceJacobian(co.coupled_frames, H), co.fmu_calls()
            geometry = step_geometry(co.coupled_frames, loads, co.m, axes, H)
            co._measure_responses(jac, base, saved, H, geometry, exact=exact)
            J[exact] = jac.assemble(geometry)
            # the shell: one doStep for each input the multipliers move (of 2 frames x 12 loads and rates,
            # all but the torque about each hinge's axis and its rate, where the frames have not tilted
            # out of the hinges' plane), or none
            moved = int(geometry.moved("shell").sum())
            assert 20 <= moved <= 24 and co.fmu_calls() - calls == (moved if exact else 0)
        differences.append(np.linalg.norm(J[False] - J[True]) / np.linalg.norm(J[True]))
    print(f"\nJacobian from the shell's mobility vs measured: {differences[0]:.2f} (H = 1 ms), "
          f"{differences[1]:.2f} (H = 0.25 ms) relative")
    # the instantaneous mobility misses the elastic modes' dynamics within the step: a rough guess that
    # improves as H shrinks, refined (or replaced by a measurement) during the Newton iteration
    assert differences[1] < 0.5 * differences[0]


def test_cosim_writes_vtu_snapshots_like_the_monolithic_run(capsys, tmp_path):
    import meshio

    # Newton at the default |r| <= 1e-4 leaves the joint forces, from which the stresses are recovered,
    # round-off dependent: the snapshot stress moved from 4.3% to 6.7% and 10.9% of its peak away from
    # `run` with reduced bodies equal to 1e-9; from 1e-5 down it is the coupling scheme's own 3.4-3.5%
    # (docs/cosim.md), so the comparison is made there
    for command, folder, extra in (("cosim", "co", ["--coupling-tolerance", "1e-5"]), ("run", "mono", [])):
        code, out, err = run(capsys, command, "double_pendulum", "--end", "0.25", "--json",
                             "--out", str(tmp_path / folder), *extra)
        assert code == 0, err
    # cosim and run write to different file names, so their outputs do not mix
    co, mono = (meshio.read(tmp_path / f) for f in ("co/cosim_shell_t0.2500.vtu", "mono/shell_t0.2500.vtu"))
    gap = np.abs(co.points - mono.points).max()
    elastic = np.abs(mono.point_data["elastic_displacement"]).max()
    stress = np.abs(co.point_data["von_mises_top"] - mono.point_data["von_mises_top"]).max()
    print(f"\nVTU at 0.25 s, cosim vs run: positions {gap:.1e} m apart, elastic displacement up to {elastic:.1e} m, "
          f"top von Mises {stress:.1e} Pa apart (of {mono.point_data['von_mises_top'].max():.1e})")
    assert gap < 1e-4
    assert np.abs(co.point_data["elastic_displacement"] - mono.point_data["elastic_displacement"]).max() \
        < 0.05 * elastic
    assert stress < 0.05 * mono.point_data["von_mises_top"].max()


def test_a_discard_that_needs_a_stateless_signal_fmu_rolled_back_stops_with_both_reasons(capsys, tmp_path):
    from pythonfmu.builder import FmuBuilder

    script = tmp_path / "stage_stateless.py"
    script.write_text(STAGE)
    FmuBuilder.build_FMU(script, dest=tmp_path / "stateless.fmu", canGetAndSetFMUstate=False)
    text = scene_with_faulty_shell(tmp_path, "discard").read_text().replace(
        "[simulation]", '[[fmus]]\nname = "s"\nfile = "stateless.fmu"\n\n'
                        '[[connections]]\nfrom = "joint.ground_hinge.angle"\nto = "s.x"\n\n[simulation]')
    path = tmp_path / "stateless_discard.toml"
    path.write_text(text)
    code, out, err = run(capsys, "cosim", str(path), "--end", "0.01", "--macro-step", "1e-3",
                         "--out", str(tmp_path / "out"))
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "FMU 'shell' returned fmi2Discard" in err and "FMU 's' cannot be rolled back" in err
    assert "results up to t = 0.005" in err
    rows = (tmp_path / "out" / "cosim_timeseries.csv").read_text().splitlines()
    assert float(rows[-1].split(",")[0]) == pytest.approx(0.005)   # the steps before the discard are kept


BROKEN = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Broken(Fmi2Slave):
    """A stage whose {call} fails from t = 3 ms on."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._x, self._y, self.broken = 0.0, 0.0, False
        self.register_variable(Real("x", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                    start=0.0, getter=lambda: self._x, setter=self._set_x))
        self.register_variable(Real("y", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    getter=self._get_y))

    def _set_x(self, value):
        if self.broken and {call!r} == "setReal":
            raise RuntimeError("injected setReal failure")
        self._x = value

    def _get_y(self):
        if self.broken and {call!r} == "getReal":
            raise RuntimeError("injected getReal failure")
        return self._y

    def do_step(self, current_time, step_size):
        self._y, self.broken = self._x, current_time >= 0.003 - 1e-12
        return True
'''


@pytest.mark.parametrize("call", ["getReal", "setReal"])
def test_a_signal_fmu_whose_get_or_set_fails_stops_the_run_in_one_line(capsys, tmp_path, call):
    from pythonfmu.builder import FmuBuilder

    script = tmp_path / f"broken_{call}.py"
    script.write_text(BROKEN.format(call=call))
    FmuBuilder.build_FMU(script, dest=tmp_path / "broken.fmu", canGetAndSetFMUstate=True)
    text = shipped_scene("double_pendulum").read_text().replace(
        "[simulation]", '[[fmus]]\nname = "b"\nfile = "broken.fmu"\n\n'
                        '[[connections]]\nfrom = "joint.ground_hinge.angle"\nto = "b.x"\n\n'
                        '[[connections]]\nfrom = "b.y"\nto = "load.plate.hinge.Mz"\n\n[simulation]')
    path = tmp_path / f"broken_{call}.toml"
    path.write_text(text)
    code, out, err = run(capsys, "cosim", str(path), "--end", "0.01", "--macro-step", "1e-3",
                         "--out", str(tmp_path / "out"))
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "FMU 'b' returned fmi2" in err and f"fmi2{call[:3].capitalize()}Real('{'x' if call == 'setReal' else 'y'}')" in err
    assert "results up to t = " in err and "Traceback" not in err


def light_plate_scene(tmp_path, factor=1e-3):
    text = shipped_scene("double_pendulum").read_text().replace(
        "[bodies.shell]", f"[materials.light]\nE = 210.0e9\nnu = 0.3\nrho = {7850.0 * factor}\n\n[bodies.shell]")
    path = tmp_path / "light_plate.toml"
    path.write_text(text.replace('box = { material = "steel"', 'box = { material = "light"'))
    return load_scene(path)


def test_a_light_rigid_body_gets_substeps_and_the_accuracy_of_run(tmp_path):
    from shellbody.errors import ShellbodyWarning
    from shellbody.fmu.cosim_run import CosimRun

    scene = light_plate_scene(tmp_path)
    reference = np.array([(r.values["shell_angle"], r.values["plate_angle"])
                          for r in Transient(scene, end=0.3, step=1e-4).steps()][::10])
    errors = {}
    for substeps in (None, 1):
        with pytest.warns(ShellbodyWarning, match="rigid body 'plate' weighs 6.4e-04 of the flexible body 'shell'"):
            run = CosimRun(scene, end=0.3, macro_step=1e-3, substeps=substeps)
        angles = np.unwrap(np.array([(r.values["shell_angle"], r.values["plate_angle"]) for r in run.steps()]), axis=0)
        errors[substeps] = np.abs(angles - reference[:len(angles)]).max()
    monolithic = np.array([(r.values["shell_angle"], r.values["plate_angle"]) for r in Transient(scene, end=0.3).steps()])
    print(f"\nlight plate over 0.3 s: cosim error {errors[None]:.1e} rad with 4 substeps, {errors[1]:.1e} with 1; "
          f"run at h = 1 ms {np.abs(monolithic - reference[:len(monolithic)]).max():.1e}")
    assert errors[None] <= np.abs(monolithic - reference[:len(monolithic)]).max()   # at least run's accuracy
    assert errors[None] < errors[1] / 5


def test_a_closed_coupling_refuses_calls_into_its_fmus_instead_of_crashing():
    """fmpy unloads an FMU's library when it frees the instance; a call after close() (a script that
    reads run.coupling after CosimRun.steps() ended) jumped into the unloaded code: a segmentation
    fault, measured. It is refused, naming the FMU, and a second close is harmless."""
    from shellbody.fmu.cosim_run import CosimRun
    from shellbody.fmu.fmus import CouplingError

    run = CosimRun(load_scene(shipped_scene("double_pendulum")), end=2e-3, macro_step=1e-3)
    records = list(run.steps())
    assert len(records) == 3
    co = run.coupling
    with pytest.raises(CouplingError, match="FMU 'shell' is closed"):
        co.energies()
    with pytest.raises(CouplingError, match="FMU 'shell' is closed"):
        co.step(1e-3)
    co.close()


def test_the_continuous_schemes_first_step_starts_from_a_short_linear_step():
    """Before, the first macro step (nothing to continue from) was solved with the linear multipliers
    and all its substeps: on the double pendulum at H = 16 ms with 16 substeps Newton diverged
    (residual 72 after 12 iterations) and the step was retried as halves. It now starts from the mean
    multipliers of a one-substep linear step of H / 16, rolled back, and converges."""
    scene = load_scene(shipped_scene("double_pendulum"))
    run = list(Transient(scene, end=0.016, step=1e-4).steps())[-1].values
    co = ConstraintCoupling(scene, substeps=16)
    try:
        first = co.step(16e-3)
        assert first.residual <= co.tol and co.t == pytest.approx(16e-3)
        assert co.substeps == 16 and co.fmus["shell"].get("substeps") == 16   # the probe's one substep undone
        angles = np.array([co.joint_angle("ground_hinge"), co.joint_angle("plate_hinge")])
    finally:
        co.close()
    expected = np.array([run["shell_angle"], run["plate_angle"]])   # -3.74e-3 and -3.68e-3 rad
    assert np.abs(angles - expected).max() < 1e-4                    # 3.8e-5 and 7.3e-5
