"""The Radau IIA option: Lie-group bookkeeping, accuracy against generalized-alpha, constraint drift, scene keys."""
import json

import numpy as np
import pytest

from shellbody.analysis.transient import Transient
from shellbody.dynamics.flexible_body import FloatingBody, rotation_matrix
from shellbody.dynamics.radau import RadauIntegrator, dexp_inv
from shellbody.dynamics.system import BodyState, MultibodySystem
from shellbody.errors import SceneError
from shellbody.scene.loader import load_scene, shipped_scene

from conftest import run_cli


def test_dexp_inv_inverts_the_right_jacobian_of_the_exponential():
    """Omega = T(phi) phidot for A = A_0 exp(phi): a finite difference of exp recovers Omega."""
    rng = np.random.default_rng(4)
    for scale in (1e-6, 0.3, 2.5):
        phi, omega = scale * rng.normal(size=3), rng.normal(size=3)
        phidot = dexp_inv(phi) @ omega
        eps = 1e-7
        A1, A0 = rotation_matrix(phi + eps * phidot), rotation_matrix(phi - eps * phidot)
        W = rotation_matrix(phi).T @ (A1 - A0) / (2 * eps)
        assert np.allclose([W[2, 1], W[0, 2], W[1, 0]], omega, rtol=0, atol=1e-7)


def free_top(omega0):
    inertia = np.diag([1.0, 2.0, 3.5])
    body = FloatingBody.rigid("top", 2.0, inertia, {})
    system = MultibodySystem([body], [])
    state = BodyState(np.zeros(3), np.eye(3), np.zeros(0), np.concatenate([np.zeros(3), omega0]))
    return system, state, inertia


def test_a_free_top_keeps_its_energy_and_angular_momentum_through_many_recentrings():
    """Torque-free asymmetric top over 3 s (some 20 rad of rotation, many moves of the reference)."""
    system, state, inertia = free_top(np.array([0.4, 6.0, 0.3]))
    integ = RadauIntegrator(system, tol=1e-9)
    s = integ.start(0.0, [state])
    L0 = s.bodies[0].A @ inertia @ s.bodies[0].v[3:]
    E0 = 0.5 * s.bodies[0].v[3:] @ inertia @ s.bodies[0].v[3:]
    for s in integ.run(s, np.linspace(0.5, 3.0, 6)):
        b = s.bodies[0]
        assert np.allclose(b.A.T @ b.A, np.eye(3), atol=1e-12)
        assert np.allclose(b.A @ inertia @ b.v[3:], L0, rtol=0, atol=1e-6 * np.linalg.norm(L0))
        assert abs(0.5 * b.v[3:] @ inertia @ b.v[3:] - E0) < 1e-6 * E0


def test_a_steady_spin_follows_the_exact_rotation():
    system, state, _ = free_top(np.array([0.0, 0.0, 7.0]))
    integ = RadauIntegrator(system, tol=1e-10)
    for s in integ.run(integ.start(0.0, [state]), [1.0]):
        assert np.abs(s.bodies[0].A - rotation_matrix(np.array([0.0, 0.0, 7.0]))).max() < 1e-7


def pendulum_angles(integrator: str, end: float, step: float, tolerance: float | None = None):
    scene = load_scene(shipped_scene("double_pendulum"))
    run = Transient(scene, end=end, step=step, basis="craig-bampton", integrator=integrator, tolerance=tolerance)
    records = list(run.steps())
    return np.array([[r.values["shell_angle"], r.values["plate_angle"]] for r in records]), records


def test_radau_converges_and_agrees_with_generalized_alpha():
    """Double pendulum, 5 Craig-Bampton modes, 0.1 s, angles every 10 ms.

    Radau converges in its tolerance (1e-6 against 1e-8).  Generalized-alpha at h = 2.5e-5 is the
    reference for the agreement, known to about 1e-5 rad only: at h = 5e-5, 2.5e-5 and 1.25e-5 its
    angles move by 6e-6 and 8e-6 (measured; the stiff modes' numerical damping changes with h)."""
    reference = pendulum_angles("generalized-alpha", 0.1, 2.5e-5)[0][::400]
    angles = {}
    for tol in (1e-4, 1e-6, 1e-8):
        angles[tol], records = pendulum_angles("radau", 0.1, 1e-2, tol)
        assert max(r.values["constraint_residual"] for r in records) < 10 * tol
    converged = angles[1e-8]
    print({tol: (np.abs(a - converged).max(), np.abs(a - reference).max()) for tol, a in angles.items()})
    assert np.abs(angles[1e-6] - converged).max() < 1e-6
    assert np.abs(angles[1e-4] - converged).max() < 1e-4
    assert np.abs(converged - reference).max() < 2e-5


def test_radaus_energy_balance_is_its_integrations_whatever_the_output_step():
    """The works are integrated along Radau's internal steps, not between its outputs: the double
    pendulum's torque (period 0.25 s) does work between outputs 0.125 s apart that a rule over the
    outputs cannot see (the balance was off by the whole peak energy at 0.25 s, docs/dynamics.md)."""
    drifts = {}
    for step in (0.125, 0.01):
        _, records = pendulum_angles("radau", 0.5, step, 1e-6)
        peak = max(r.values["kinetic_energy"] + r.values["strain_energy"] for r in records)
        drifts[step] = max(abs(r.values["energy_error"]) for r in records) / peak
    print(drifts)
    assert max(drifts.values()) < 1e-6


def test_radau_refuses_adaptive_and_an_unknown_integrator(tmp_path):
    text = shipped_scene("double_pendulum").read_text()
    for extra, message in (('integrator = "radau"\nadaptive = true\n', "adaptive"),
                           ('integrator = "rk4"\n', "integrator")):
        path = tmp_path / "scene.toml"
        path.write_text(text.replace("[simulation]\n", "[simulation]\n" + extra))
        with pytest.raises(SceneError, match=message):
            load_scene(path)


def test_cli_runs_the_radau_option(tmp_path, capsys):
    code, out, err = run_cli(capsys, "run", "double_pendulum", "--end", "0.05", "--step", "0.01", "--integrator",
                             "radau", "--tolerance", "1e-4", "--json", "--no-plot", "--out", str(tmp_path))
    assert code == 0, err
    summary = json.loads(out)
    assert summary["steps"] == 5
