"""Geometric stiffening in `run`: the spin-up of an 8 m strip against a rotating Euler-Bernoulli
beam (docs/limits.md has the full 20 s table from benchmarks/spin_up.py)."""
import pytest

from shellbody.analysis.spin_up import compare_spin_up
from shellbody.errors import ShellbodyWarning


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))


def test_with_geometric_stiffening_the_peak_matches_the_stiffened_beam():
    result = compare_spin_up(True, end=10.0)
    model, beam = result["model"], result["reference"]
    print(f"\nstiffened: peak {model['peak']:.4f} m at {model['peak_time']:.2f} s; beam {beam['peak']:.4f} m at "
          f"{beam['peak_time']:.2f} s")
    assert model["peak"] == pytest.approx(beam["peak"], rel=0.01)      # 0.7526 against 0.7523 m
    assert model["peak_time"] == pytest.approx(beam["peak_time"], abs=0.1)


def test_with_the_frame_on_the_hub_the_residual_vibration_matches_the_beam():
    result = compare_spin_up(True, end=20.0)
    model, beam = result["model"], result["reference"]
    print(f"\nresidual vibration {model['residual']:.4e} m, beam {beam['residual']:.4e} m")
    assert model["residual"] == pytest.approx(beam["residual"], rel=0.05)   # 7.628e-3 against 7.588e-3 m
    assert model["peak"] == pytest.approx(beam["peak"], rel=0.01)


def test_without_it_the_linear_model_diverges_above_the_softest_frequency_and_says_why():
    with pytest.warns(ShellbodyWarning):
        result = compare_spin_up(False, end=20.0)
    assert result["end"] < 20.0      # the beam diverges too (3e22 m at 18.8 s)
    assert "spins faster than its softest held mode" in result["failure"]
    assert "set geometric_stiffening = true" in result["failure"]


def test_without_it_the_strip_is_too_soft_and_a_warning_says_so():
    with pytest.warns(ShellbodyWarning, match="body 'strip' spins at .* centrifugal \\(geometric\\) stiffening"):
        result = compare_spin_up(False, end=10.0)
    stiffened = compare_spin_up(True, end=10.0)["reference"]
    assert result["model"]["peak"] > 1.2 * stiffened["peak"]           # 2131 m at 10 s (diverging) against 0.752 m
    assert result["model"]["peak_time"] > stiffened["peak_time"] + 1.0  # still growing at 10 s; the beam peaks at 6.54 s
