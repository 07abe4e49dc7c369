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
