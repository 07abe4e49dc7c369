"""A shell of several materials: [bodies.NAME.material] with a default and a material per element set
or node selection, and material = "mesh" over a file's sections of two materials, for every element,
in statics, stresses, mass, rigid motions, geometric stiffness and reduced bodies."""
import numpy as np
import pytest
import scipy.sparse.linalg as spla

from shellbody.analysis.discretize import body_operators
from shellbody.analysis.static import solve_static
from shellbody.analysis.stress import corner_strains, surface_stresses
from shellbody.assembly import ShellOperators
from shellbody.elements import ELEMENTS
from shellbody.errors import SceneError
from shellbody.geometric_stiffness import membrane_resultants
from shellbody.material import Material, MaterialMap, Section
from shellbody.mesh.generators import rectangular_plate
from shellbody.reduction.reduced_body import ReducedBody, input_key, reduce_shell
from shellbody.scene.loader import load_scene, shipped_scene

from conftest import check_mass_and_rigid_modes

STEEL, ALU = Material(2.0e11, 0.3, 7850.0, "steel"), Material(7.0e10, 0.33, 2700.0, "aluminium")
TWO = shipped_scene("two_material_strip").read_text()
REGIONS = '[bodies.strip.material]\ndefault = "aluminium"\nroot = "steel"'


def scene(tmp_path, element="ecss-mitc3", material=REGIONS):
    path = tmp_path / f"{element}.toml"
    path.write_text(TWO.replace('element = "ecss-mitc3"', f'element = "{element}"').replace(REGIONS, material))
    return load_scene(path)


def half_and_half(mesh, axis: int) -> MaterialMap:
    """Steel below the middle of ``axis``, aluminium above."""
    centres = mesh.nodes[mesh.triangles].mean(axis=1)[:, axis]
    return MaterialMap((STEEL, ALU), (centres > 0.5 * np.ptp(mesh.nodes[:, axis])).astype(int))


@pytest.mark.parametrize("element", ELEMENTS)
def test_two_copies_of_one_material_give_its_stiffness_and_mass(element):
    """Two materials of one E, nu and rho under two names: the per-point section roots of a shell of
    several materials must give what the one material's does."""
    mesh = rectangular_plate(1.0, 1.0, 6, 6)
    mesh.nodes[:, 2] = 0.2 * mesh.nodes[:, 0] ** 2 + 0.1 * mesh.nodes[:, 0] * mesh.nodes[:, 1]   # curved
    thickness = np.where(mesh.nodes[mesh.triangles].mean(axis=1)[:, 0] > 0.5, 0.02, 0.01)
    copy = Material(STEEL.E, STEEL.nu, STEEL.rho, "steel again")
    mixed = MaterialMap((STEEL, copy), np.arange(mesh.n_elements) % 2)
    one, two = (ShellOperators.build(mesh, Section(m, thickness), ELEMENTS[element]) for m in (STEEL, mixed))
    for a, b in ((one.stiffness(), two.stiffness()), (one.mass_matrix(), two.mass_matrix())):
        assert abs(a - b).max() <= 1e-12 * abs(a).max()


@pytest.mark.parametrize("element", ELEMENTS)
def test_a_strip_of_two_materials_side_by_side_stretches_each_at_its_own_poisson_ratio(element):
    """Membrane patch test: steel (nu = 0.3) and aluminium (nu = 0.33) side by side along a strip
    stretched by u_x = delta at x = L, its ends free to contract.  Exact: eps_x = delta / L in both,
    eps_y = -nu_i eps_x in each, sigma_x = E_i eps_x, sigma_y = 0, and the end force
    eps_x t (E_1 b_1 + E_2 b_2)."""
    L, b, t, delta = 2.0, 0.4, 0.01, 1e-4
    mesh = rectangular_plate(L, b, 10, 4)
    section = Section(half_and_half(mesh, 1), t)
    ops = ShellOperators.build(mesh, section, ELEMENTS[element])
    x, y = mesh.nodes[:, 0], mesh.nodes[:, 1]
    u = np.zeros(ops.n_dof)
    fixed = np.zeros(ops.n_dof, bool)
    fixed[0::6] = np.isclose(x, 0) | np.isclose(x, L)
    u[0::6] = np.where(np.isclose(x, L), delta, 0.0)
    fixed[np.flatnonzero(np.isclose(x, 0) & np.isclose(y, 0))[0] * 6 + 1] = True
    for k in range(2, 6):   # a flat strip stretched in its plane: no bending, no normal rotation
        fixed[k::6] = True
    K = ops.stiffness().tocsr()
    free = ~fixed
    u[free] = spla.spsolve(K[free][:, free].tocsc(), -K[free][:, fixed] @ u[fixed])
    eps = delta / L
    below = np.minimum(y, b / 2)
    exact_v = -eps * (STEEL.nu * below + ALU.nu * (y - below))
    assert np.abs(u[1::6] - exact_v).max() < 1e-9 * delta
    sx, sy, txy = np.moveaxis(surface_stresses(ops, u, *corner_strains(ops, u))["middle"][..., :3], -1, 0)
    E = section.material.E   # uniaxial in each material, in any element frame: trace E_i eps, determinant 0
    assert np.abs(sx + sy - (E * eps)[:, None]).max() < 1e-8 * ALU.E * eps
    assert np.abs(sx * sy - txy**2).max() < 1e-8 * (ALU.E * eps) ** 2
    reaction = (K @ u)[0::6][np.isclose(x, 0)].sum()
    assert reaction == pytest.approx(-eps * t * b / 2 * (STEEL.E + ALU.E), rel=1e-10)
    N = membrane_resultants(ops, u)
    assert np.abs(np.trace(N, axis1=1, axis2=2) - E * eps * t).max() < 1e-8 * ALU.E * eps * t
    assert np.abs(np.linalg.det(N)).max() < 1e-8 * (ALU.E * eps * t) ** 2


