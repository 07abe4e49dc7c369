"""Nodal directors: five DOFs at smooth nodes, so the curved-shell results do not hang on the drilling penalty."""
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sl

from shellbody.analysis.static import solve_static
from shellbody.assembly import ShellOperators
from shellbody.elements import ELEMENTS, get_element
from shellbody.elements.options import ElementOptions
from shellbody.linalg import solve_symmetric
from shellbody.material import Material, Section
from shellbody.mesh import generators
from shellbody.rigid_motion import rigid_body_modes
from shellbody.scene.loader import load_scene, shipped_scene

DRILLING = (1e-4, 1e-2, 1.0)   # eps_d of the Hughes-Brezzi penalty, over four decades


def scene_probe(scene: str, probe: str, N: int, **options) -> float:
    sc = load_scene(shipped_scene(scene), mesh_density=N)
    body = next(iter(sc.bodies.values()))
    body.options = replace(body.options, **options)
    return solve_static(sc).probes[probe]


def twisted_tip(N: int, direction: int, **options) -> float:
    """MacNeal-Harder twisted beam (L = 12, b = 1.1, t = 0.32, E = 29e6, nu = 0.22, 90 deg of twist):
    tip displacement under a unit tip load along global y (1) or z (2), clamped root."""
    mesh = generators.twisted_strip(N=N)
    section = Section(Material(29e6, 0.22), 0.32)
    ops = ShellOperators.build(mesh, section, get_element("ecss-mitc3"), ElementOptions(**options),
                               held_nodes=mesh.node_sets["u0"])
    K = ops.stiffness().tocsr()
    root, tip = mesh.node_sets["u0"], mesh.node_sets["u1"]
    free = np.setdiff1d(np.arange(K.shape[0]), (6 * root[:, None] + np.arange(6)).ravel())
    f = np.zeros(K.shape[0])
    f[6 * tip + direction] = 1.0 / len(tip)
    u = np.zeros(K.shape[0])
    u[free] = solve_symmetric(K[free][:, free], f[free], "twisted beam")
    return float(u.reshape(-1, 6)[tip, direction].mean())


CASES = {
    "scordelis_lo": lambda N, **o: scene_probe("scordelis_lo", "deflection", N, **o),
    "pinched_cylinder": lambda N, **o: scene_probe("pinched_cylinder", "radial_displacement", N, **o),
    "free_cylinder": lambda N, **o: scene_probe("cylinder_free", "energy", N, **o),
    "twisted_strip_y": lambda N, **o: twisted_tip(N, 1, **o),
    "twisted_strip_z": lambda N, **o: twisted_tip(N, 2, **o),
}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("N", [16, 32])
def test_curved_results_do_not_depend_on_the_drilling_penalty(case, N):
    values = np.array([CASES[case](N, drilling=eps) for eps in DRILLING])
    spread = np.ptp(values) / abs(values[1])
    print(f"\n{case} N={N}: eps_d {DRILLING} -> {values}, spread {100 * spread:.3f}%")
    assert spread <= 3e-3


def test_with_a_penalty_at_every_node_the_twisted_strip_depends_on_it():
    # the defect the directors remove: with six DOFs everywhere the warped strip moves by 42% over the
    # range (1.422, 1.060 and 0.977 x 1.754e-3 at eps_d = 1e-4, 1e-2, 1)
    six = [twisted_tip(32, 1, drilling=eps, nodal_director=False) for eps in DRILLING]
    assert np.ptp(six) / six[1] > 0.2


def test_folds_keep_six_dofs_and_the_box_beam_has_exactly_six_rigid_modes():
    mesh = generators.box_beam(0.2, 0.1, 1.0, N=8, M=2)
    section = Section(Material(2.1e11, 0.3, 7850.0), 0.004)
    for name in sorted(ELEMENTS):
        ops = ShellOperators.build(mesh, section, ELEMENTS[name])
        corner = np.isclose(np.abs(mesh.nodes[:, 1]), 0.1) & np.isclose(np.abs(mesh.nodes[:, 2]), 0.05)
        np.testing.assert_array_equal(ops.director.director, ~corner)   # the four fold lines keep six DOFs
        K = ops.stiffness().toarray()
        lam = sl.eigvalsh(K) / np.abs(K).max()
        assert np.sum(np.abs(lam) < 1e-12) == 6 and lam[6] > 1e-10
        R = rigid_body_modes(mesh.nodes)
        assert np.abs(R.T @ K @ R).max() < 1e-12 * np.abs(K).max()


