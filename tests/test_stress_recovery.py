"""Stress recovery of reduced bodies: the static correction of the interface loads (modal
acceleration method) makes the probes of free and Craig-Bampton bases agree with full FE."""
import dataclasses

import numpy as np
import pytest

from shellbody.analysis.build import reduce_body
from shellbody.analysis.interface_statics import full_static, reduced_static
from shellbody.analysis.modal_probes import modal_probe
from shellbody.analysis.probes import evaluate_probe
from shellbody.analysis.stress import recover_stress, von_mises
from shellbody.analysis.transient import Transient
from shellbody.errors import SolveError
from shellbody.linalg import EXTENDED
from shellbody.scene.loader import load_scene, shipped_scene


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))


@pytest.fixture(scope="module")
def pendulum():
    scene = load_scene(shipped_scene("double_pendulum"))
    return scene, next(p for p in scene.probes if p.name == "shell_stress")


CASES = (("free", 5, None), ("free", 20, None), ("craig-bampton", 5, None), ("free", 5, "hinge"),
         ("craig-bampton", 5, "hinge"))
LOADS = [np.array([0, 100.0, 0, 0, 0, 0]), np.array([0, 0, 0, 0, 0, 10.0])]


def peak_stress_ratios(pendulum, load) -> dict:
    """(basis, modes, frame) -> the reduced body's peak stress over full FE's, with the static correction
    of the interface loads and without it, the shell held at its hinge."""
    scene, probe = pendulum
    body = scene.bodies["shell"]
    u = full_static(body, "hinge", {"tip": load})
    full = evaluate_probe(probe, u, 0.0, recover_stress(reduce_body(body, 5, "free").operators(), u),
                          body.mesh.triangles)
    ratios = {}
    for basis, modes, frame in CASES:
        red = reduce_body(dataclasses.replace(body, frame=frame), modes, basis)
        q, f = reduced_static(red, "hinge", {"tip": load})
        mp = modal_probe(probe, red)
        ratios[(basis, modes, frame)] = mp.value(q, f) / full, mp.value(q, 0 * f) / full
    return ratios


@pytest.mark.parametrize("load", LOADS)
def test_static_peak_stress_of_both_bases_equals_full_fe(pendulum, load):
    ratios = peak_stress_ratios(pendulum, load)
    for case, (corrected, _) in ratios.items():
        assert corrected == pytest.approx(1.0, rel=1e-8), case
    plain = {case: ratio for case, (_, ratio) in ratios.items()}
    # without the correction a free basis on mean axes misreads the stress, and more modes do not help
    assert abs(plain[("free", 5, None)] - 1) > 0.1 and abs(plain[("free", 20, None)] - 1) > 0.1
    assert plain[("craig-bampton", 5, None)] == pytest.approx(1.0, rel=1e-6)


@pytest.mark.skipif(EXTENDED is np.float64, reason="long double is double here")
@pytest.mark.parametrize("thickness", [1e-4, 1e-5])
def test_a_thin_shells_corrected_static_stress_is_full_fes(pendulum, thickness, tmp_path):
    # the shell 100 and 1000 times thinner, the tip torque scaled by t^3: its modes, modal stiffness and
    # static responses are those of F^T F, as the full solve's.  Measured 3e-14 to 2.4e-10; before,
    # from K rounded, 4.5e-6 to 1.1e-5 at 1e-4 m and 3.1e-4 to 9.5e-4 at 1e-5 m
    path = tmp_path / "thin.toml"
    path.write_text(shipped_scene("double_pendulum").read_text().replace("thickness = 0.01\n",
                                                                          f"thickness = {thickness!r}\n", 1))
    thin = (load_scene(path), pendulum[1])
    load = np.array([0, 0, 0, 0, 0, 10.0 * (thickness / 0.01) ** 3])
    for case, (corrected, _) in peak_stress_ratios(thin, load).items():
        assert corrected == pytest.approx(1.0, rel=1e-8), case


