"""The reduced flexible body: inertia, modal bases without rigid motion, invariants, cache."""
import numpy as np
import pytest

from shellbody.analysis.probes import evaluate_probe
from shellbody.analysis.stress import recover_stress
from shellbody.assembly import ShellOperators
from shellbody.eigen import lowest_modes
from shellbody.elements import ELEMENTS
from shellbody.analysis.build import reduce_scene_body
from shellbody.material import Material, Section
from shellbody.mesh.generators import cylinder_sector
from shellbody.reduction.interfaces import Interface
from shellbody.analysis.modal_probes import MODAL_PROBE_KINDS, modal_probe
from shellbody.reduction.reduced_body import reduce_shell
from shellbody.rigid_motion import rigid_body_modes, rigid_link, skew
from shellbody.scene.loader import load_scene, shipped_scene

R, W, T, RHO = 0.5, 0.2, 0.01, 7850.0
SECTION = Section(Material(2.1e11, 0.3, RHO), T)


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))


def quarter_cylinder(n_arc=39, n_width=10):
    return cylinder_sector(R, W, 90.0, N=n_arc, M=n_width)


def polygonal_shell_inertia(n_arc):
    """Closed form for the faceted quarter cylinder: n_arc flat strips, each a plate c x W x t."""
    dth = 0.5 * np.pi / n_arc
    chord = 2 * R * np.sin(dth / 2)
    mass, first, J_own, centres = 0.0, np.zeros(3), np.zeros((3, 3)), []
    for i in range(n_arc):
        th = (i + 0.5) * dth
        m = RHO * T * chord * W
        centre = np.array([R * np.cos(dth / 2) * np.cos(th), R * np.cos(dth / 2) * np.sin(th), W / 2])
        Q = np.column_stack([[-np.sin(th), np.cos(th), 0], [0, 0, 1], [np.cos(th), np.sin(th), 0]])
        J_local = m / 12 * np.diag([W**2 + T**2, chord**2 + T**2, chord**2 + W**2])
        J_own += Q @ J_local @ Q.T
        mass += m
        first += m * centre
        centres.append((m, centre))
    com = first / mass
    J = J_own + sum(m * (np.dot(d, d) * np.eye(3) - np.outer(d, d)) for m, d in ((m, c - com) for m, c in centres))
    return mass, com, J


