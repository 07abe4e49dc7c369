"""The C kernel of the monolithic solver gives the NumPy code's results."""
from dataclasses import replace

import numpy as np
import pytest

from shellbody.analysis.build import build_system
from shellbody.dynamics.flexible_body import rotation_matrix
from shellbody.dynamics.generalized_alpha import GeneralizedAlpha
from shellbody.dynamics.native_kernel import c_compiler, library
from shellbody.scene.loader import load_scene, shipped_scene

pytestmark = pytest.mark.skipif(c_compiler() is None, reason="needs a C compiler")


def pendulum():
    scene = load_scene(shipped_scene("double_pendulum"))
    scene.bodies["shell"].basis = "craig-bampton"
    return build_system(scene)


def test_the_kernel_builds_and_is_used():
    assert library() is not None
    assert all(b._native is not None for b in pendulum().system.bodies)


@pytest.mark.parametrize("q_scale", [0.0, 1e-3, 1.0])
def test_kernel_and_numpy_agree_on_mass_forces_and_frames(q_scale):
    rng = np.random.default_rng(7)
    for body in pendulum().system.bodies:   # a flexible shell (17 DOFs) and a rigid plate
        body.damping = rng.uniform(0, 5, body.n_modes)
        R, A = rng.normal(size=3), rotation_matrix(rng.normal(size=3))
        q, v = q_scale * rng.normal(size=body.n_modes), 10 * rng.normal(size=body.n_vel)
        native = body.configure(R, A, q, v)
        numpy_ = body.configure(R, A, q)
        h = body.quadratic_forces(A, q, v, numpy_)
        assert native.quadratic is not None and numpy_.quadratic is None
        assert np.abs(native.mass - numpy_.mass).max() <= 1e-13 * np.abs(numpy_.mass).max()
        assert np.abs(native.quadratic - h).max() <= 1e-12 * np.abs(h).max()
        for name, pose in numpy_.frames.items():
            for a, b in zip(native.frames[name], pose):
                assert np.abs(a - b).max() <= 1e-13 * max(np.abs(b).max(), 1.0)


def test_a_run_with_the_kernel_equals_one_without():
    """200 generalized-alpha steps of the double pendulum: the joint angles to 1e-11 rad."""
    built = pendulum()
    angles = []
    for use_kernel in (True, False):
        system = built.system
        for i, b in enumerate(system.bodies):
            system.bodies[i] = replace(b, use_kernel=use_kernel)
        solver = GeneralizedAlpha(system)
        s = solver.start(0.0, built.states)
        for _ in range(200):
            s, _ = solver.step(s, 1e-3)
        angles.append([system.joint_angle_and_rate(s.bodies, j.name)[0] for j in system.joints])
    assert np.abs(np.subtract(*angles)).max() < 1e-11
