"""The two kinds of shell FMU: the native one gives the same answers as the Python one; both are
strict FMI 2.0 under host mistakes; the native one runs in a C host with an empty environment and
rebuilds from its sources."""
import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from ctypes import byref, c_char_p
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2FMUstate

from conftest import OPEN_FMUS
from test_fmu_c_host import assert_host_run, run_in_c_host

from shellbody.errors import SceneError, ShellbodyWarning
from shellbody.fmu import fmus, status_guard
from shellbody.fmu.builder import build_fmu
from shellbody.fmu.cosim_run import CosimRun
from shellbody.fmu.native_builder import c_compiler
from shellbody.fmu.variables import input_names
from shellbody.scene.loader import load_scene, shipped_scene

pytestmark = pytest.mark.skipif(c_compiler() is None, reason="needs a C compiler")
FMI_ERROR, FMI_DISCARD = 3, 2
FOREIGN_HANDLES = Path(__file__).with_name("c_host") / "foreign_handles.py"
CALL_FUZZ = Path(__file__).with_name("c_host") / "call_fuzz.py"
BAD_INSTANTIATE = Path(__file__).with_name("c_host") / "bad_instantiate.py"
UNLOAD_BETWEEN_INSTANCES = Path(__file__).with_name("c_host") / "unload_between_instances.py"
GLOBAL_SCOPE = Path(__file__).with_name("c_host") / "global_scope.py"
RESOURCE_LOCATIONS = Path(__file__).with_name("c_host") / "resource_locations.py"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    d = tmp_path_factory.mktemp("native")
    scene = shipped_scene("double_pendulum")
    return {kind: build_fmu(scene, "shell", d / f"{kind}.fmu", energies=True, kind=kind) for kind in ("native", "python")}


class Slave:
    """One FMU instance through fmpy, initialised with ``start`` (name -> value)."""

    def __init__(self, path, start=None, start_time=0.0, logging=False):
        self.md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(path),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="shell")
        self.fmu.instantiate(loggingOn=logging)
        OPEN_FMUS.append(self.fmu)
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        for name, value in (start or {}).items():
            (self.fmu.setInteger if name == "substeps" else self.fmu.setReal)([self.vr[name]], [value])
        self.fmu.exitInitializationMode()

    def refs(self, names):
        return [self.vr[n] for n in names]

    def replay(self, history, inputs):
        """Outputs after every step of ``history``: (t, H, input values)."""
        rows = []
        for t, H, values in history:
            self.fmu.setReal(self.refs(inputs), list(values))
            self.fmu.doStep(t, H)
            rows.append(self.fmu.getReal(self.refs(self.outputs)))
        return np.array(rows)


def recorded_cosim_loads(end):
    """The loads the double pendulum's co-simulation gave its shell FMU at each accepted step."""
    history, original = {}, fmus.ShellFmu.step

    def step(self, t, H):
        history[t] = (t, H, self.fmu.getReal(list(self.inputs.refs)))   # the last doStep from t is the accepted one
        return original(self, t, H)

    fmus.ShellFmu.step = step
    try:
        scene = load_scene(shipped_scene("double_pendulum"))
        run = CosimRun(scene, end=end, macro_step=1e-3)
        start = {"substeps": 1, **{f"g{c}": float(v) for c, v in zip("xyz", scene.simulation.gravity)}}   # as the coupling's
        for _ in run.steps():
            pass
    finally:
        fmus.ShellFmu.step = original
    return [history[t] for t in sorted(history)], start


def torque_step_loads(end, H=1e-3):
    names = input_names(["hinge", "tip"])
    values = np.zeros(len(names))
    out = []
    for k in range(int(round(end / H))):
        values[names.index("hinge.Mz")] = 200.0 if k * H >= 0.25 else 0.0
        values[names.index("tip.Fy")] = -50.0 * np.sin(6 * k * H)
        values[names.index("tip.dFy")] = -300.0 * np.cos(6 * k * H)   # the rate inputs, held over the step
        values[names.index("tip.ddFy")] = 1800.0 * np.sin(6 * k * H)
        out.append((k * H, H, values.copy()))
    return out, {"gy": -9.81}


@pytest.mark.parametrize("loads", ["cosim", "torque step"])
def test_native_and_python_fmus_agree_to_1e_9(built, loads):
    history, start = recorded_cosim_loads(1.0) if loads == "cosim" else torque_step_loads(1.0)
    assert len(history) == 1000
    if loads == "torque step":
        # From about 0.75 s the torque-driven shell spins fast enough (105 rad/s at 0.54 s, warned) for its
        # softened high modes to amplify step-to-step noise: the two kinds, whose arithmetic differs in
        # round-off only, part from 7e-14 at 0.76 s to 1e-11 at 0.8 s and 3e-9 at 1 s, and one kind's
        # results move by 2.5e-8 at 1 s with the Newton tolerance.  Smooth perturbations (1e-13 rad/s of
        # initial spin) do not grow.  So the kinds are compared where noise is not amplified.
        history = history[:750]
    inputs = input_names(["hinge", "tip"])
    native, python = Slave(built["native"], start), Slave(built["python"], start)
    assert native.outputs == python.outputs
    a, b = native.replay(history, inputs), python.replay(history, inputs)
    # relative to the largest magnitude, over the run, of the outputs of the same unit: a pinned point's
    # coordinate that stays within 5e-8 m of zero is measured against the body's positions
    unit = {v.name: v.unit for v in native.md.modelVariables}
    units = np.array([unit[n] for n in native.outputs])
    family = {u: np.abs(b[:, units == u]).max() for u in set(units)}
    scale = np.array([family[u] for u in units])
    rel = np.abs(a - b).max(axis=0) / np.where(scale > 0, scale, 1.0)
    worst = int(np.argmax(rel))
    print(f"\n{loads}: worst output {native.outputs[worst]}, relative difference {rel[worst]:.1e}, "
          f"its largest magnitude {scale[worst]:.2e}")
    assert np.ptp(b[:, native.outputs.index("hinge.wz")]) > 0.1   # the shell really moves
    assert rel.max() <= 1e-9