def test_inertia_of_the_quarter_cylinder_matches_the_closed_form():
    mesh = quarter_cylinder()
    assert (mesh.n_elements, mesh.n_nodes) == (780, 440)
    body = reduce_shell(mesh, SECTION, "ecss-mitc3", n_modes=0)
    mass, com, J = polygonal_shell_inertia(39)
    inv = body.invariants
    assert inv.mass == pytest.approx(mass, rel=1e-12)
    np.testing.assert_allclose(body.origin, com, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(inv.J0, J, rtol=1e-8, atol=1e-10 * np.abs(J).max())
    np.testing.assert_allclose(inv.S0, 0.0, atol=1e-12 * mass * R)
    # the rotary (bending) part is the t^2 share: m t^2/12 on axes in the shell's tangent plane
    assert 0 < np.trace(inv.J0_bending) < 1e-3 * np.trace(inv.J0_membrane)
    np.testing.assert_allclose(inv.J0_membrane + inv.J0_bending, inv.J0, rtol=1e-14, atol=1e-14 * np.abs(inv.J0).max())


@pytest.mark.parametrize("basis,n_modes,expected", [("free", 6, 6), ("craig-bampton", 4, 10)])
def test_modal_basis_has_no_rigid_motion(basis, n_modes, expected):
    mesh = quarter_cylinder(16, 4)
    ends = [Interface("hinge", mesh.node_sets["u0"], np.array([R, 0.0, W / 2]), "rigid"),
            Interface("tip", mesh.node_sets["u1"], np.array([0.0, R, W / 2]), "rigid")]
    body = reduce_shell(mesh, SECTION, "mitc3", n_modes, basis, ends)
    phi = body.phi
    assert phi.shape[1] == expected
    ops = body.operators()   # the body's own model: six DOFs at the interface nodes, five elsewhere
    M, K = ops.mass_matrix(), ops.stiffness()
    rigid = rigid_link(mesh.nodes, body.origin)
    assert np.abs(rigid.T @ (M @ phi)).max() < 1e-10 * np.sqrt(body.invariants.mass)
    assert np.linalg.matrix_rank(np.hstack([rigid, phi]), tol=1e-8) == 6 + expected
    np.testing.assert_allclose(phi.T @ (M @ phi), np.eye(expected), atol=1e-9)
    if basis == "free":  # an RBE2 tie stiffens the edges, so compare K in the tied model through phi
        np.testing.assert_allclose(phi.T @ (K @ phi), np.diag(body.omega2), atol=1e-7 * body.omega2.max())
    assert np.all(body.omega2 > 0)
    assert set(body.interfaces) == {"hinge", "tip"}
    # the rigid interface moves with its edge nodes
    tip = body.interfaces["tip"]
    node = mesh.node_sets["u1"][0]
    arm = mesh.nodes[node] - body.origin - tip.position
    np.testing.assert_allclose(phi[6 * node:6 * node + 3], tip.modal[:3] - skew(arm) @ tip.modal[3:], atol=1e-10)


@pytest.mark.parametrize("basis,n_modes,expected", [("free", 6, 6), ("craig-bampton", 4, 10)])
def test_a_frame_attached_to_an_interface_moves_with_it(basis, n_modes, expected):
    mesh = quarter_cylinder(16, 4)
    ends = [Interface("hinge", mesh.node_sets["u0"], np.array([R, 0.0, W / 2]), "rigid"),
            Interface("tip", mesh.node_sets["u1"], np.array([0.0, R, W / 2]), "rigid")]
    attached = reduce_shell(mesh, SECTION, "mitc3", n_modes, basis, ends, frame="hinge")
    assert attached.phi.shape[1] == expected and attached.frame == "hinge"
    np.testing.assert_array_equal(attached.interfaces["hinge"].modal, 0.0)
    assert np.abs(attached.phi[6 * mesh.node_sets["u0"]]).max() == 0.0
    ops = attached.operators()
    M = ops.mass_matrix()
    np.testing.assert_allclose(attached.phi.T @ (M @ attached.phi), np.eye(expected), atol=1e-9)
    rigid = rigid_link(mesh.nodes, attached.origin)
    if basis == "free":   # the cantilever's modes: the lowest clamped at the hinge
        K = ops.stiffness()
        held = np.setdiff1d(np.arange(6 * mesh.n_nodes), (6 * mesh.node_sets["u0"][:, None] + np.arange(6)).ravel())
        w2, _ = lowest_modes(K[held][:, held], M[held][:, held], n_modes, "clamped modes")
        assert attached.omega2[0] == pytest.approx(w2[0], rel=0.05)   # the RBE2 tie stiffens the edge a little
    else:   # the same space as the mean-axis Craig-Bampton basis, once the rigid motions join either
        mean = reduce_shell(mesh, SECTION, "mitc3", n_modes, basis, ends)
        both = np.hstack([rigid, mean.phi, attached.phi])
        assert np.linalg.matrix_rank(both, tol=1e-8 * np.abs(both).max()) == 6 + expected


def test_free_basis_frequencies_are_the_free_free_elastic_frequencies():
    from shellbody.analysis.modes import solve_modes
    from shellbody.scene.loader import load_scene, shipped_scene

    sc = load_scene(shipped_scene("fv12_free_plate"), mesh_density=8)
    plate = sc.bodies["plate"]
    modes = solve_modes(sc, plate, 12)
    body = reduce_shell(plate.mesh, plate.section, "ecss-mitc3", 6)
    np.testing.assert_allclose(body.frequencies_hz, modes.frequencies[6:], rtol=1e-8)


def test_invariants_reproduce_the_kinetic_energy_of_the_deformed_shell():
    mesh = quarter_cylinder(8, 3)
    body = reduce_shell(mesh, SECTION, "ecss-mitc3", 5)
    inv, phi = body.invariants, body.phi
    M = body.operators().mass_matrix()
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, qd = 1e-3 * rng.standard_normal(5), rng.standard_normal(5)
        vb, om = rng.standard_normal(3), rng.standard_normal(3)
        x = mesh.nodes - body.origin + (phi @ q).reshape(-1, 6)[:, :3]
        V = rigid_link(x, np.zeros(3)) @ np.concatenate([vb, om]) + phi @ qd
        T_direct = 0.5 * V @ (M @ V)
        S, J, Ib = inv.S(q), inv.J(q), inv.Ib(q)
        T_inv = 0.5 * (inv.mass * vb @ vb + om @ J @ om + qd @ inv.Mqq @ qd) + vb @ S @ om + vb @ inv.Et @ qd \
            + om @ Ib @ qd
        assert T_inv == pytest.approx(T_direct, rel=1e-12)


def test_reduced_body_is_cached_on_disk(tmp_path):
    mesh = quarter_cylinder(8, 3)
    first = reduce_shell(mesh, SECTION, "mitc3", 3)
    files = list((tmp_path / "cache" / "reduced").glob("*.npz"))
    assert len(files) == 1 and first.key in files[0].name
    again = reduce_shell(mesh, SECTION, "mitc3", 3)
    assert again._operators is None  # loaded, not rebuilt
    np.testing.assert_array_equal(again.phi, first.phi)
    np.testing.assert_array_equal(again.invariants.J2, first.invariants.J2)
    other = reduce_shell(mesh, SECTION, "mitc3", 4)
    assert other.key != first.key


def test_modal_probes_equal_the_full_stress_recovery_of_phi_q():
    scene = load_scene(shipped_scene("single_pendulum"))
    red = reduce_scene_body(scene, "beam")
    rng = np.random.default_rng(3)
    q, f = rng.normal(size=red.n_modes) * 1e-4, rng.normal(size=6 * len(red.interfaces))
    u = red.nodal_displacement(q) + red.residual @ f   # with the static correction of the interface loads
    stress = recover_stress(red.operators(), u)
    probes = [p for p in scene.probes if p.kind in MODAL_PROBE_KINDS]
    assert {p.kind for p in probes} == set(MODAL_PROBE_KINDS)
    for p in probes:
        expected = evaluate_probe(p, u, 0.0, stress, red.mesh.triangles)
        assert modal_probe(p, red).value(q, f) == pytest.approx(expected, rel=1e-12), p.name


def test_deflating_the_rigid_modes_gives_the_same_modes_as_plain_lanczos():
    mesh = quarter_cylinder(12, 4)
    ops = ShellOperators.build(mesh, SECTION, ELEMENTS["ecss-mitc3"])
    K, M = ops.stiffness(), ops.mass_matrix()
    plain_vals, plain_vecs = lowest_modes(K, M, 12, "plain")
    vals, vecs = lowest_modes(K, M, 12, "deflated", null_space=rigid_body_modes(mesh.nodes))
    assert np.abs(vals[:6]).max() < 1e-8 * vals[6]
    np.testing.assert_allclose(vals[6:], plain_vals[6:], rtol=1e-9)
    overlap = np.abs(np.einsum("ij,ij->j", vecs[:, 6:], M @ plain_vecs[:, 6:]))   # M-orthonormal, distinct values
    np.testing.assert_allclose(overlap, 1.0, atol=1e-8)
    np.testing.assert_allclose(vecs.T @ (M @ vecs), np.eye(12), atol=1e-10)
    # vectors that K does not annihilate are not a null space: they are ignored
    not_null = np.random.default_rng(0).normal(size=(K.shape[0], 6))
    np.testing.assert_allclose(lowest_modes(K, M, 12, "ignored", null_space=not_null)[0][6:], plain_vals[6:],
                               rtol=1e-9)


def test_one_factorisation_of_the_held_interior_gives_modes_constraint_modes_and_static_responses():
    """HeldInterior (Craig-Bampton's one factorisation) against separate solves: the fixed-interface
    modes against shifted Lanczos on K_ii, and the condensed static response with part of the held
    DOFs clamped against a direct solve with exactly those clamped."""
    from shellbody.reduction.held_interior import HeldInterior
    from scipy.sparse.linalg import spsolve

    mesh = quarter_cylinder(8, 4)
    ops = ShellOperators.build(mesh, SECTION, ELEMENTS["ecss-mitc3"])
    K, M = ops.stiffness().tocsr(), ops.mass_matrix().tocsr()
    edge = np.flatnonzero(np.isclose(mesh.nodes[:, 1], 0.0))
    held_dofs = (6 * edge[:, None] + np.arange(6)).ravel()
    held = HeldInterior(K, held_dofs, "test")
    vals, _ = held.fixed_modes(M, 4, "test")
    interior = held.interior
    direct, _ = lowest_modes(K[interior][:, interior], M[interior][:, interior], 4, "test")
    np.testing.assert_allclose(vals, direct, rtol=1e-10)
    loads = np.random.default_rng(1).standard_normal((K.shape[0], 3))
    clamped = np.arange(6)   # the first held node: the rest of the edge is free
    u = held.static_response(loads, clamped)
    free = np.setdiff1d(np.arange(K.shape[0]), held_dofs[clamped])
    direct = np.zeros_like(u)
    direct[free] = spsolve(K[free][:, free].tocsc(), loads[free])
    np.testing.assert_allclose(u, direct, rtol=1e-9, atol=1e-9 * np.abs(u).max())
    assert np.all(u[held_dofs[clamped]] == 0)


def test_inaccurate_held_interior_modes_are_solved_again_in_ks_inner_product(monkeypatch):
    """Where shift-invert Lanczos in M's inner product returns inaccurate pairs (it did for 200
    fixed-interface modes of the double pendulum's shell: 2508 interior DOFs, M_ii singular where
    rotations about the normal carry no inertia; relative residual 1), the interior's modes come from
    M x = (1/omega^2) K x in K's inner product.  Here that first pass is made to fail: the modes are
    still the dense solution's."""
    import scipy.linalg as la
    import scipy.sparse.linalg as sla
    from shellbody.reduction.held_interior import HeldInterior

    mesh = quarter_cylinder(8, 4)
    ops = ShellOperators.build(mesh, SECTION, ELEMENTS["ecss-mitc3"])
    K, M = ops.stiffness().tocsr(), ops.mass_matrix().tocsr()
    edge = np.flatnonzero(np.isclose(mesh.nodes[:, 1], 0.0))
    held = HeldInterior(K, (6 * edge[:, None] + np.arange(6)).ravel(), "test")
    eigsh = sla.eigsh

    def broken_first_pass(*args, **kwargs):
        vals, vecs = eigsh(*args, **kwargs)
        return (vals * 1.5, vecs) if kwargs.get("which") == "LM" else (vals, vecs)

    monkeypatch.setattr(sla, "eigsh", broken_first_pass)
    vals, vecs = held.fixed_modes(M, 12, "test")
    Ki, Mi = (A[held.interior][:, held.interior].toarray() for A in (K, M))
    mu = la.eigh(Mi, Ki, eigvals_only=True)   # M_ii is singular, K_ii definite: the largest 1/omega^2
    reference = 1.0 / mu[::-1][:12]
    np.testing.assert_allclose(vals, reference, rtol=1e-9)
    np.testing.assert_allclose(vecs.T @ (Mi @ vecs), np.eye(12), atol=1e-9)