def test_the_normal_rotation_spring_carries_no_energy_in_a_solution():
    # n . theta at a director node settles on the facets' mean drilling rotation, so the spring that
    # holds it is unstretched and its stiffness changes nothing
    sc = load_scene(shipped_scene("scordelis_lo"), mesh_density=8)
    solution = solve_static(sc).bodies["roof"]
    ops, u = solution.operators, solution.displacement
    stretch = ops.director.drilling_rows(ops.mesh, ops.geometry) @ u
    rotations = np.abs(u.reshape(-1, 6)[:, 3:]).max()
    assert ops.director.director.sum() > 0.5 * ops.mesh.n_nodes
    assert np.abs(stretch).max() < 1e-9 * rotations


def test_rigid_motions_have_the_same_inertia_with_or_without_directors():
    mesh = generators.cylindrical_panel(1.0, 1.0, 70.0, N=6, distortion=0.2, seed=4)
    section = Section(Material(2.1e11, 0.3, 7850.0), 0.05)
    R = rigid_body_modes(mesh.nodes)
    inertia = {}
    for director in (True, False):
        ops = ShellOperators.build(mesh, section, ELEMENTS["ecss-mitc3"], ElementOptions(nodal_director=director))
        assert ops.director.director.any() == director
        inertia[director] = R.T @ ops.mass_matrix() @ R
    np.testing.assert_allclose(inertia[True], inertia[False], rtol=1e-12, atol=1e-12 * np.abs(inertia[False]).max())


def box_beam_operators(name: str = "ecss-mitc3") -> ShellOperators:
    mesh = generators.box_beam(0.2, 0.1, 1.0, N=8, M=2)   # smooth faces (directors) and four folds
    return ShellOperators.build(mesh, Section(Material(2.1e11, 0.3, 7850.0), 0.004), ELEMENTS[name])


def test_the_tangent_basis_leaves_out_exactly_the_director_nodes_normal_rotations():
    ops = box_beam_operators()
    d = ops.director
    B = d.tangent_basis().toarray()
    assert B.shape == (ops.n_dof, ops.n_dof - len(d.nodes))
    np.testing.assert_allclose(B.T @ B, np.eye(B.shape[1]), atol=1e-15)   # orthonormal columns
    rotations = B.reshape(ops.mesh.n_nodes, 6, -1)[:, 3:]
    assert np.abs(np.einsum("nd,ndk->nk", d.normals[d.nodes], rotations[d.nodes])).max() < 1e-15
    # the complement, spanned by B and the normal rotations, is every DOF
    normals = np.zeros((ops.n_dof, len(d.nodes)))
    normals[(6 * d.nodes[:, None] + 3 + np.arange(3)).ravel(), np.repeat(np.arange(len(d.nodes)), 3)] = \
        d.normals[d.nodes].ravel()
    assert np.linalg.matrix_rank(np.hstack([B, normals])) == ops.n_dof


def test_the_completed_basis_holds_the_spring_at_rest_and_keeps_the_rigid_motions():
    ops = box_beam_operators()
    d = ops.director
    B = d.tangent_basis()
    C = d.completed(ops.mesh, ops.geometry, B)
    R = d.drilling_rows(ops.mesh, ops.geometry)
    assert np.abs((R @ C).toarray()).max() < 1e-12 * np.abs(R.toarray()).max()
    Z = rigid_body_modes(ops.mesh.nodes)
    np.testing.assert_allclose(C @ (B.T @ Z), Z, atol=1e-13)


@pytest.mark.parametrize("name", ["ecss-mitc3", "mitc3", "mitc3+"])
def test_modes_in_five_dofs_equal_the_spring_formulations(name):
    # the spring on n . theta condenses exactly, so solving without it on the tangent basis changes
    # nothing: the full six-DOF eigenproblem with the spring gives the same pairs
    from shellbody.analysis.modes import shell_modes
    from shellbody.eigen import lowest_modes
    ops = box_beam_operators(name)
    K, M = ops.stiffness(), ops.mass_matrix()
    Z = rigid_body_modes(ops.mesh.nodes)
    full, full_shapes = lowest_modes(K, M, 14, "six DOFs", null_space=Z)
    five, shapes = shell_modes(ops, np.arange(ops.n_dof), 14, "five DOFs", Z)
    np.testing.assert_allclose(five[6:], full[6:], rtol=1e-9)
    # the completed shapes are eigenvectors of the six-DOF problem with the spring, M-orthonormal
    residual = np.linalg.norm(K @ shapes[:, 6:] - (M @ shapes[:, 6:]) * five[6:], axis=0)
    assert (residual < 1e-7 * np.linalg.norm(K @ shapes[:, 6:], axis=0)).all()
    np.testing.assert_allclose(shapes.T @ (M @ shapes), np.eye(14), atol=1e-9)
    elastic = np.abs(np.sum(full_shapes[:, 6:] * (M @ shapes[:, 6:]), axis=0))
    distinct = np.r_[True, np.diff(full[6:]) > 1e-6 * full[6:-1]] & np.r_[np.diff(full[6:]) > 1e-6 * full[7:], True]
    np.testing.assert_allclose(elastic[distinct], 1.0, atol=1e-8)   # the same shapes where not repeated