@pytest.mark.parametrize("tolerance", [1e-8, 1e-11])
def test_adaptive_steps_and_directional_derivatives_agree(built, tolerance):
    """At 1e-11 the adaptive steps shrink below a substep, and the native FMU's last step of a doStep
    passed its end (the state was then labelled with the end): 31% of the outputs differed, before."""
    history, start = torque_step_loads(0.1)
    start = {**start, "tolerance": tolerance}
    inputs = input_names(["hinge", "tip"])
    native, python = Slave(built["native"], start), Slave(built["python"], start)
    a, b = native.replay(history, inputs), python.replay(history, inputs)
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max())
    acc = [f"{i}.{c}" for i in ("hinge", "tip") for c in ("ax", "ay", "az", "alphax", "alphay", "alphaz")]
    loads = [f"{i}.{c}" for i in ("hinge", "tip") for c in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")]
    mobility = {kind: np.column_stack([s.fmu.getDirectionalDerivative(s.refs(acc), [s.vr[k]], [1.0]) for k in loads])
                for kind, s in (("native", native), ("python", python))}
    np.testing.assert_allclose(mobility["native"], mobility["python"], rtol=1e-9, atol=1e-9 * np.abs(mobility["python"]).max())


@pytest.mark.parametrize("kind", ["native", "python"])
def test_every_declared_capability_is_in_every_binary(built, kind):
    names = zipfile.ZipFile(built[kind]).namelist()
    folders = {n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") == 2}
    assert folders == {"linux64"}   # pythonfmu's stock win64 binary has no directional derivatives: left out
    assert read_model_description(built[kind]).coSimulation.providesDirectionalDerivative


def expect_error(call, *args, status=FMI_ERROR):
    with pytest.raises(FMICallException) as err:
        call(*args)
    assert err.value.status == status


@pytest.mark.parametrize("kind", ["native", "python"])
def test_host_mistakes_return_fmi2error_and_leave_the_instance_usable(built, kind):
    s = Slave(built[kind])
    f, vr = s.fmu, s.vr
    expect_error(f.getReal, [10 ** 6])                                     # unknown value reference
    expect_error(f.setReal, [vr["hinge.x"]], [1.0])                         # an output
    expect_error(f.setReal, [vr["mobility.hinge.ax.hinge.Fx"]], [1.0])      # a local
    expect_error(f.setInteger, [vr["hinge.Fx"]], [1])                       # the wrong type
    expect_error(f.getInteger, [vr["hinge.Fx"]])
    expect_error(f.getBoolean, [vr["hinge.Fx"]])
    expect_error(f.setReal, [vr["damping_ratio"]], [0.1])                   # fixed, after initialization
    expect_error(f.setReal, [vr["newton_tolerance"]], [float("nan")])       # tunable, NaN
    expect_error(f.setReal, [vr["tolerance"]], [-1.0])                      # tunable, out of range
    expect_error(f.setInteger, [vr["substeps"]], [0])
    expect_error(f.setInteger, [vr["substeps"]], [10 ** 7])                 # above its max: a doStep of hours
    expect_error(f.setReal, [vr["hinge.Fx"]], [float("inf")])               # a non-finite input
    state = f.getFMUstate()
    good = f.serializeFMUstate(state)
    for garbage in (b"garbage", good[:-3], good[:40] + bytes(len(good) - 40)):
        expect_error(f.deSerializeFMUstate, garbage)
    expect_error(f.doStep, 0.0, 0.0, status=FMI_DISCARD)                   # h = 0: discarded, not fatal
    expect_error(f.doStep, 0.5, 1e-3, status=FMI_DISCARD)                  # not the FMU's time
    f.doStep(0.0, 1e-3)                                                     # and still usable
    f.setFMUstate(f.deSerializeFMUstate(good))
    f.doStep(0.0, 1e-3)
    assert np.isfinite(f.getReal(s.refs(s.outputs))).all()
    f.terminate()
    expect_error(f.doStep, 1e-3, 1e-3)                                      # after terminate
    OPEN_FMUS.remove(f)
    f.freeInstance()


@pytest.mark.parametrize("kind", ["native", "python"])
def test_a_state_from_another_fmu_is_refused(built, tmp_path, monkeypatch, kind):
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path))
    other = build_fmu(shipped_scene("double_pendulum"), "shell", tmp_path / "other.fmu", modes=4, kind=kind)
    a, b = Slave(built[kind]), Slave(other)
    bytes_b = b.fmu.serializeFMUstate(b.fmu.getFMUstate())
    expect_error(a.fmu.deSerializeFMUstate, bytes_b)
    a.fmu.doStep(0.0, 1e-3)


