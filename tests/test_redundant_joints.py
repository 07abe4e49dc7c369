"""Redundant joints: found at the start with the joints named, and solved with minimum-norm
multipliers in `run` and in `cosim` (before: numpy's LinAlgError)."""
import numpy as np
import pytest

from shellbody.analysis.transient import Transient
from shellbody.errors import ShellbodyWarning
from shellbody.fmu.constraint_coupling import ConstraintCoupling
from shellbody.fmu.stepping import advance
from shellbody.scene.loader import load_scene, shipped_scene

TWIN = '''[[joints]]
name = "plate_hinge_twin"
type = "revolute"
a = "plate.hinge"
b = "shell.tip"
axis = {axis}

[[loads]]'''


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))


def pendulum_with_twin(tmp_path, axis):
    path = tmp_path / f"twin_{axis[1]}.toml"
    path.write_text(shipped_scene("double_pendulum").read_text().replace("[[loads]]", TWIN.format(axis=axis), 1))
    return load_scene(path)


def joint_angles(scene, end=0.2):
    with pytest.warns(ShellbodyWarning, match="'plate_hinge', 'plate_hinge_twin' are redundant") as record:
        run = Transient(scene, end=end)
        rows = [(r.values["shell_angle"], r.values["plate_angle"], r.state.lam.copy()) for r in run.steps()]
    assert len(record) == 1
    return np.array([r[:2] for r in rows]), rows[-1][2], run


def test_a_duplicated_hinge_gives_the_single_hinges_motion_and_halves_its_reaction(tmp_path):
    twin, lam, run = joint_angles(pendulum_with_twin(tmp_path, "[0.0, 0.0, 1.0]"))
    single = Transient(load_scene(shipped_scene("double_pendulum")), end=0.2)
    reference = []
    for r in single.steps():
        reference.append((r.values["shell_angle"], r.values["plate_angle"]))
        lam_single = r.state.lam
    np.testing.assert_allclose(twin, np.array(reference), atol=1e-10)
    sizes = [j.size for j in run.built.system.joints]
    first, second = lam[sizes[0]:sizes[0] + sizes[1]], lam[sizes[0] + sizes[1]:]
    np.testing.assert_allclose(first, second, atol=1e-9 * np.abs(first).max())     # the minimum-norm split
    np.testing.assert_allclose(first + second, lam_single[sizes[0]:], atol=1e-8 * np.abs(lam_single).max())


def test_hinges_on_perpendicular_axes_weld_the_plate(tmp_path):
    angles, _, _ = joint_angles(pendulum_with_twin(tmp_path, "[1.0, 0.0, 0.0]"))
    assert np.abs(angles[:, 1]).max() < 1e-9          # the plate cannot turn on the shell
    assert np.ptp(angles[:, 0]) > 0.05                 # and the shell still swings


def test_cosim_with_a_duplicated_hinge(tmp_path):
    scene = pendulum_with_twin(tmp_path, "[0.0, 0.0, 1.0]")
    with pytest.warns(ShellbodyWarning, match="are redundant"):
        co = ConstraintCoupling(scene)
    angles = []
    for _ in range(100):
        advance(co, 1e-3)
        angles.append((co.joint_angle("ground_hinge"), co.joint_angle("plate_hinge")))
    co.close()
    reference = [(r.values["shell_angle"], r.values["plate_angle"])
                 for r in Transient(load_scene(shipped_scene("double_pendulum")), end=0.1).steps()][1:]
    assert np.abs(np.array(angles) - np.array(reference)).max() < 1e-3


def test_the_truncated_solve_drops_what_the_matrix_does_not_determine_not_what_its_units_make_small():
    """Rows and columns 1e12 apart in scale: the unscaled SVD put the determined direction at 1e-12
    of the largest and dropped it; equilibrated, it is solved, and only a true null direction goes."""
    from shellbody.dynamics.redundancy import truncated_solve

    scale = np.diag([1.0, 1e-6, 1e-6])
    A = scale @ np.array([[2.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 4.0]]) @ scale
    x = np.array([1.0, -2e6, 3e6])
    got, dropped = truncated_solve(A, A @ x)
    assert len(dropped) == 0
    np.testing.assert_allclose(got, x, rtol=1e-9)
    singular = A.copy()
    singular[2] = singular[1] * 1e3   # a repeated equation in other units
    singular[:, 2] = 0.0
    b = singular @ np.array([1.0, -2e6, 0.0])
    got, dropped = truncated_solve(singular, b)
    assert dropped.shape == (1, 3) and np.isclose(np.linalg.norm(dropped), 1.0)
    assert abs(dropped[0, 2]) == pytest.approx(1.0)   # the column no equation holds
    np.testing.assert_allclose(singular @ got, b, rtol=1e-9, atol=1e-9 * np.abs(b).max())


def test_the_single_pendulums_pin_is_not_called_redundant_in_cosim():
    """The coupling's Jacobian had a determined direction (the pin's force along the beam ramping over
    the step with zero mean) at 2e-9 of its largest singular value, near the rank tolerance of 1e-9,
    and the pin was warned redundant through the bodies at 7.7 ms; equilibrated, the smallest is
    1.6e-5 to 1.6e-4 of the largest."""
    import warnings
    from shellbody.fmu.cosim_run import CosimRun

    with warnings.catch_warnings():
        warnings.simplefilter("error", ShellbodyWarning)
        run = CosimRun(load_scene(shipped_scene("single_pendulum")), end=0.01)
        assert list(run.steps())[-1].t == pytest.approx(0.01)
