"""The floating-frame equations of motion: conservation laws of a free body."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from shellbody.dynamics.flexible_body import BodyFrame, FloatingBody
from shellbody.material import Material, Section
from shellbody.mesh.generators import cylinder_sector
from shellbody.reduction.reduced_body import reduce_shell
from shellbody.rigid_motion import skew


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))


def free_motion(body: FloatingBody, v0: np.ndarray, q0: np.ndarray, t_end: float):
    m = body.n_modes

    def rhs(t, y):
        A = y[3:12].reshape(3, 3)
        q, v = y[12:12 + m], y[12 + m:]
        vdot = np.linalg.solve(body.mass_matrix(A, q), -body.quadratic_forces(A, q, v))
        return np.concatenate([v[:3], (A @ skew(v[3:6])).ravel(), v[6:], vdot])

    y0 = np.concatenate([np.zeros(3), np.eye(3).ravel(), q0, v0])
    sol = solve_ivp(rhs, (0, t_end), y0, method="DOP853", rtol=1e-11, atol=1e-13, dense_output=True)
    assert sol.success
    return sol


def invariants_along(body, sol, times):
    m = body.n_modes
    out = []
    for t in times:
        y = sol.sol(t)
        R, A, q, v = y[:3], y[3:12].reshape(3, 3), y[12:12 + m], y[12 + m:]
        P, L = body.momenta(R, A, q, v)
        out.append((body.kinetic_energy(A, q, v) + body.strain_energy(q), P, L))
    return out


def test_free_flexible_shell_conserves_energy_and_momentum():
    mesh = cylinder_sector(0.5, 0.2, 90.0, N=12, M=4)
    reduced = reduce_shell(mesh, Section(Material(2.1e11, 0.3, 7850.0), 0.01), "ecss-mitc3", 4)
    body = FloatingBody("shell", reduced.invariants, reduced.omega2, np.zeros(4))
    period = 2 * np.pi / np.sqrt(reduced.omega2[0])
    v0 = np.concatenate([[0.3, -0.2, 0.1], [2.0, -5.0, 30.0], 0.02 * np.sqrt(reduced.omega2)])
    sol = free_motion(body, v0, np.zeros(4), 5 * period)
    history = invariants_along(body, sol, np.linspace(0, 5 * period, 11))
    E0, P0, L0 = history[0]
    # the modes carry a real share of the energy, so the coupling terms are exercised
    assert body.strain_energy(sol.sol(2.5 * period)[12:16]) > 1e-3 * E0
    for E, P, L in history[1:]:
        assert E == pytest.approx(E0, rel=1e-8)
        np.testing.assert_allclose(P, P0, atol=1e-9 * np.linalg.norm(P0))
        np.testing.assert_allclose(L, L0, atol=1e-8 * np.linalg.norm(L0))


def test_rigid_body_is_the_zero_mode_case_and_spins_as_euler_predicts():
    J = np.diag([1.0, 2.0, 3.0])
    body = FloatingBody.rigid("box", 5.0, J, {"corner": np.array([0.1, 0.2, 0.3])})
    assert body.n_vel == 6
    sol = free_motion(body, np.array([0.0, 0, 0, 1.0, 0.01, 0.0]), np.zeros(0), 10.0)
    history = invariants_along(body, sol, np.linspace(0, 10, 6))
    for E, P, L in history[1:]:
        assert E == pytest.approx(history[0][0], rel=1e-10)
        np.testing.assert_allclose(L, history[0][2], atol=1e-10)
    # rotation about the axis of least inertia is stable: the spin stays mostly about body x
    y = sol.sol(10.0)
    assert abs(y[15]) > 0.99


def test_frame_jacobian_is_the_derivative_of_the_frame_motion():
    mesh = cylinder_sector(0.5, 0.2, 90.0, N=8, M=3)
    from shellbody.reduction.interfaces import Interface
    tip = Interface("tip", mesh.node_sets["u1"], np.array([0.0, 0.5, 0.1]), "rigid")
    reduced = reduce_shell(mesh, Section(Material(2.1e11, 0.3, 7850.0), 0.01), "mitc3", 3, interfaces=[tip])
    f = reduced.interfaces["tip"]
    body = FloatingBody("shell", reduced.invariants, reduced.omega2, np.zeros(3),
                        {"tip": BodyFrame(f.position, f.modal)})
    rng = np.random.default_rng(1)
    R, q = rng.standard_normal(3), 1e-6 * rng.standard_normal(3)  # small: rotations add to first order
    from shellbody.dynamics.flexible_body import rotation_matrix
    A = rotation_matrix(rng.standard_normal(3))
    v = rng.standard_normal(6 + 3)
    p, Af, G = body.frame_kinematics("tip", R, A, q)
    h = 1e-7
    p2, Af2, _ = body.frame_kinematics("tip", R + h * v[:3], A @ rotation_matrix(h * v[3:6]), q + h * v[6:])
    np.testing.assert_allclose((p2 - p) / h, G[:3] @ v, rtol=1e-5, atol=1e-6)
    omega = (Af2 @ Af.T - Af @ Af2.T) / (2 * h)
    w = np.array([omega[2, 1], omega[0, 2], omega[1, 0]])
    np.testing.assert_allclose(w, G[3:] @ v, rtol=1e-4, atol=1e-5)
