"""A step too long to follow a scene's loads is warned of, naming the load and a step that follows it."""
import numpy as np
import pytest

from conftest import run_cli as run
from shellbody.fmu.step_loads import QUADRATIC
from shellbody.analysis.load_sampling import sampling_error, step_sampling_warning, time_signals
from shellbody.scene.loader import load_scene, shipped_scene

PENDULUM = shipped_scene("double_pendulum")
TORQUE = "-200*sin(8*pi*t)"   # the double pendulum's load: a period of 0.25 s


def sine(t):
    return -200 * np.sin(8 * np.pi * t)


def test_a_sampled_sine_is_lost_at_one_and_two_steps_a_period_and_converges_at_second_order():
    assert sampling_error(sine, 1.0, 0.25) == pytest.approx(1.0, abs=1e-3)
    assert sampling_error(sine, 1.0, 0.125) == pytest.approx(1.0, abs=1e-3)   # every sample is a zero
    for n in (25, 50):
        omega_h = 2 * np.pi / n
        # the line's error (f''/2) s (1 - s) h^2 over a step, rms (1/30)^(1/2), against sin's rms
        assert sampling_error(sine, 1.0, 0.25 / n) == pytest.approx(omega_h**2 / (2 * np.sqrt(30)), rel=0.02)
    # the quadratic macro-step scheme samples the middle too: two steps a period follow it
    assert sampling_error(sine, 1.0, 0.125, QUADRATIC.nodes) < 0.06


def test_a_jump_is_smeared_by_every_step_and_a_constant_not_at_all():
    def jump(t):
        return 1.0 * (t > 0.1)

    coarse, fine = sampling_error(jump, 1.0, 1e-2), sampling_error(jump, 1.0, 1e-4)
    assert fine / coarse == pytest.approx(0.1, rel=0.3)   # e ~ sqrt(h)
    assert coarse < 0.25   # below the warning at an ordinary step
    assert sampling_error(lambda t: np.full(np.shape(t), 3.0), 1.0, 0.5) == 0.0


def test_the_warning_names_the_load_and_a_step_that_follows_it():
    scene = load_scene(PENDULUM)
    assert [name for name, _ in time_signals(scene)] == ["load 'loads[0]' (torque on shell.hinge), z component"]
    message = step_sampling_warning(scene, 1.0, 0.25, "step")
    assert "the step 0.25 s cannot follow load 'loads[0]' (torque on shell.hinge), z component" in message
    assert "off by 100%" in message and "lost" in message
    advised = float(message.split("at most ")[1].split(" s")[0])
    assert advised == pytest.approx(0.03125, rel=1e-3)
    assert sampling_error(time_signals(scene)[0][1], 1.0, advised) <= 0.1
    assert "lost" not in step_sampling_warning(scene, 1.0, 0.1, "step")
    assert step_sampling_warning(scene, 1.0, 0.02, "step") is None
    assert step_sampling_warning(scene, 1.0, 0.125, "macro step", QUADRATIC.nodes) is None


def test_a_load_not_finite_between_the_steps_is_left_to_the_run(tmp_path):
    text = PENDULUM.read_text().replace(f'"{TORQUE}"', '"1/(t - 0.3)"')
    (tmp_path / "s.toml").write_text(text)
    assert step_sampling_warning(load_scene(tmp_path / "s.toml"), 1.0, 0.25, "step") is None


def test_run_warns_where_the_pendulum_would_silently_stand_still(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))
    code, _, err = run(capsys, "run", "double_pendulum", "--end", "1", "--step", "0.125", "--modes", "3",
                       "--no-plot", "--out", str(tmp_path))
    assert code == 0
    assert "the step 0.125 s cannot follow load 'loads[0]'" in err
    code, _, err = run(capsys, "run", "double_pendulum", "--end", "0.1", "--step", "0.01", "--modes", "3",
                       "--no-plot", "--out", str(tmp_path))
    assert code == 0 and "cannot follow" not in err