@pytest.mark.parametrize("kind", ["native", "python"])
def test_a_state_pointer_the_fmu_did_not_hand_out_is_refused(built, tmp_path, monkeypatch, kind):
    """Another FMU's state, one freed already and garbage get fmi2Error from every state call; none
    is read, written or freed (the native FMU copied from such a pointer with its own sizes)."""
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path))
    other = build_fmu(shipped_scene("double_pendulum"), "shell", tmp_path / "other.fmu", modes=4, kind=kind)
    a, b = Slave(built[kind]), Slave(other)
    freed = a.fmu.getFMUstate()
    copy = fmi2FMUstate(freed.value)
    a.fmu.freeFMUstate(freed)
    garbage = fmi2FMUstate(id(a))   # a valid address that is no state
    for state in (b.fmu.getFMUstate(), copy, garbage):
        expect_error(a.fmu.setFMUstate, state)
        expect_error(a.fmu.serializeFMUstate, state)
        expect_error(a.fmu.freeFMUstate, state)
        expect_error(lambda st: a.fmu.fmi2GetFMUstate(a.fmu.component, byref(st)), state)   # overwrite it
    shared = a.fmu.getFMUstate()   # a state is the FMU's: another instance of the same binary may take it
    c = FMU2Slave(guid=a.md.guid, unzipDirectory=a.fmu.unzipDirectory,
                  modelIdentifier=a.md.coSimulation.modelIdentifier, instanceName="c")
    c.instantiate()
    OPEN_FMUS.append(c)
    c.setupExperiment(startTime=0.0)
    c.enterInitializationMode()
    c.exitInitializationMode()
    c.setFMUstate(shared)
    c.freeFMUstate(shared)
    a.fmu.doStep(0.0, 1e-3)
    assert np.isfinite(a.fmu.getReal(a.refs(a.outputs))).all()


