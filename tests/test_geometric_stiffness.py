"""The geometric stiffness of membrane prestress: a spinning cantilever strip stiffens in its
first flapwise mode by Southwell's coefficient, omega^2 = omega_0^2 + 1.193 Omega^2."""
import numpy as np
import pytest

from shellbody.assembly import ShellOperators
from shellbody.eigen import lowest_modes
from shellbody.elements import get_element
from shellbody.geometric_stiffness import geometric_stiffness, membrane_resultants
from shellbody.linalg import solve_symmetric
from shellbody.material import Material, Section
from shellbody.mesh.generators import rectangular_plate

# first flapwise mode of a uniform cantilever spinning about its root, hub radius 0
# (Wright, Smith, Thompson & Worley 1982; Southwell coefficient of the first mode)
SOUTHWELL_FIRST_FLAP = 1.1933


@pytest.mark.parametrize("element", ["ecss-mitc3", "mitc3"])
def test_a_spinning_cantilever_strip_stiffens_by_southwells_coefficient(element):
    L, b, t, Omega = 8.0, 0.2, 0.01, 1.0
    mesh = rectangular_plate(L, b, N=40, M=2)
    mesh.nodes[:, 1] -= b / 2    # the strip's centre line on the spin's radial line, so no in-plane bending
    section = Section(Material(7.0e10, 0.0, 2700.0), t)
    ops = ShellOperators.build(mesh, section, get_element(element))
    K = ops.stiffness().tocsr()
    M_t, M_r = ops.mass_parts()
    M = (M_t + M_r).tocsr()
    clamped = np.flatnonzero(mesh.nodes[:, 0] < 1e-9)
    held = (6 * clamped[:, None] + np.arange(6)).ravel()
    free = np.setdiff1d(np.arange(K.shape[0]), held)
    # the centrifugal load of a spin Omega about z through the root, and its membrane tension
    acceleration = np.zeros((mesh.n_nodes, 6))
    acceleration[:, :2] = Omega**2 * mesh.nodes[:, :2]
    load = M_t @ acceleration.ravel()
    u = np.zeros(K.shape[0])
    u[free] = solve_symmetric(K[free][:, free], load[free], "spinning strip")
    N = membrane_resultants(ops, u)
    x = mesh.nodes[mesh.triangles].mean(axis=1)[:, 0]
    middle = np.argmin(np.abs(x - L / 2))
    tension = 2700.0 * t * Omega**2 * (L**2 - x[middle] ** 2) / 2   # rho t Omega^2 (L^2 - x^2) / 2
    along = ops.geometry.frames[middle][0, :2]       # the strip's axis (global x) in the element frame
    assert along @ N[middle] @ along == pytest.approx(tension, rel=0.01)
    Kg = geometric_stiffness(mesh, N)[free][:, free]
    vals, vecs = lowest_modes(K[free][:, free], M[free][:, free], 1, "cantilever strip")
    phi = vecs[:, 0]
    flap = np.abs(phi.reshape(-1, 6)[:, 2]).max() / np.abs(phi.reshape(-1, 6)[:, :3]).max()
    assert flap > 0.99                                           # the first mode is flapwise
    alpha = float(phi @ (Kg @ phi)) / Omega**2                   # phi is M-orthonormal
    print(f"\n{element}: Southwell coefficient {alpha:.4f} (reference {SOUTHWELL_FIRST_FLAP})")
    assert alpha == pytest.approx(SOUTHWELL_FIRST_FLAP, rel=0.01)
