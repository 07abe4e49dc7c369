"""The elastic-rotation check's cheap bound: it never hides a rotation above the limit."""
import numpy as np

from shellbody.reduction.validity import mode_peak_rotations, peak_rotation


def test_the_mode_bound_is_never_below_the_peak_rotation():
    rng = np.random.default_rng(3)
    rows = rng.normal(size=(40, 3, 6))
    bound = mode_peak_rotations(rows)
    for q in rng.normal(size=(200, 6)):
        assert peak_rotation(rows, q) <= bound @ np.abs(q) * (1 + 1e-14)
    one_mode = np.eye(6)[2]   # a single mode: the bound is its peak, exactly
    assert bound @ one_mode == peak_rotation(rows, one_mode)