@pytest.mark.parametrize("kind", ["native", "python"])
def test_a_component_the_fmu_did_not_hand_out_gets_fmi2error_from_every_call(built, kind):
    """NULL (a host that goes on after a failed fmi2Instantiate) and an instance freed already (and
    freed twice): every call returns fmi2Error without touching it, and the binary still serves a new
    instance.  Before the instance registry the python kind's guard crashed on NULL in 19 calls."""
    proc = subprocess.run([sys.executable, str(FOREIGN_HANDLES), str(built[kind])], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(proc.stdout.splitlines()[-1])
    for component in ("null", "freed"):
        assert result[component] == {call: FMI_ERROR for call in result[component]}, component
    assert result["after"] == 0


@pytest.mark.parametrize("kind", ["native", "python"])
def test_fmi2instantiate_refuses_bad_arguments_without_crashing(built, kind):
    """Model Exchange, another GUID or none: no instance.  The python kind also needs its resources
    folder (none, not a file: URI, missing: no instance); the native kind needs none.  Without a name
    or callbacks an instance is made, and without callbacks it logs nothing, with logging on too.
    With pythonfmu alone the python kind aborted on a NULL name or resource location, crashed on a
    location that is not a file: URI, on a name that is not UTF-8 (the python kind refuses it now;
    the native kind, which makes no string of it, takes it), and on its first message without
    callbacks, and instantiated another GUID and Model Exchange."""
    proc = subprocess.run([sys.executable, str(BAD_INSTANTIATE), str(built[kind])], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(proc.stdout.splitlines()[-1])
    resources = kind == "native"   # whether a bad resource location still gives an instance
    assert result == {"model exchange": False, "another GUID": False, "no GUID": False, "no resources": resources,
                      "resources not a file URI": resources, "resources missing": resources, "no name": True,
                      "name not UTF-8": kind == "native",
                      "no callbacks, logging on": True,
                      "without callbacks": {"discarded step": FMI_DISCARD, "unknown value reference": FMI_ERROR,
                                            "step": 0}}


@pytest.mark.skipif(sys.platform != "linux", reason="the script loads the linux64 binary")
@pytest.mark.parametrize("kind", ["native", "python"])
def test_every_file_uri_form_of_the_resources_folder_instantiates_wherever_the_fmu_is_unzipped(built, kind, tmp_path):
    """FMI 2.0 asks an FMU to read file: URIs with and without the authority.  pythonfmu cuts "file://"
    and turns "%20" into spaces, and crashed the host (segmentation fault) on 16 of the first 18 cases:
    file:/p, file://localhost/p, and any folder whose path needs another escape.  The guard now hands
    it file:// and the decoded path, and refuses (with the reason) the paths it cannot pass on: a
    folder whose name holds "%20" itself, and one that is not UTF-8 (pythonfmu crashed on it)."""
    proc = subprocess.run([sys.executable, str(RESOURCE_LOCATIONS), str(built[kind]), str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rates = json.loads(proc.stdout.splitlines()[-1])
    assert len(rates) == 21 and rates["plain file:///"] > 1.0   # the torque turned the hinge
    refused = {case for case in rates if case.startswith(("x%20y", "not-UTF-8"))} if kind == "python" else set()
    assert {case for case, rate in rates.items() if rate is None} == refused
    assert all(rate == rates["plain file:///"] for case, rate in rates.items() if case not in refused)
    if refused:
        assert 'holds "%20", which pythonfmu reads as a space' in proc.stdout
        assert "resources folder is not UTF-8" in proc.stdout


def test_an_fmu_that_cannot_be_instantiated_is_a_scene_error_with_its_reason(built, tmp_path):
    """fmpy raises a bare Exception when fmi2Instantiate returns NULL (a traceback from the CLI,
    before); the master turns it into a SceneError with what the FMU logged."""
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(built["python"]) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            if not item.filename.endswith("slavemodule.txt"):
                dst.writestr(item, src.read(item))
    with pytest.raises(SceneError, match=r"FMU 'signal' \(.*broken.fmu\) could not be instantiated: "
                                         r"fmi2Instantiate: .*slavemodule.txt"):
        fmus.FmuInstance("signal", broken)


PYTHON_HOST_WITHOUT_SHELLBODY = """
import sys
sys.modules["shellbody"] = None   # a Python host in another environment: shellbody cannot be imported
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
md = read_model_description(sys.argv[1])
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]), modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="shell")
try:
    fmu.instantiate(loggingOn=False)
except Exception as error:
    print("refused:", error)
"""


def test_a_python_host_that_cannot_import_shellbody_is_told_where_the_slaves_python_is(built):
    """In a Python host the slave runs in the host's interpreter.  Where that cannot import shellbody,
    pythonfmu logged only the failed import, and only with logging on; the guard says which Python
    the FMU needs and the way out.  (Ecos 0.7.2, a C++ engine, went on after the NULL instance and
    gave zeros: a host must check fmi2Instantiate.)"""
    proc = subprocess.run([sys.executable, "-c", PYTHON_HOST_WITHOUT_SHELLBODY, str(built["python"])],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    library, path = status_guard.python_runtime()
    assert "refused: Failed to instantiate model" in proc.stdout
    assert ("fmi2Instantiate: the slave did not start in this host's Python" in proc.stdout
            and f"built with {library} and the import path {path}; run the host in that environment, or build the "
                "FMU with --kind native" in proc.stdout), proc.stdout


@pytest.mark.parametrize("kind", ["native", "python"])
def test_an_instance_outlives_its_binary_being_unloaded_and_loaded_again(built, kind):
    """A host that dlcloses the binary while an instance lives and loads it again for the next one
    (Ecos 0.7.2 between two instances of one FMU).  Before, the native kind's registry of instances
    came back empty with the reload, and every call on the first instance returned fmi2Error (Ecos
    went on, and reported wrong outputs for it); the python kind's guard was pinned already."""
    proc = subprocess.run([sys.executable, str(UNLOAD_BETWEEN_INSTANCES), str(built[kind])], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads(proc.stdout.splitlines()[-1]) == {"first": [0, 0, 0, 0], "second": [0, 0, 0, 0]}


@pytest.mark.skipif(sys.platform != "linux", reason="RTLD_GLOBAL's flat scope is Linux's")
@pytest.mark.parametrize("kind", ["native", "python", "native rebuilt by fmpy"])
def test_a_shell_fmu_runs_as_itself_beside_another_loaded_into_the_global_scope(built, kind, tmp_path, request):
    """Two different shell FMUs in one host that loads the first with RTLD_GLOBAL: the second must give
    what it gives alone.  Before they were linked -Bsymbolic, the second one's own references bound to
    the first one's symbols: the native kind checked its GUID against the first's and refused to
    instantiate (its body data, exported as BODY by both, bound the same way), and the
    python kind's guard, which finds its folder from the address of its fmi2Instantiate, looked for
    its inner library in the first one's folder.  Rebuilt by fmpy's CMake, without those flags, both
    binaries exported their body data and model, and the second refused to instantiate."""
    coupler = build_fmu(shipped_scene("four_bar"), "coupler", tmp_path / "coupler.fmu", energies=True,
                        kind=kind.split()[0])
    first_fmu = built[kind.split()[0]]
    if kind.endswith("fmpy"):
        if shutil.which("cmake") is None:
            pytest.skip("fmpy builds source FMUs with cmake")
        coupler, first_fmu = rebuilt_with_fmpy(coupler, tmp_path), request.getfixturevalue("rebuilt")
    outputs = {}
    for first in ("-", str(first_fmu)):
        out = tmp_path / f"alone{first == '-'}.npy"
        proc = subprocess.run([sys.executable, str(GLOBAL_SCOPE), first, str(coupler), str(out)], capture_output=True,
                              text=True, timeout=120)
        assert proc.returncode == 0, proc.stdout[-1000:] + proc.stderr[-2000:]
        outputs[first == "-"] = np.load(out)
    assert np.abs(outputs[True]).max() > 1.0 and np.array_equal(outputs[False], outputs[True])


@pytest.mark.skipif(shutil.which("readelf") is None or sys.platform != "linux", reason="needs readelf (binutils)")
def test_the_native_binary_is_never_unloaded_and_loads_on_glibc_2_14(built, tmp_path):
    """Pinned at link time (-z nodelete), not by dladdr and dlopen at run time: those, and
    pthread_once, asked glibc 2.34.  Its log, exp and pow asked 2.29 (Debian 10 and RHEL 8 have
    2.28): the determinant ratio is now scaled by frexp and the step factor a cbrt."""
    zipfile.ZipFile(built["native"]).extractall(tmp_path)
    binary = next((tmp_path / "binaries" / "linux64").glob("*.so"))
    dynamic = subprocess.run(["readelf", "-d", str(binary)], capture_output=True, text=True, check=True).stdout
    assert any("FLAGS_1" in line and "NODELETE" in line for line in dynamic.splitlines())
    symbols = subprocess.run(["readelf", "--dyn-syms", "-W", str(binary)], capture_output=True, text=True,
                             check=True).stdout
    versions = {tuple(map(int, v.split("."))) for v in re.findall(r"@GLIBC_([0-9.]+)", symbols)}
    assert versions and max(versions) <= (2, 14)   # memcpy


@pytest.mark.parametrize("kind", ["native", "python"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_call_sequences_never_crash_or_return_fatal(built, kind, seed):
    """1500 random calls a sequence, good and bad mixed (tests/c_host/call_fuzz.py), in a process
    of their own: no crash, every status fmi2OK to fmi2Error, and the good ones go through (steps,
    states set and restored from bytes), so the sequences reach past the first refusal."""
    proc = subprocess.run([sys.executable, str(CALL_FUZZ), str(built[kind]), str(seed), "1500"], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, (proc.stdout[-2000:], proc.stderr[-2000:])
    stats = json.loads(proc.stdout.splitlines()[-1])
    for call in ("fmi2DoStep", "fmi2SetFMUstate", "fmi2DeSerializeFMUstate", "fmi2SetReal", "fmi2GetReal"):
        assert stats.get(f"{call}:0", 0) > 0, (call, stats)
    for call in ("fmi2DeSerializeFMUstate", "fmi2SetReal", "fmi2GetReal"):   # corrupted bytes, unknown references
        assert stats.get(f"{call}:3", 0) > 0, (call, stats)


@pytest.mark.parametrize("kind", ["native", "python"])
def test_logging_follows_logging_on_and_the_categories_asked_for(built, kind):
    """FMI 2.0, 2.1.5: a discard (or warning) is logged only while debug logging is on for its
    category; an error's reason always is; a category the FMU does not declare (or NULL) is
    refused, and every category it logs to is declared."""
    md = read_model_description(built[kind])
    declared = {c.name for c in md.logCategories}
    assert {"logStatusWarning", "logStatusDiscard", "logStatusError"} <= declared
    logged = []
    callbacks = fmus.log_callbacks(lambda *message: logged.append(message))
    f = FMU2Slave(guid=md.guid, unzipDirectory=extract(built[kind]), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="s")
    f.instantiate(callbacks=callbacks, loggingOn=False)
    OPEN_FMUS.append(f)
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}

    def after(call, *args, status):
        logged.clear()
        expect_error(call, *args, status=status)
        return list(logged)

    assert after(f.doStep, 0.0, 0.0, status=FMI_DISCARD) == []                       # logging off
    errors = after(f.setReal, [vr["hinge.x"]], [1.0], status=FMI_ERROR)
    assert [(s, c) for s, c, _ in errors] == [(FMI_ERROR, "logStatusError")] and "hinge.x" in errors[0][2]
    f.setDebugLogging(True, ["logStatusError"])
    assert after(f.doStep, 0.0, 0.0, status=FMI_DISCARD) == []                       # not asked for
    f.setDebugLogging(True, ["logStatusDiscard"])
    discards = after(f.doStep, 0.0, 0.0, status=FMI_DISCARD)
    assert [(s, c) for s, c, _ in discards] == [(FMI_DISCARD, "logStatusDiscard")]
    refused = after(f.setDebugLogging, True, ["logEverything"], status=FMI_ERROR)
    assert "'logEverything' is not a log category of this FMU" in refused[0][2]
    # a NULL category: pythonfmu alone aborted the host process (std::logic_error from a NULL string)
    assert after(f.fmi2SetDebugLogging, f.component, 1, 1, (c_char_p * 1)(None), status=FMI_ERROR)
    assert len(after(f.doStep, 0.0, 0.0, status=FMI_DISCARD)) == 1                   # logging is unchanged
    f.setDebugLogging(False, [])
    assert after(f.doStep, 0.0, 0.0, status=FMI_DISCARD) == []
    fmus.forget_log(callbacks)


@pytest.mark.parametrize("kind", ["native", "python"])
def test_calls_out_of_sequence_and_nan_fixed_parameters(built, kind):
    md = read_model_description(built[kind])
    vr = {v.name: v.valueReference for v in md.modelVariables}
    f = FMU2Slave(guid=md.guid, unzipDirectory=extract(built[kind]),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="s")
    f.instantiate()
    expect_error(f.doStep, 0.0, 1e-3)                                      # before initialization
    expect_error(f.getReal, [vr["hinge.x"]])
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    expect_error(f.setReal, [vr["x0"]], [float("nan")])                     # x0 = NaN is refused
    expect_error(f.setReal, [vr["rho_inf"]], [2.0])
    expect_error(f.setupExperiment, 0.0)                                    # too late
    f.exitInitializationMode()
    f.doStep(0.0, 1e-3)
    assert np.isfinite(f.getReal([vr["hinge.x"]])).all()
    f.terminate()
    f.freeInstance()


@pytest.mark.parametrize("kind", ["native", "python"])
def test_steps_too_small_to_integrate_are_discarded(built, kind):
    """A substep whose square underflows (1e-200 s / 10), or that does not move the time (1e-12 s at
    t = 1e6 s): fmi2Discard, and the instance steps on.  The python kind returned fmi2Fatal on the
    first (a ZeroDivisionError in the slave)."""
    s = Slave(built[kind])
    expect_error(s.fmu.doStep, 0.0, 1e-200, status=FMI_DISCARD)
    s.fmu.doStep(0.0, 1e-3)
    late = Slave(built[kind], start_time=1e6)
    expect_error(late.fmu.doStep, 1e6, 1e-11, status=FMI_DISCARD)
    late.fmu.doStep(1e6, 1e-3)


@pytest.mark.parametrize("kind", ["native", "python"])
def test_start_time_and_statuses(built, kind):
    s = Slave(built[kind], start_time=2.0)
    expect_error(s.fmu.doStep, 0.0, 1e-3, status=FMI_DISCARD)
    s.fmu.doStep(2.0, 1e-3)
    assert s.fmu.getRealStatus(2) == pytest.approx(2.001)   # fmi2LastSuccessfulTime
    expect_error(s.fmu.doStep, 2.001, -1.0, status=FMI_DISCARD)
    assert s.fmu.getRealStatus(2) == pytest.approx(2.001)   # still the last accepted step
    assert not s.fmu.getBooleanStatus(3)                     # fmi2Terminated: a discard is not the end
    md = s.md
    assert md.defaultExperiment is not None and md.defaultExperiment.stepSize == "0.001"


@pytest.mark.parametrize("kind", ["native", "python"])
def test_model_structure_lists_the_accelerations_and_probes_as_direct_dependants(built, kind):
    """A probe's static correction takes the loads as they are set: the double pendulum's von Mises
    probe went from 0 to 4.8 MPa when tip.Fy was set to 500 N after a step, with no step between,
    while the model structure listed no dependence (before)."""
    md = read_model_description(built[kind])
    inputs = {v for v in md.modelVariables if v.causality == "input"}
    probes = [u for u in md.outputs if u.variable.name.startswith("probe.")]
    assert probes
    for unknown in md.outputs:
        name = unknown.variable.name
        if name.rpartition(".")[2] in ("ax", "ay", "az", "alphax", "alphay", "alphaz") or name.startswith("probe."):
            assert set(unknown.dependencies) == inputs
        else:
            assert unknown.dependencies == []
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(built[kind])) == []   # what `fmpy validate` checks


def test_a_probes_directional_derivative_is_its_response_to_the_loads_in_both_kinds(built):
    """d(probe)/d(load) by fmi2GetDirectionalDerivative against the probe's own change when a load is
    set, and the two kinds against each other (before: 0, the pair declared independent)."""
    history, start = torque_step_loads(0.05)
    inputs = input_names(["hinge", "tip"])
    slaves = {kind: Slave(built[kind], start) for kind in ("native", "python")}
    derivatives = {}
    for kind, s in slaves.items():
        s.replay(history, inputs)
        probe = [s.vr[o] for o in s.outputs if o.startswith("probe.")]
        columns = []
        for load in ("hinge.Fy", "tip.Mz", "tip.Fx"):
            value = s.fmu.getReal([s.vr[load]])[0]
            s.fmu.setReal([s.vr[load]], [value])   # setting an input restarts the ramps (the rates) from now
            seed = s.fmu.getDirectionalDerivative(probe, [s.vr[load]], [1.0])
            change = []
            for d in (1e-3, -1e-3):   # small: at +-1 N m the max over the nodes moves to another one
                s.fmu.setReal([s.vr[load]], [value + d])
                change.append(s.fmu.getReal(probe))
            s.fmu.setReal([s.vr[load]], [value])
            np.testing.assert_allclose(seed, np.subtract(*change) / 2e-3, rtol=1e-5)
            columns.append(seed)
        derivatives[kind] = np.array(columns)
        assert np.abs(derivatives[kind]).max() > 0
    np.testing.assert_allclose(derivatives["native"], derivatives["python"], rtol=1e-6)


def test_a_rate_inputs_directional_derivative_is_the_loads_times_the_time_since_it_was_set(built):
    """A load is F + dF s + ddF s^2 / 2 (s = t - t_set): after a step of 1 ms with the inputs left as
    set, d/d(dF) is 1e-3 d/d(F) and d/d(ddF) is 5e-7 d/d(F), for the accelerations and the probes, in
    both kinds (before: 0 in the python kind, whose status guard had entries for F and M only)."""
    history, start = torque_step_loads(0.01)
    inputs = input_names(["hinge", "tip"])
    for kind in ("native", "python"):
        s = Slave(built[kind], start)
        s.replay(history, inputs)   # each step's inputs set at its start: t - t_set = 1 ms now
        unknowns = s.refs(["tip.ay", "hinge.alphaz"] + [o for o in s.outputs if o.startswith("probe.")])
        for load in ("tip.Fy", "hinge.Mz"):
            d_load = s.fmu.getDirectionalDerivative(unknowns, [s.vr[load]], [1.0])
            for prefix, weight in ((".d", 1e-3), (".dd", 0.5e-6)):
                rate = load.replace(".", prefix)
                d_rate = s.fmu.getDirectionalDerivative(unknowns, [s.vr[rate]], [1.0])
                np.testing.assert_allclose(d_rate, weight * np.array(d_load), rtol=1e-9, err_msg=f"{kind} {rate}")
                assert np.abs(d_rate).min() > 0


def test_native_fmu_runs_in_a_c_host_with_an_empty_environment(built, tmp_path):
    proc = run_in_c_host(tmp_path, built["native"])
    assert_host_run(proc)
    assert "fixed parameter 'damping_ratio' cannot be set after initialization" in proc.stderr


def rebuilt_with_fmpy(fmu: Path, where: Path) -> Path:
    """``fmu`` with its binary built again from its sources by fmpy's CMake, which passes no flags."""
    from fmpy.build import build_platform_binary

    unpacked, build = where / f"{fmu.stem}_unpacked", where / f"{fmu.stem}_build"
    zipfile.ZipFile(fmu).extractall(unpacked)
    shutil.rmtree(unpacked / "binaries")
    build.mkdir()
    build_platform_binary(unpacked, build_dir=build)
    rebuilt = where / f"{fmu.stem}_rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as z:
        for path in unpacked.rglob("*"):
            z.write(path, path.relative_to(unpacked).as_posix())
    return rebuilt


needs_cmake = pytest.mark.skipif(shutil.which("cmake") is None, reason="fmpy builds source FMUs with cmake")


@pytest.fixture(scope="module")
def rebuilt(built, tmp_path_factory):
    return rebuilt_with_fmpy(built["native"], tmp_path_factory.mktemp("rebuilt"))


@needs_cmake
def test_fmpy_rebuilds_the_binary_from_the_sources(built, rebuilt):
    history, start = torque_step_loads(0.05)
    inputs = input_names(["hinge", "tip"])
    a = Slave(rebuilt, start).replay(history, inputs)
    b = Slave(built["native"], start).replay(history, inputs)
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12 * np.abs(b).max())


@needs_cmake
@pytest.mark.skipif(shutil.which("nm") is None or sys.platform != "linux", reason="needs nm (binutils)")
def test_a_binary_rebuilt_without_our_flags_exports_only_the_fmi_functions_and_outlives_an_unload(rebuilt, tmp_path):
    """fmpy's CMake passes neither -fvisibility=hidden, -z nodelete nor -Bsymbolic.  Before, its
    binary exported the body's data and model (BODY, MODEL_GUID, body_advance, ...), and a host that
    unloaded it between two instances left the first one's four calls with fmi2Error."""
    zipfile.ZipFile(rebuilt).extractall(tmp_path)
    binary = next((tmp_path / "binaries" / "linux64").glob("*.so"))
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True, text=True,
                             check=True).stdout.split()[2::3]
    assert len(symbols) > 30 and all(name.startswith("fmi2") for name in symbols), symbols
    proc = subprocess.run([sys.executable, str(UNLOAD_BETWEEN_INSTANCES), str(rebuilt)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads(proc.stdout.splitlines()[-1]) == {"first": [0, 0, 0, 0], "second": [0, 0, 0, 0]}


@pytest.mark.parametrize("frame", ["mean", "hub"])
def test_geometric_stiffening_in_both_kinds(tmp_path, monkeypatch, frame):
    """The spin-up strip as FMUs: spinning at 6 rad/s under a hub torque, native and python agree
    (with the frame on the hub their K_geo has the frame-acceleration terms), and the stiffening
    changes the answer."""
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))
    scene = tmp_path / "spin_up.toml"
    scene.write_text(shipped_scene("spin_up").read_text().replace('frame = "hub"', f'frame = "{frame}"'))
    plain = tmp_path / "plain.toml"
    plain.write_text(scene.read_text().replace("geometric_stiffening = true", "geometric_stiffening = false"))
    paths = {kind: build_fmu(scene, "strip", tmp_path / f"{kind}.fmu", kind=kind) for kind in ("native", "python")}
    paths["plain"] = build_fmu(plain, "strip", tmp_path / "plain.fmu", kind="native")
    names = input_names(["hub", "tip"])
    history = []
    for k in range(300):
        values = np.zeros(len(names))
        values[names.index("hub.My")] = 50.0 * np.sin(3 * k * 1e-3)
        values[names.index("hub.Fx")] = -40.0    # a centripetal pull at the hub
        history.append((k * 1e-3, 1e-3, values))
    start = {"wy0": 6.0, "substeps": 4}
    out = {kind: Slave(path, start).replay(history, names) for kind, path in paths.items()}
    # relative to the largest output of the same unit: a component that stays at round-off (1e-15 of
    # its family) cannot be compared relative to itself
    native = Slave(paths["native"], start)
    unit = {v.name: v.unit for v in native.md.modelVariables}
    units = np.array([unit[n] for n in native.outputs])
    family = {u: np.abs(out["python"][:, units == u]).max() for u in set(units)}
    scale = np.array([family[u] for u in units])
    assert (np.abs(out["native"] - out["python"]).max(axis=0) <= 1e-9 * np.where(scale > 0, scale, 1)).all()
    wy = native.outputs.index("tip.wy")
    change = np.abs(out["native"][:, wy] - out["plain"][:, wy]).max()
    print(f"\nframe {frame}: stiffening changes the tip's angular velocity by up to {change:.2e} rad/s")
    # mean axes 5.1e-3; on the hub 1.05, where the plain model, spun above its softest clamped
    # frequency (2.91 rad/s), is unstable
    assert change > 1e-3


@pytest.mark.parametrize("kind", ["native", "python"])
def test_a_large_elastic_rotation_is_logged_once_as_a_warning(tmp_path, monkeypatch, capsys, kind):
    """The spin-up strip bent by opposite torques at its ends (3 kN m: 0.42 rad between them when
    static, M L / EI; 0.2 rad from the mean axes at 73 ms): the FMU logs one warning that its linear model no longer holds, as `run` does."""
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))
    scene = tmp_path / "spin_up.toml"   # mean axes: the attached frame's stiffening discards here (docs/limits.md)
    scene.write_text(shipped_scene("spin_up").read_text().replace('frame = "hub"', 'frame = "mean"'))
    path = build_fmu(scene, "strip", tmp_path / f"{kind}.fmu", kind=kind)
    names = input_names(["hub", "tip"])
    values = np.zeros(len(names))
    values[names.index("hub.My")], values[names.index("tip.My")] = 3000.0, -3000.0
    # logging on: pythonfmu passes a slave's messages to the host only then
    Slave(path, {"substeps": 2}, logging=True).replay([(k * 1e-3, 1e-3, values) for k in range(300)], names)
    out = capsys.readouterr().out
    assert out.count("its elastic rotation reached") == 1, out[-2000:]
    assert "the floating frame's linear elastic model holds below about 0.2 rad" in out


@pytest.mark.parametrize("kind", ["native", "python"])
def test_inertia_cancelled_by_the_frames_acceleration_is_logged_and_named_in_the_discard(tmp_path, monkeypatch,
                                                                                        capsys, kind):
    """The spin-up strip as a free FMU with its frame on the hub, bent by opposite 1 kN m end torques:
    the frame-acceleration stiffening cancels its inertia (det(M + P) / det(M) 0.42 at 17 ms, -0.044
    at 25 ms), where Newton fails at any step.  Both kinds warn once, and the discard says why
    instead of asking for a smaller step (before: 'take a smaller step', and no warning)."""
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))
    path = build_fmu(shipped_scene("spin_up"), "strip", tmp_path / f"{kind}.fmu", kind=kind)
    names = input_names(["hub", "tip"])
    values = np.zeros(len(names))
    values[names.index("hub.My")], values[names.index("tip.My")] = 1000.0, -1000.0
    slave = Slave(path, {"substeps": 2}, logging=True)
    with pytest.raises(FMICallException):
        slave.replay([(k * 1e-3, 1e-3, values) for k in range(40)], names)
    assert slave.fmu.getRealStatus(2) == pytest.approx(0.025)   # fmi2LastSuccessfulTime
    out = capsys.readouterr().out
    assert out.count("acts on its accelerations like inertia, and at t = 0.017 the determinant of its mass matrix "
                     "with it is 0.42 of the one without") == 1, out[-2000:]
    discard = out[out.index("[DISCARD]"):]
    assert "a smaller step will not help" in discard and "take a smaller step" not in discard
    assert "determinant of its mass matrix to -0.044" in discard


@pytest.mark.parametrize("kind", ["native", "python"])
def test_a_spin_the_missing_stiffening_would_change_is_logged_once(tmp_path, monkeypatch, capsys, kind):
    """The spin-up strip without geometric stiffening, spinning at 6 rad/s: the FMU warns once that
    its softest mode (2.9 rad/s, the frame on the hub) would be stiffened many times over, and the
    co-simulation master passes the warning on."""
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))
    scene = tmp_path / "spin_up.toml"
    scene.write_text(shipped_scene("spin_up").read_text().replace("geometric_stiffening = true",
                                                                  "geometric_stiffening = false"))
    path = build_fmu(scene, "strip", tmp_path / f"{kind}.fmu", kind=kind)
    names = input_names(["hub", "tip"])
    Slave(path, {"wy0": 6.0}, logging=True).replay([(k * 1e-3, 1e-3, np.zeros(len(names))) for k in range(5)], names)
    out = capsys.readouterr().out
    assert out.count("spins at 6 rad/s") == 1, out[-2000:]
    assert "centrifugal (geometric) stiffening, which this model does not have" in out
    # the master asks for the FMU's warnings and shows each as a Python warning
    with pytest.warns(ShellbodyWarning, match="FMU 'strip': .*spins at 6 rad/s"):
        shell = fmus.ShellFmu("strip", path, ["hub", "tip"], {"wy0": 6.0})
        shell.step(0.0, 1e-3)
    shell.close()


