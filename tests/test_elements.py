"""Element-level checks: patch tests, rigid modes, invariance, ECSS smoothing, mass."""
import numpy as np
import pytest
import scipy.linalg as sl

from conftest import distorted_patch_nodes
from shellbody.linalg import solve_symmetric
from shellbody.analysis.stress import corner_strains
from shellbody.assembly import ShellOperators, mass_matrix
from shellbody.elements import ELEMENTS
from shellbody.elements.options import ElementOptions
from shellbody.mesh import generators
from shellbody.mesh.trimesh import LOCAL_EDGES, TriMesh
from scipy.spatial import Delaunay

ALL = sorted(ELEMENTS)


def tilted_patch(seed: int) -> tuple[TriMesh, np.ndarray]:
    """A distorted Delaunay patch of the unit square, rotated into a general plane."""
    rng = np.random.default_rng(seed)
    xy = distorted_patch_nodes(rng)
    tris = Delaunay(xy).simplices
    p = xy[tris]
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    ccw = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] > 0
    tris[~ccw] = tris[~ccw][:, ::-1]
    rot = sl.expm(np.cross(np.eye(3), [0.4, -0.7, 0.3]))
    nodes = np.column_stack([xy, np.zeros(len(xy))]) @ rot.T + [0.3, -1.0, 2.0]
    return TriMesh(nodes, tris), rot


def solve_patch(mesh: TriMesh, section, element, exact: np.ndarray) -> np.ndarray:
    """Prescribe the exact field on the boundary nodes, solve the interior without load."""
    K = ShellOperators.build(mesh, section, ELEMENTS[element]).stiffness()
    bnodes = mesh.edges.boundary_nodes()
    fixed = (6 * bnodes[:, None] + np.arange(6)).ravel()
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    u = exact.copy()
    u[free] = solve_symmetric(K[free][:, free], -K[free][:, fixed] @ exact[fixed], "patch")
    return u


def membrane_field(mesh, rot, eps=(2e-3, -1e-3, 3e-3), omega=5e-3):
    local = (mesh.nodes - [0.3, -1.0, 2.0]) @ rot
    X, Y = local[:, 0], local[:, 1]
    ex, ey, g = eps
    ux = ex * X + 0.5 * g * Y - omega * Y
    uy = 0.5 * g * X + ey * Y + omega * X
    u = np.zeros((mesh.n_nodes, 6))
    u[:, :3] = np.column_stack([ux, uy, 0 * X]) @ rot.T
    u[:, 3:] = np.array([0, 0, omega]) @ rot.T
    return u.ravel(), np.array(eps)


def bending_field(mesh, rot, kappa=(0.3, -0.2, 0.5)):
    local = (mesh.nodes - [0.3, -1.0, 2.0]) @ rot
    X, Y = local[:, 0], local[:, 1]
    kx, ky, kxy = kappa
    w = -(kx * X**2 + ky * Y**2 + kxy * X * Y) / 2
    wx, wy = -(kx * X + kxy * Y / 2), -(ky * Y + kxy * X / 2)
    u = np.zeros((mesh.n_nodes, 6))
    u[:, :3] = np.column_stack([0 * X, 0 * X, w]) @ rot.T
    u[:, 3:] = np.column_stack([wy, -wx, 0 * X]) @ rot.T   # theta_x = w_y, theta_y = -w_x
    return u.ravel(), np.array(kappa)


def strains_in_patch_frame(ops, u, rot):
    """Corner strains rotated from each element frame into the patch frame (X, Y)."""
    from shellbody.elements.operators import voigt_rotation
    eps, kap = corner_strains(ops, u)
    q = np.einsum("di,edj->eij", rot[:, :2], ops.geometry.frames[:, :, :2])  # element -> patch
    T = voigt_rotation(q)
    return np.einsum("eab,ecb->eca", T, eps), np.einsum("eab,ecb->eca", T, kap)


@pytest.mark.parametrize("element", ALL)
@pytest.mark.parametrize("field", ["membrane", "bending"])
@pytest.mark.parametrize("seed", [1, 2])
def test_patch_test_reproduces_constant_states(section, element, field, seed):
    mesh, rot = tilted_patch(seed)
    exact, state = (membrane_field if field == "membrane" else bending_field)(mesh, rot)
    u = solve_patch(mesh, section, element, exact)
    assert np.abs(u - exact).max() <= 1e-10 * np.abs(exact).max()
    ops = ShellOperators.build(mesh, section, ELEMENTS[element])
    eps, kap = strains_in_patch_frame(ops, u, rot)
    got, other = (eps, kap) if field == "membrane" else (kap, eps)
    assert np.abs(got - state).max() <= 1e-10 * np.abs(state).max()
    assert np.abs(other).max() <= 1e-10 * np.abs(state).max()


