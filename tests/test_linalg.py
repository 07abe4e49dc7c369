"""The sparse symmetric solve: its conditioning estimate against the exact condition number, its two
SuperLU orderings against each other, and iterative refinement in extended precision."""
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from conftest import thin_roof
from shellbody.assembly import ShellOperators
from shellbody.elements import ELEMENTS
from shellbody.analysis.discretize import free_tangent_basis
from shellbody import linalg
from shellbody.analysis import static
from shellbody.errors import ShellbodyWarning
from shellbody.linalg import (EXTENDED, METIS_MIN_SIZE, WARNED_ERROR, _superlu, column_nodes, factorize_symmetric,
                              refined_solve, scaled_condition, solve_symmetric, superlu_ordering)
from shellbody.material import Material, Section
from shellbody.mesh.generators import cylindrical_panel
from shellbody.scene.loader import load_scene

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from independent_solve import augmented_solve  # noqa: E402


def clamped_panel(thickness: float) -> tuple[sp.csr_matrix, np.ndarray, sp.csr_matrix]:
    """A cylindrical ECSS-MITC3 panel clamped along its first generator line, in five DOFs at every
    node (4650 unknowns): its stiffness A, the nodes of its unknowns and F with A = F^T F."""
    mesh = cylindrical_panel(1.0, 1.0, 60.0, N=30)
    ops = ShellOperators.build(mesh, Section(Material(2.0e11, 0.3, 7800.0), thickness), ELEMENTS["ecss-mitc3"])
    B = free_tangent_basis(ops, np.arange(6 * 31, ops.n_dof))
    F = (ops.energy_operator(director_spring=False) @ B).tocsr()
    return (F.T @ F).tocsr(), column_nodes(B), F


def test_the_scaled_condition_number_is_that_of_the_jacobi_scaled_matrix():
    """cond_1(D^-1/2 A D^-1/2) for an SPD matrix whose DOFs have units 1e-6 .. 1e6 apart: the estimate
    (a lower bound by construction) within a factor 3 of the exact value, and blind to the units."""
    rng = np.random.default_rng(4)
    B = rng.normal(size=(40, 40))
    S = B @ B.T + 1e-3 * np.eye(40)
    units = 10.0 ** rng.uniform(-6, 6, size=40)
    A = sp.csc_matrix(units[:, None] * S * units[None, :])
    d = 1.0 / np.sqrt(A.diagonal())
    exact = np.linalg.cond(d[:, None] * A.toarray() * d[None, :], 1)
    estimate = scaled_condition(A, factorize_symmetric(A, "test"))
    assert exact / 3 <= estimate <= exact * (1 + 1e-9)
    scaled_up = scaled_condition(A * 1e8, factorize_symmetric(A * 1e8, "test"))
    assert abs(scaled_up / estimate - 1) < 1e-9