def test_input_derivatives_are_the_rate_inputs_and_bad_ones_are_refused(built):
    """canInterpolateInputs: fmi2SetRealInputDerivatives of a load F (order 1 and 2) sets its rate inputs
    dF and ddF, so a host that interpolates its inputs gets the same steps as one that sets the rates;
    a rate input's derivative, an order other than 1 or 2 and a non-finite value are refused (fmi2Error,
    nothing set), both kinds (before: canInterpolateInputs false, every call fmi2Error)."""
    history, start = torque_step_loads(0.05)
    inputs = input_names(["hinge", "tip"])
    loads = [n for n in inputs if not n.split(".")[1].startswith("d")]
    for kind in ("native", "python"):
        assert read_model_description(built[kind]).coSimulation.canInterpolateInputs
        by_rates = Slave(built[kind], start).replay(history, inputs)
        s = Slave(built[kind], start)
        rows = []
        for t, H, values in history:
            named = dict(zip(inputs, values))
            s.fmu.setReal(s.refs(loads), [named[n] for n in loads])
            for order, prefix in ((1, "d"), (2, "dd")):
                rates = [named[n.replace(".", "." + prefix)] for n in loads]
                s.fmu.setRealInputDerivatives(s.refs(loads), [order] * len(loads), rates)
            s.fmu.doStep(t, H)
            rows.append(s.fmu.getReal(s.refs(s.outputs)))
        np.testing.assert_array_equal(np.array(rows), by_rates, err_msg=kind)
        kept = s.fmu.getReal(s.refs(["tip.dFy", "tip.ddFy"]))
        for vr, order, value in ((s.vr["tip.dFy"], 1, 1.0), (s.vr["tip.Fy"], 3, 1.0), (s.vr["tip.Fy"], 1, np.nan)):
            with pytest.raises(FMICallException):
                s.fmu.setRealInputDerivatives([vr], [order], [value])
        assert s.fmu.getReal(s.refs(["tip.dFy", "tip.ddFy"])) == kept