@pytest.mark.parametrize("element", ALL)
@pytest.mark.parametrize("mesh", [
    generators.rectangular_plate(1.0, N=4, distortion=0.25, seed=3),
    generators.cylindrical_panel(1.0, 1.0, 70.0, N=4, distortion=0.25, seed=3),
    generators.hyperboloid_octant(N=4),
    generators.cylindrical_panel(1.0, 1.0, 70.0, N=3, pattern="crossed", distortion=0.25, seed=3),
], ids=["flat", "cylinder", "hyperboloid", "crossed-cylinder"])
def test_free_stiffness_has_exactly_six_zero_modes(section, element, mesh):
    K = ShellOperators.build(mesh, section, ELEMENTS[element]).stiffness().toarray()
    np.testing.assert_allclose(K, K.T, atol=1e-12 * np.abs(K).max())
    lam = sl.eigvalsh(K) / np.abs(K).max()
    assert np.sum(np.abs(lam) < 1e-12) == 6
    assert lam[6] > 1e-10


@pytest.mark.parametrize("element", ["mitc3", "ecss-mitc3", "ns-fem", "mitc3+", "mitc3+-flat", "ecss-mitc3+"])
def test_stiffness_does_not_depend_on_node_numbering(section, element):
    mesh = generators.cylindrical_panel(1.0, 1.0, 60.0, N=4, distortion=0.2, seed=5)
    K = ShellOperators.build(mesh, section, ELEMENTS[element]).stiffness()
    for shift in (1, 2):
        rolled = TriMesh(mesh.nodes, np.roll(mesh.triangles, shift, axis=1))
        K2 = ShellOperators.build(rolled, section, ELEMENTS[element]).stiffness()
        assert abs(K - K2).max() <= 1e-12 * abs(K).max()


def test_dsg3_depends_on_node_numbering_as_documented(section):
    mesh = generators.rectangular_plate(1.0, N=3, distortion=0.2, seed=5)
    K = ShellOperators.build(mesh, section, ELEMENTS["dsg3"]).stiffness()
    rolled = TriMesh(mesh.nodes, np.roll(mesh.triangles, 1, axis=1))
    K2 = ShellOperators.build(rolled, section, ELEMENTS["dsg3"]).stiffness()
    assert abs(K - K2).max() > 1e-6 * abs(K).max()