@pytest.mark.parametrize("element", ELEMENTS)
def test_a_cantilever_of_two_materials_deflects_as_the_stepped_beam(tmp_path, element):
    """Steel over the first metre, aluminium over the second (nu = 0): P/3 (7/(E_1 I) + 1/(E_2 I)),
    shear deformation 2.3e-5 of it.  Smoothing across the change of material, where the strains
    jump, had ECSS-MITC3 0.54% low at this mesh (N = 20) and NS-FEM 1.2% (docs/elements.md)."""
    tip = solve_static(scene(tmp_path, element)).probes["tip"]
    I = 0.2 * 0.01**3 / 12
    ratio = tip / (30.0 / 3 * (7 / (2.0e11 * I) + 1 / (7.0e10 * I)))
    assert ratio == pytest.approx(1.0, abs=2.5e-3)
    if element.startswith("ecss"):
        assert ratio == pytest.approx(1.0, abs=2e-4)


def test_one_material_given_as_a_table_gives_the_numbers_of_the_plain_key(tmp_path):
    plain = scene(tmp_path, material='material = "steel"')
    table = scene(tmp_path, material=REGIONS.replace('"aluminium"', '"steel"'))
    assert isinstance(table.bodies["strip"].section.material, Material)
    assert solve_static(table).probes["tip"] == solve_static(plain).probes["tip"]


def test_mass_and_rigid_motions_of_a_shell_of_two_materials(tmp_path):
    for element in ELEMENTS:
        body = scene(tmp_path, element).bodies["strip"]
        assert isinstance(body.section.material, MaterialMap)
        check_mass_and_rigid_modes(body_operators(body), (7850.0 + 2700.0) * 0.2 * 0.01, element)


def test_a_reduced_body_of_two_materials_comes_back_from_the_cache(tmp_path):
    body = scene(tmp_path).bodies["strip"]
    red = reduce_shell(body.mesh, body.section, "ecss-mitc3", 4, use_cache=False)
    red.save(tmp_path / "red.npz")
    back = ReducedBody.load(tmp_path / "red.npz")
    assert np.array_equal(back.section.material.E, body.section.material.E)
    assert np.array_equal(back.section.material.rho, body.section.material.rho)
    assert np.array_equal(back.omega2, red.omega2) and red.omega2.min() > 0
    steel = scene(tmp_path, material='material = "steel"').bodies["strip"]
    uniform = reduce_shell(steel.mesh, steel.section, "ecss-mitc3", 4, use_cache=False)
    assert red.invariants.mass < uniform.invariants.mass
    swapped = Section(MaterialMap(body.section.material.materials, 1 - body.section.material.of_element), 0.01)
    keys = {input_key(body.mesh, s, "ecss-mitc3", 4, "free", [], body.options)
            for s in (body.section, steel.section, swapped)}
    assert len(keys) == 3


@pytest.mark.parametrize("table,match", [
    ('default = "steel"\nflange = "aluminium"', r"'bodies.strip.material.flange' names no element set of mesh"),
    ('default = "steel"\nroot = "titanium"', r"'bodies.strip.material.root' names an undefined material 'titanium'"),
    ('root = "steel"', r"missing key 'bodies.strip.material.default'"),
    ('default = "steel"\nroot = 2.0', r"'bodies.strip.material.root' must be str"),
])
def test_bad_material_tables_are_refused_naming_the_key(tmp_path, table, match):
    with pytest.raises(SceneError, match=match):
        scene(tmp_path, material="[bodies.strip.material]\n" + table)


def test_overlapping_regions_of_two_materials_are_refused_naming_the_element(tmp_path):
    path = tmp_path / "overlap.toml"
    path.write_text(TWO.replace(REGIONS, REGIONS + '\nall_of_it = "aluminium"').replace(
        'root = { box', 'all_of_it = { all = true }\nroot = { box'))
    with pytest.raises(SceneError, match=r"'bodies.strip.material.all_of_it' gives element \d+ \(0-based\) "
                                         r"material 'aluminium', and 'root' gives it material 'steel'"):
        load_scene(path)


def test_the_vtu_files_carry_each_elements_material(capsys, tmp_path, monkeypatch):
    import meshio

    from conftest import run_cli

    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))
    code, out, err = run_cli(capsys, "static", "two_material_strip", "--out", str(tmp_path / "out"))
    assert code == 0, err
    cells = meshio.read(tmp_path / "out" / "strip_static.vtu").cell_data
    assert np.sum(cells["youngs_modulus"][0] == 2.0e11) == 40 and np.sum(cells["youngs_modulus"][0] == 7.0e10) == 40
    assert sorted(np.unique(cells["material"][0])) == [0, 1] and np.all(cells["thickness"][0] == 0.01)
