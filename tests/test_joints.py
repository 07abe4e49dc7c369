"""Each joint type against a closed-form motion."""
import numpy as np
import pytest

from shellbody.dynamics.flexible_body import FloatingBody
from shellbody.dynamics.generalized_alpha import GeneralizedAlpha
from shellbody.dynamics.joints import Joint
from shellbody.dynamics.system import BodyState, FrameLoad, MultibodySystem

ROD_M, ROD_L = 2.0, 0.8
ROD_J = ROD_M * ROD_L**2 / 12


def rod(name="rod"):
    """A slender rod along x, centre of mass at the origin, ends at +-L/2."""
    return FloatingBody.rigid(name, ROD_M, np.diag([1e-4, ROD_J, ROD_J]),
                              {"end": np.array([-ROD_L / 2, 0, 0]), "centre": np.zeros(3)})


def simulate(system, states, h, n, rho_inf=1.0):
    solver = GeneralizedAlpha(system, rho_inf=rho_inf)
    s = solver.start(0.0, states)
    out = [s]
    for _ in range(n):
        s, _ = solver.step(s, h)
        out.append(s)
    return out


def at_rest(R):
    return BodyState(np.asarray(R, float), np.eye(3), np.zeros(0), np.zeros(6))


def test_driven_joint_follows_its_angle_and_needs_the_inertial_torque():
    f = lambda t: (0.5 * np.sin(3 * t), 1.5 * np.cos(3 * t), -4.5 * np.sin(3 * t))
    end = np.array([-ROD_L / 2, 0, 0])
    system = MultibodySystem([rod()], [Joint("drive", "driven", "rod", "end", None, "pivot", angle=f)],
                             ground={"pivot": (end, np.eye(3))})
    # started at rest: the solver makes the initial velocity consistent with f'(0) itself.
    # rho_inf < 1: with rho_inf = 1 the index-3 scheme's multipliers do not converge (Arnold & Bruls 2007)
    history = simulate(system, [at_rest([0, 0, 0])], 1e-3, 1000, rho_inf=0.9)
    joint = system.joints[0]
    for s in history[::100]:
        a = system.pose(s.bodies, "rod", "end")
        b = system.pose(s.bodies, None, "pivot")
        phi, rate = joint.angle_and_rate(a, b, s.bodies[0].v, np.zeros(0))
        assert phi == pytest.approx(f(s.t)[0], abs=1e-9)
        assert rate == pytest.approx(f(s.t)[1], abs=1e-4)
        # the multiplier of the angle equation is minus the driving torque J_pivot phi''
        expected = -(ROD_J + ROD_M * ROD_L**2 / 4) * f(s.t)[2]
        assert s.lam[-1] == pytest.approx(expected, abs=1e-4 * ROD_M * ROD_L**2)


def test_spherical_pendulum_conserves_energy_and_vertical_angular_momentum():
    end = np.array([-ROD_L / 2, 0, 0])
    system = MultibodySystem([rod()], [Joint("ball", "spherical", "rod", "end", None, "pivot")],
                             ground={"pivot": (end, np.eye(3))}, gravity=np.array([0, 0, -9.81]))
    start = at_rest([0, 0, 0])
    start.v = np.array([0, 0.8, 0, 0, 0, 2.0])   # a sideways spin about z with the matching centre velocity
    history = simulate(system, [start], 5e-4, 2000)

    def energy_and_lz(s):
        b = s.bodies[0]
        kin, _, pot = system.energies(s.bodies)
        P, L = system.bodies[0].momenta(b.R - end, b.A, b.q, b.v)
        return kin + pot, L[2]

    e0, l0 = energy_and_lz(history[0])
    for s in history[::200]:
        e, lz = energy_and_lz(s)
        assert e == pytest.approx(e0, abs=1e-4 * abs(e0) + 1e-6)
        assert lz == pytest.approx(l0, rel=1e-5)  # conserved to second order in h, not exactly
        assert np.abs(system.constraints(s.bodies, s.t)[0]).max() < 1e-10
    assert np.ptp([s.bodies[0].R[2] for s in history]) > 0.01   # it really swings


def test_prismatic_joint_slides_under_a_constant_force():
    force = np.array([3.0, 1.0, -2.0])  # only its component along the axis (x) does work
    block = FloatingBody.rigid("block", 4.0, np.diag([1.0, 1.0, 1.0]), {"slot": np.zeros(3)})
    # the joint axis z is the global x axis: joint axes (x, y, z) = (-z, y, x) in global terms
    axes = np.column_stack([[0.0, 0, -1], [0.0, 1, 0], [1.0, 0, 0]])
    system = MultibodySystem([block], [Joint("slide", "prismatic", "block", "slot", None, "rail", axes=axes)],
                             ground={"rail": (np.zeros(3), np.eye(3))},
                             loads=[FrameLoad("block", "slot", lambda t: force, lambda t: np.array([0.3, -0.2, 0.1]))])
    history = simulate(system, [at_rest([0, 0, 0])], 1e-3, 500)
    s = history[-1]
    assert s.bodies[0].R[0] == pytest.approx(0.5 * force[0] / 4.0 * s.t**2, rel=1e-9)
    np.testing.assert_allclose(s.bodies[0].R[1:], 0.0, atol=1e-12)
    np.testing.assert_allclose(s.bodies[0].A, np.eye(3), atol=1e-12)


def test_fixed_joint_makes_two_bodies_move_as_one():
    a, b = rod("a"), rod("b")
    b.frames["end"] = type(b.frames["end"])(np.array([ROD_L / 2, 0, 0]), np.zeros((6, 0)))
    joints = [Joint("weld", "fixed", "a", "centre", "b", "end"),
              Joint("hinge", "revolute", "a", "end", None, "pivot")]
    ground = {"pivot": (np.array([-ROD_L / 2, 0, 0]), np.eye(3))}
    torque = 1.5
    system = MultibodySystem([a, b], joints, ground,
                             loads=[FrameLoad("a", "end", lambda t: np.zeros(3), lambda t: np.array([0, 0, torque]))])
    history = simulate(system, [at_rest([0, 0, 0]), at_rest([-ROD_L / 2, 0, 0])], 1e-3, 500)
    # the pair is one rigid body; about the pivot, rod a's centre is L/2 away and rod b's is on it
    J = 2 * ROD_J + ROD_M * (ROD_L / 2) ** 2
    s = history[-1]
    angle = np.arctan2(s.bodies[0].A[1, 0], s.bodies[0].A[0, 0])
    assert angle == pytest.approx(0.5 * torque / J * s.t**2, rel=1e-5)  # second order in h = 1 ms
    np.testing.assert_allclose(s.bodies[1].A, s.bodies[0].A, atol=1e-10)