def test_double_pendulum_peak_stress_converges_for_both_bases(pendulum):
    scene, probe = pendulum
    peaks, plain = {}, {}
    for basis, modes in (("free", 5), ("free", 20), ("craig-bampton", 5), ("craig-bampton", 20)):
        run = Transient(scene, end=0.3, modes=modes, basis=basis)
        system, mp = run.built.system, run.modal[probe.name]
        peaks[(basis, modes)] = max(rec.values[probe.name] for rec in run.steps())
        s = run.state   # the last state: the probe is the corrected recovery, plain is Phi q alone
        f = system.interface_loads(s.bodies, s.lam, s.t, "shell")
        plain[(basis, modes)] = mp.value(s.bodies[system.index["shell"]].q, 0 * f) / mp.value(
            s.bodies[system.index["shell"]].q, f)
    reference = peaks[("craig-bampton", 20)]
    print("\npeak von Mises over 0.3 s (MPa):", {k: round(v / 1e6, 2) for k, v in peaks.items()})
    for key, peak in peaks.items():
        assert peak == pytest.approx(reference, rel=0.01), key
    assert abs(plain[("free", 20)] - 1) > 0.02   # the uncorrected free basis reads another stress


@pytest.mark.parametrize("surface", ["top", "middle", "bottom"])
def test_von_mises_probe_equals_the_stress_formula_on_every_surface(pendulum, surface):
    """The probe sums the squares of the factored components (and drops the top and bottom
    surfaces' zero shear rows); it equals von Mises of the recovered components."""
    scene, probe = pendulum
    red = reduce_body(scene.bodies["shell"], 5, "free")
    x = np.random.default_rng(1).normal(size=red.n_modes + 12)
    for reduce in ("max", "mean", "min"):
        mp = modal_probe(dataclasses.replace(probe, surface=surface, reduce=reduce), red)
        direct = von_mises(*np.einsum("pkm,m->kp", mp.matrix, x))
        assert mp.value(x[:red.n_modes], x[red.n_modes:]) == pytest.approx(
            {"max": direct.max(), "mean": direct.mean(), "min": direct.min()}[reduce], rel=1e-12)
    assert mp._rows.shape[0] == (5 if surface == "middle" else 3) * len(mp.matrix)


def test_a_block_of_steps_gives_each_step_its_own_probe_value(pendulum):
    """Modal probes are evaluated for a block of steps in one product (Transient.steps)."""
    scene, probe = pendulum
    red = reduce_body(scene.bodies["shell"], 5, "free")
    inputs = np.random.default_rng(2).normal(size=(7, red.n_modes + 12))
    for reduce in ("max", "mean", "min", "maxabs"):
        mp = modal_probe(dataclasses.replace(probe, reduce=reduce), red)
        each = [mp.value(x[:red.n_modes], x[red.n_modes:]) for x in inputs]
        assert mp.values(inputs) == pytest.approx(each, rel=1e-13)


@pytest.mark.parametrize("failure", [SolveError("Newton did not converge (injected)"), KeyboardInterrupt()])
def test_the_steps_before_a_failure_are_yielded_with_their_stress(pendulum, failure):
    """A record waits for its block's modal probes; a failure or an interrupt first releases
    those computed."""
    scene, _ = pendulum
    records = list(Transient(scene, end=0.01, step=1e-3).steps())

    def failing():
        for r in records[:6]:
            yield r.state, r.iterations, 1e-3
        raise failure

    run = Transient(scene, end=0.01, step=1e-3).replaying(failing())
    assert run._modal_block() > 6   # all six wait in one block
    got = []
    with pytest.raises(type(failure)):
        for rec in run.steps():
            got.append(rec)
    assert [g.t for g in got] == [r.t for r in records[:6]]
    assert [g.values["shell_stress"] for g in got] == pytest.approx([r.values["shell_stress"] for r in records[:6]],
                                                                    rel=1e-12)
    assert run.state is records[5].state
