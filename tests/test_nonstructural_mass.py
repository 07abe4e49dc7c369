"""Non-structural mass per area (nonstructural_mass: one, by region, or the file's Nastran PSHELL NSM
and Abaqus *Nonstructural Mass): mass without stiffness, in statics, modes and reduced bodies."""
import numpy as np
import pytest

from shellbody.analysis.discretize import body_operators
from shellbody.analysis.modes import solve_modes
from shellbody.errors import SceneError, ShellbodyWarning
from shellbody.reduction.reduced_body import reduce_shell
from shellbody.scene.loader import load_scene

from test_point_masses import RHO, T, scene, strip_bdf, strip_inp

AREA = 2.0 * 0.2


def body(tmp_path, key: str, name: str = "nsm.toml"):
    return scene(tmp_path, "", name, lambda text: text.replace("thickness = 0.01\n", "thickness = 0.01\n" + key)) \
        .bodies["strip"]


def translational_mass(b) -> float:
    ops = body_operators(b)
    x = np.zeros(ops.n_dof)
    x[0::6] = 1.0
    return float(x @ ops.mass_parts()[0] @ x)


def test_a_nonstructural_mass_adds_translational_mass_and_nothing_else(tmp_path):
    bare, with_nsm = body(tmp_path, "", "bare.toml"), body(tmp_path, "nonstructural_mass = 2.5\n")
    assert translational_mass(with_nsm) == pytest.approx((RHO * T + 2.5) * AREA, rel=1e-12)
    assert with_nsm.mass == pytest.approx((RHO * T + 2.5) * AREA, rel=1e-12)
    a, b = body_operators(bare), body_operators(with_nsm)
    assert abs(a.mass_parts()[1] - b.mass_parts()[1]).max() == 0.0   # no rotary inertia
    assert abs(a.stiffness() - b.stiffness()).max() == 0.0


def test_the_first_mode_falls_as_the_mass_per_area_grows(tmp_path):
    """Bending of a thin strip: f ~ 1 / sqrt(mass per area) (its rotary inertia, t^2/12 of it, is
    what keeps the ratio from being exact)."""
    first = lambda b: solve_modes(scene(tmp_path, "", "s.toml"), b, 3).frequencies[0]
    bare, heavy = first(body(tmp_path, "", "bare.toml")), first(body(tmp_path, "nonstructural_mass = 78.5\n"))
    assert heavy / bare == pytest.approx(np.sqrt(RHO * T / (RHO * T + 78.5)), rel=1e-5)


def test_a_nonstructural_mass_by_region(tmp_path):
    table = "\n[bodies.strip.nonstructural_mass]\ndefault = 0.0\nroot = 5.0\n"
    b = scene(tmp_path, "", edit=lambda text: text.replace("[bodies.strip.mesh]", table + "\n[bodies.strip.mesh]")) \
        .bodies["strip"]   # the strip's set 'root' is its first metre
    assert b.mass == pytest.approx(RHO * T * AREA + 5.0 * AREA / 2, rel=1e-12)


def test_the_files_nonstructural_mass_is_the_scenes(tmp_path):
    """Nastran PSHELL NSM, Abaqus *Nonstructural Mass per unit area and as a total over its set: the
    scene's 2.5 per area to the bit (the total to round-off)."""
    scene_mass = translational_mass(body(tmp_path, "nonstructural_mass = 2.5\n"))
    path, _ = strip_bdf(tmp_path, "", masses='nonstructural_mass = "mesh"\n')
    (tmp_path / "strip.bdf").write_text((tmp_path / "strip.bdf").read_text().replace("PSHELL,1,1,.01,1",
                                                                                       "PSHELL,1,1,.01,1,,,,2.5"))
    assert translational_mass(load_scene(path).bodies["strip"]) == scene_mass
    for units, value in (("MASS PER UNIT AREA", 2.5), ("TOTAL MASS", 2.5 * AREA)):
        inp, _ = strip_inp(tmp_path, f"*Elset, elset=ALL, generate\n1, 80, 1\n*Nonstructural Mass, elset=ALL, "
                                     f"units={units}\n{value}\n", 'nonstructural_mass = "mesh"\n')
        assert translational_mass(load_scene(inp).bodies["strip"]) == pytest.approx(scene_mass, rel=1e-14)


def test_a_files_nonstructural_mass_left_out_is_warned_of(tmp_path):
    path, _ = strip_bdf(tmp_path, "", masses="")
    (tmp_path / "strip.bdf").write_text((tmp_path / "strip.bdf").read_text().replace("PSHELL,1,1,.01,1",
                                                                                       "PSHELL,1,1,.01,1,,,,2.5"))
    with pytest.warns(ShellbodyWarning, match=r"mesh 'strip.bdf' gives a non-structural mass per area to element sets "
                                              r"\['property_1'\] that 'bodies.strip.nonstructural_mass' leaves out"):
        assert load_scene(path).bodies["strip"].section.nonstructural == 0.0


def test_a_reduced_body_carries_its_nonstructural_mass(tmp_path):
    bare, with_nsm = body(tmp_path, "", "bare.toml"), body(tmp_path, "nonstructural_mass = 2.5\n")
    red = reduce_shell(with_nsm.mesh, with_nsm.section, "ecss-mitc3", 3, use_cache=False)
    plain = reduce_shell(bare.mesh, bare.section, "ecss-mitc3", 3, use_cache=False)
    assert red.invariants.mass == pytest.approx(with_nsm.mass, rel=1e-12) and red.key != plain.key
    red.save(tmp_path / "red.npz")
    from shellbody.reduction.reduced_body import ReducedBody

    assert ReducedBody.load(tmp_path / "red.npz").section.nonstructural == 2.5


@pytest.mark.parametrize("key,match", [
    ("nonstructural_mass = -1.0\n", r"'bodies.strip.nonstructural_mass' must be >= 0"),
    ('nonstructural_mass = "mesh"\n', r"'bodies.strip.nonstructural_mass' is \"mesh\", but mesh 'rectangular_plate' "
                                      r"gives none"),
])
def test_bad_nonstructural_masses_are_refused_naming_the_key(tmp_path, key, match):
    with pytest.raises(SceneError, match=match):
        body(tmp_path, key)


def test_abaqus_nonstructural_mass_in_other_units_is_refused(tmp_path):
    inp, _ = strip_inp(tmp_path, "*Elset, elset=ALL, generate\n1, 80, 1\n*Nonstructural Mass, elset=ALL, "
                                 "units=MASS PER UNIT VOLUME\n2.5\n", "")
    with pytest.raises(SceneError, match=r"gives a non-structural mass in units 'mass per unit volume'"):
        load_scene(inp)