def test_ecss_element_stiffness_couples_at_most_six_nodes(section):
    mesh = generators.rectangular_plate(1.0, N=4, distortion=0.2, seed=1)
    ops = ShellOperators.build(mesh, section, ELEMENTS["ecss-mitc3"])
    coupling = (ops.smoothing.S @ ops.membrane).tocsr()
    for e in range(mesh.n_elements):
        rows = coupling[9 * e:9 * e + 9]
        nodes = np.unique(rows.indices // 6)
        assert len(nodes) <= 6
        assert set(mesh.triangles[e]) <= set(nodes)


def tensor_trace_and_norm(voigt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Trace and largest absolute eigenvalue of (xx, yy, engineering xy) strain tensors, (..., 3)."""
    xx, yy, xy = voigt[..., 0], voigt[..., 1], 0.5 * voigt[..., 2]
    return xx + yy, np.abs(0.5 * (xx + yy)) + np.hypot(0.5 * (xx - yy), xy)


def test_ecss_strains_agree_at_the_edge_centres_from_both_sides(section):
    """Eq. 75-77: at an edge centre both elements carry the same smoothed tensor, so its traces
    agree. The proof needs an orthogonal map between the facets: with the rotation they agree to
    round-off. The projection maps the direction across the edge onto the other facet shortened by
    cos(phi), phi the fold angle, so in edge-aligned axes both maps are diag(1, cos phi) and the two
    sides' traces differ by sin^2(phi) (a eps_e,nn - b eps_k,nn), a + b = 1: at most sin^2(phi) times
    the larger of the two elements' own strains."""
    mesh = generators.hyperboloid_octant(N=8)
    topo = mesh.edges
    e, m = np.nonzero(topo.neighbour >= 0)
    k, mk = topo.neighbour[e, m], topo.neighbour_edge[e, m]
    u = np.random.default_rng(3).standard_normal(6 * mesh.n_nodes) * 1e-3
    for transfer in ("rotation", "projection"):
        ops = ShellOperators.build(mesh, section, ELEMENTS["ecss-mitc3"], ElementOptions(strain_transfer=transfer))
        normals = ops.geometry.normals
        sin2 = 1.0 - np.clip(np.sum(normals[e] * normals[k], axis=1), -1, 1) ** 2
        own = (ops.membrane @ u, ops.bending @ u)
        for corner, raw in zip(corner_strains(ops, u), own):
            trace, _ = tensor_trace_and_norm(corner[:, LOCAL_EDGES].mean(axis=2))   # (E, 3) at edge centres
            _, size = tensor_trace_and_norm(raw.reshape(-1, 3))
            jump = np.abs(trace[e, m] - trace[k, mk])
            larger = np.maximum(size[e], size[k])
            if transfer == "rotation":
                assert jump.max() <= 1e-10 * larger.max()
            else:
                assert np.all(jump <= sin2 * larger * (1 + 1e-9) + 1e-12 * larger.max())
                assert jump.max() > 1e-3 * larger.max()    # the bound is not met trivially


def mirrored(mesh: TriMesh, axis: int, at: float) -> TriMesh:
    """The mesh joined with its mirror image across the plane x_axis = at."""
    image = mesh.nodes.copy()
    image[:, axis] = 2 * at - image[:, axis]
    on_plane = np.isclose(mesh.nodes[:, axis], at)
    new = np.flatnonzero(~on_plane)
    index = np.arange(mesh.n_nodes)
    index[new] = mesh.n_nodes + np.arange(len(new))
    nodes = np.vstack([mesh.nodes, image[new]])
    tris = np.vstack([mesh.triangles, index[mesh.triangles][:, ::-1]])
    return TriMesh(nodes, tris)


@pytest.mark.parametrize("base", [
    generators.rectangular_plate(1.0, N=4, distortion=0.2, seed=2),
    generators.cylindrical_panel(2.0, 1.0, 50.0, N=4, distortion=0.2, seed=2),
], ids=["plate", "panel"])
def test_ecss_mirror_smoothing_makes_a_half_model_equal_the_full_model(section, base):
    axis = 0 if base.nodes[:, 2].max() == 0 else 1   # plate: mirror x = 0; panel: mirror at the crown y = 0
    full = mirrored(base, axis, 0.0)
    el = ELEMENTS["ecss-mitc3"]
    normal = np.eye(3)[axis]
    # the symmetry supports fix rotations on the plane, so its nodes keep six DOFs in either model
    on_plane = np.isclose(base.nodes[:, axis], 0.0)
    held = np.flatnonzero(on_plane)
    options = ElementOptions()
    K_half = ShellOperators.build(base, section, el, options, [(np.zeros(3), normal)], held).stiffness()
    K_plain = ShellOperators.build(base, section, el, options, (), held).stiffness()
    K_full = ShellOperators.build(full, section, el, options, (), held).stiffness()

    # A symmetric displacement of the full model and its restriction to the half.
    rng = np.random.default_rng(0)
    u_half = rng.standard_normal((base.n_nodes, 6))
    sym_dofs = [axis] + [3 + b for b in range(3) if b != axis]
    u_half[np.ix_(on_plane, sym_dofs)] = 0.0
    flip = np.ones(6)
    flip[sym_dofs] = -1.0   # mirror: the normal translation and the two in-plane rotations change sign
    u_full = np.vstack([u_half, (u_half * flip)[~on_plane]]).ravel()
    u_half = u_half.ravel()
    e_full = 0.5 * u_full @ (K_full @ u_full)
    e_half = 0.5 * u_half @ (K_half @ u_half)
    e_plain = 0.5 * u_half @ (K_plain @ u_half)
    assert abs(2 * e_half - e_full) <= 1e-10 * e_full
    assert abs(2 * e_plain - e_full) > 1e-4 * e_full


def test_consistent_and_lumped_mass_give_the_plate_inertia():
    a, b, t, rho = 2.0, 1.0, 0.1, 7.0
    from shellbody.material import Material, Section
    sec = Section(Material(1e6, 0.3, rho), t)
    mesh = generators.rectangular_plate(a, b, N=6, M=4, distortion=0.2, seed=1)
    m = rho * t * a * b
    centre = np.array([a / 2, b / 2, 0.0])
    # The thin-plate inertia about its centroid, rotary terms included: J_xx = m (b^2 + t^2)/12.
    J = np.diag([m * (b**2 + t**2) / 12, m * (a**2 + t**2) / 12, m * (a**2 + b**2) / 12])
    for lumped in (False, True):
        M = mass_matrix(mesh, sec, lumped=lumped)
        np.testing.assert_allclose(abs(M - M.T).max(), 0.0, atol=1e-14)
        for axis in range(3):
            omega = np.eye(3)[axis]
            r = np.zeros((mesh.n_nodes, 6))
            r[:, :3] = np.cross(omega, mesh.nodes - centre)
            r[:, 3:] = omega
            r = r.ravel()
            trans = np.zeros((mesh.n_nodes, 6))
            trans[:, axis] = 1.0
            trans = trans.ravel()
            assert np.isclose(trans @ M @ trans, m, rtol=1e-12)
            if not lumped:  # a lumped mass drops the second moment of each element's area
                assert np.isclose(r @ M @ r, J[axis, axis], rtol=1e-12)


@pytest.mark.skipif(__import__("importlib").util.find_spec("pypardiso") is None, reason="the 'fast' extra is not installed")
def test_pardiso_and_superlu_backends_agree(section, monkeypatch):
    from shellbody.assembly import ShellOperators
    mesh = generators.cylindrical_panel(1.0, 1.0, 60.0, N=8)
    K = ShellOperators.build(mesh, section, ELEMENTS["ecss-mitc3"]).stiffness()
    fixed = np.arange(6 * 9)  # clamp the first generator line
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    b = np.random.default_rng(0).standard_normal(len(free))
    x = {}
    for backend in ("superlu", "pardiso"):
        monkeypatch.setenv("SHELLBODY_SOLVER", backend)
        x[backend] = solve_symmetric(K[free][:, free], b, backend)
    np.testing.assert_allclose(x["pardiso"], x["superlu"], rtol=1e-8, atol=1e-12 * np.abs(x["superlu"]).max())