def test_a_free_bodys_support_holds_its_rigid_motions_well_conditioned():
    from shellbody.eigen import determinate_support
    from shellbody.reduction.interfaces import rigid_tie
    mesh = generators.cylindrical_panel(1.0, 1.0, 70.0, N=6)
    ops = ShellOperators.build(mesh, Section(Material(2.1e11, 0.3, 7850.0), 0.05), ELEMENTS["ecss-mitc3"])
    B, _ = rigid_tie(mesh.nodes, [], ops.director.tangent_basis())
    rigid = B.T @ rigid_body_modes(mesh.nodes)
    assert ops.director.director.all()
    # the first 6 DOFs, node 0's five and the next node's first, hold the rotation about node 0's
    # normal through that one translation only (condition 13.6 here, 2829 on the double pendulum's
    # shell); the pivoted choice measured 3.1 here and 1.95 there
    dofs = determinate_support(rigid)
    assert len(dofs) == 6 and np.linalg.cond(rigid[dofs]) < 5 < np.linalg.cond(rigid[:6])


def test_a_static_solve_in_five_dofs_equals_the_spring_formulations_with_prescribed_values():
    # Scordelis-Lo with its diaphragm's vertical translation prescribed (director nodes keep their
    # five DOFs there): the same u as K u = f with six DOFs and the spring, eliminated directly
    from shellbody.analysis.constraints import prescribed_dofs
    from shellbody.analysis.discretize import body_operators
    from shellbody.analysis.loads import load_vector
    from shellbody.analysis.static import solve_body
    sc = load_scene(shipped_scene("scordelis_lo"), mesh_density=8)
    sc.supports[0] = replace(sc.supports[0], values=[0.0, 1e-3])
    body = sc.bodies["roof"]
    solution = solve_body(sc, body)
    ops = body_operators(body, sc.supports)
    assert ops.director.director[sc.supports[0].nodes].sum() >= len(sc.supports[0].nodes) - 1   # all but a held corner
    K, f, fixed = ops.stiffness(), load_vector(body, sc.loads, None), prescribed_dofs(body, sc.supports)
    free = fixed.free(ops.n_dof)
    u = np.zeros(ops.n_dof)
    u[fixed.dofs] = fixed.values
    u[free] = solve_symmetric(K[free][:, free], f[free] - K[free][:, fixed.dofs] @ fixed.values, "six DOFs")
    np.testing.assert_allclose(solution.displacement, u, atol=1e-9 * np.abs(u).max())
    assert solution.strain_energy == pytest.approx(0.5 * u @ (K @ u), rel=1e-9)


@pytest.mark.parametrize("scene,thickness,prescribed", [("cylinder_free", 1e-4, False), ("scordelis_lo", None, True)])
def test_the_static_strain_energy_is_half_the_work_of_the_loads_and_reactions(scene, thickness, prescribed):
    """Clapeyron's energy (what the static solve reports) against |G u|^2 / 2 summed in extended
    precision, on the thin free cylinder (t/L = 1e-4, where u^T K u summed in double was 7e-7 off)
    and on the roof with its diaphragm moved sideways by a prescribed 1 mm, which the crown holds
    (reactions do work)."""
    sc = load_scene(shipped_scene(scene), mesh_density=16)
    body = next(iter(sc.bodies.values()))
    if thickness:
        body.section = Section(body.section.material, thickness)
    if prescribed:
        sc.supports[0] = replace(sc.supports[0], values=[1e-3, 0.0])   # the diaphragm: uy, uz
    solution = solve_static(sc).bodies[body.name]
    G = solution.operators.energy_operator(director_spring=False).astype(np.longdouble)
    strains = G @ solution.displacement.astype(np.longdouble)
    assert solution.strain_energy == pytest.approx(float(0.5 * strains @ strains), rel=1e-13)