@pytest.mark.skipif(importlib.util.find_spec("pymetis") is None, reason="pymetis (the 'fast' or 'test' extra) is not installed")
def test_nested_dissection_and_minimum_degree_orderings_give_the_same_solutions(monkeypatch):
    """A clamped ECSS-MITC3 panel of 5766 DOFs, one and two right-hand sides: the two orderings agree
    to round-off; METIS is the default from METIS_MIN_SIZE DOFs."""
    mesh = cylindrical_panel(1.0, 1.0, 60.0, N=30)
    section = Section(Material(2.0e11, 0.3, 7800.0), 0.01)
    K = ShellOperators.build(mesh, section, ELEMENTS["ecss-mitc3"]).stiffness()
    free = np.arange(6 * 31, K.shape[0])   # the first generator line clamped
    A = K[free][:, free]
    monkeypatch.delenv("SHELLBODY_ORDERING", raising=False)
    assert superlu_ordering(METIS_MIN_SIZE) == "metis" and superlu_ordering(METIS_MIN_SIZE - 1) == "mmd"
    B = np.random.default_rng(0).standard_normal((A.shape[0], 2))
    x, X = {}, {}
    for ordering in ("mmd", "metis"):
        monkeypatch.setenv("SHELLBODY_ORDERING", ordering)
        x[ordering] = solve_symmetric(A, B[:, 0], ordering)
        X[ordering] = factorize_symmetric(A, ordering).solve(B)
    scale = np.abs(x["mmd"]).max()
    # measured 5e-12 refined, 1e-11 unrefined; the unrefined bound is the scaled condition number
    # (8.8e6) times the round-off
    np.testing.assert_allclose(x["metis"], x["mmd"], rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(X["metis"], X["mmd"], rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(X["metis"][:, 0], x["metis"], rtol=0, atol=1e-9 * scale)


@pytest.mark.skipif(importlib.util.find_spec("pymetis") is None, reason="pymetis (the 'fast' or 'test' extra) is not installed")
def test_nested_dissection_of_the_nodes_keeps_each_nodes_unknowns_together(monkeypatch):
    """The panel of the test above with METIS ordering the nodes' graph: the same solutions as the
    minimum degree's, and the ordering a permutation in which each node's unknowns are consecutive,
    in their own order."""
    A, nodes, _ = clamped_panel(0.01)
    assert np.array_equal(np.unique(nodes), np.arange(31, 31 * 31)) and np.all(np.bincount(nodes)[31:] == 5)
    b = np.random.default_rng(1).standard_normal(A.shape[0])
    monkeypatch.setenv("SHELLBODY_ORDERING", "mmd")
    reference = solve_symmetric(A, b, "mmd")
    monkeypatch.setenv("SHELLBODY_ORDERING", "metis")
    factor = factorize_symmetric(A, "metis by nodes", nodes)
    order = factor._order
    assert np.array_equal(np.sort(order), np.arange(A.shape[0]))
    ordered_nodes = nodes[order]
    starts = np.flatnonzero(np.diff(ordered_nodes)) + 1
    assert len(starts) + 1 == len(np.unique(nodes))      # each node appears in one run
    assert np.all(np.diff(order)[np.diff(ordered_nodes) == 0] == 1)
    with pytest.raises(ValueError, match="4649 nodes given for 4650 unknowns"):
        factorize_symmetric(A, "metis by nodes", nodes[1:])
    scale = np.abs(reference).max()
    # refined, measured 2.4e-12; the tolerance of the test above
    np.testing.assert_allclose(solve_symmetric(A, b, "metis by nodes", nodes), reference, rtol=0, atol=1e-10 * scale)


def thin_panel_system() -> tuple[sp.csr_matrix, sp.csr_matrix, np.ndarray, list]:
    """The panel at t = 1e-7 (scaled condition number 3.2e12): F with A = F^T F, A, a right-hand side,
    and two factorisations of A whose round-off differs (two orderings)."""
    A, _, F = clamped_panel(1e-7)
    b = np.random.default_rng(1).standard_normal(A.shape[0])
    factors = [_superlu(sp.csc_matrix(A), ordering) for ordering in ("MMD_AT_PLUS_A", "COLAMD")]
    assert 1e12 < scaled_condition(A, factors[0]) < 1e13
    return F, A, b, factors


def relative_difference(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.abs(x - y).max() / np.abs(y).max())


@pytest.mark.skipif(EXTENDED is np.float64, reason="long double is double on this platform")
def test_refinement_in_extended_precision_makes_a_thin_shells_solution_independent_of_the_factorisation():
    """Refined with residuals in double, the two factorisations' solutions differ by 2.4e-5 of their
    size (the next test).  In extended precision on A they differ by 8.9e-9,
    within the extended round-off times the condition number (3.5e-7); on A's root F by 9e-17, and
    that solution, of F^T F, is 3.5e-5 from the one of A, whose entries are F^T F rounded."""
    F, A, b, factors = thin_panel_system()
    condition = scaled_condition(A, factors[0])
    (x0, error0), (x1, error1) = (refined_solve(A, b, lu) for lu in factors)
    assert relative_difference(x1, x0) < np.finfo(EXTENDED).eps * condition
    assert relative_difference(x1, x0) <= error0 + error1
    (y0, error0), (y1, error1) = (refined_solve(A, b, lu, F) for lu in factors)
    assert relative_difference(y1, y0) < 1e-15 and max(error0, error1) < 1e-15
    assert relative_difference(x0, y0) > 1e-6


def test_without_extended_precision_an_inaccurate_refinement_is_warned_with_its_error(monkeypatch):
    """Where long double is double (emulated here), the thin panel's refinement stalls: the warning
    gives its estimate of the error (2.2e-5 and 1.9e-5 for the two factorisations), which accounts
    for the difference between their solutions (2.4e-5)."""
    monkeypatch.setattr(linalg, "EXTENDED", np.float64)
    _, A, b, factors = thin_panel_system()
    with pytest.warns(ShellbodyWarning, match="iterative refinement estimates the solution's relative error at"):
        x = solve_symmetric(A, b, "thin panel")
    y, error = refined_solve(A, b, factors[1])
    x0, error0 = refined_solve(A, b, factors[0])
    assert error0 > WARNED_ERROR and relative_difference(y, x) <= error0 + error


@pytest.mark.skipif(EXTENDED is np.float64, reason="long double is double on this platform")
@pytest.mark.parametrize("scale", [1e-3, 1e-6])
def test_a_thin_roofs_static_solution_is_that_of_an_independent_solve(monkeypatch, tmp_path, scale):
    """The Scordelis-Lo roof made 1e3 and 1e6 times thinner (scaled condition numbers 5.4e9 and
    4.8e14): the static solve equals the augmented system's solution to within that solve's own
    accuracy, 10 eps times the square root of the condition number (measured 1.4e-13 and 7.1e-13;
    refined in double before, the deflection at 1e-6 was 0.6-1.0% off, depending on the ordering)."""
    seen = {}

    def recorded(A, b, what, nodes=None, root=None):
        seen.update(A=A, b=b, root=root, x=solve_symmetric(A, b, what, nodes, root))
        return seen["x"]

    monkeypatch.setattr(static, "solve_symmetric", recorded)
    static.solve_static(load_scene(thin_roof(tmp_path, scale)))
    condition = scaled_condition(seen["A"], factorize_symmetric(seen["A"], "roof"))
    independent = augmented_solve(seen["root"], seen["b"])
    assert relative_difference(seen["x"], independent) < 10 * np.finfo(float).eps * np.sqrt(condition)
