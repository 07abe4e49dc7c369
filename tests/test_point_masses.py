"""Point masses a shell carries ([bodies.NAME.masses.MASS]): their rigid-body inertia, gravity, modes
against a beam with a tip mass, reduced bodies, and the scenes that are refused."""
import numpy as np
import pytest
from scipy.optimize import brentq

from shellbody.analysis.discretize import body_operators
from shellbody.analysis.modes import solve_modes
from shellbody.analysis.static import solve_static
from shellbody.errors import SceneError
from shellbody.reduction.reduced_body import reduce_shell
from shellbody.rigid_motion import rigid_body_modes, skew
from shellbody.scene.loader import load_scene, shipped_scene

STRIP = shipped_scene("two_material_strip").read_text().replace(
    '[bodies.strip.material]\ndefault = "aluminium"\nroot = "steel"', 'material = "steel"')
L, B, T, RHO, E = 2.0, 0.2, 0.01, 7850.0, 2.0e11
TIP_MASS = '''
[bodies.strip.masses.motor]
set = "u1"
mass = 12.0
'''


def scene(tmp_path, extra: str = TIP_MASS, name: str = "strip.toml", edit=lambda text: text):
    path = tmp_path / name
    path.write_text(edit(STRIP.replace("[bodies.strip.mesh]", extra + "\n[bodies.strip.mesh]")))
    return load_scene(path)


OFFSET = '''
[bodies.strip.masses.box]
box = { min = [0.9, -1.0, -1.0], max = [1.3, 1.0, 1.0] }
mass = 5.0
point = [1.1, 0.05, 0.3]
inertia = [[0.4, 0.05, 0.0], [0.05, 0.3, 0.02], [0.0, 0.02, 0.2]]
'''


def test_a_point_mass_moves_rigidly_with_the_shell(tmp_path):
    """R^T M R, R the six rigid motions about the origin, is the shell's rigid-body mass plus the
    point mass's: m [[I, -skew(d)], [skew(d), J/m + |d|^2 I - d d^T]], d = p - o, to round-off."""
    with_mass, bare = scene(tmp_path, OFFSET).bodies["strip"], scene(tmp_path, "", "bare.toml").bodies["strip"]
    origin = np.zeros(3)
    R = rigid_body_modes(with_mass.mesh.nodes, origin)
    added = R.T @ body_operators(with_mass).mass_matrix() @ R - R.T @ body_operators(bare).mass_matrix() @ R
    m, d, J = 5.0, np.array([1.1, 0.05, 0.3]), np.array([[0.4, 0.05, 0.0], [0.05, 0.3, 0.02], [0.0, 0.02, 0.2]])
    exact = np.block([[m * np.eye(3), -m * skew(d)], [m * skew(d), J + m * (d @ d * np.eye(3) - np.outer(d, d))]])
    assert np.abs(added - exact).max() < 1e-12 * np.abs(exact).max()


def test_gravity_on_a_tip_mass_is_its_weight_spread_over_the_nodes_that_carry_it(tmp_path):
    """The mass at its nodes' centroid: its weight m g on the three tip nodes, a third each."""
    gravity = '[[loads]]\ntype = "gravity"\nvalue = [0.0, 0.0, -9.81]\n'
    weight = '[[loads]]\ntype = "point"\nset = "u1"\nforce = [0.0, 0.0, %r]\n' % (-12.0 * 9.81 / 3)
    drop = lambda text: text.replace('[[loads]]\ntype = "point"\nset = "u1"\nforce = [0.0, 0.0, 10.0]\n', "")
    carried = solve_static(scene(tmp_path, TIP_MASS + gravity, edit=drop)).probes["tip"]
    loaded = solve_static(scene(tmp_path, gravity + weight, "loaded.toml", drop)).probes["tip"]
    assert carried == pytest.approx(loaded, rel=1e-12)


def cantilever_with_tip_mass(ratio: float) -> float:
    """beta L of the first bending mode of a clamped Euler-Bernoulli beam with a tip mass of
    ``ratio`` times its own: 1 + cos cosh + ratio beta L (cos sinh - sin cosh) = 0."""
    f = lambda x: 1 + np.cos(x) * np.cosh(x) + ratio * x * (np.cos(x) * np.sinh(x) - np.sin(x) * np.cosh(x))
    return brentq(f, 0.1, 1.875105)


@pytest.mark.parametrize("tip", [6.0, 31.4, 120.0])
def test_the_first_mode_with_a_tip_mass_is_the_beams(tmp_path, tip):
    """The strip's first bending frequency with a tip mass of 0.2, 1 and 3.8 times its own (N = 40,
    nu = 0) against the Euler-Bernoulli beam's: measured 4e-5, 2e-5 and 1e-5 below it (the bare
    strip 6e-5 below); left out, the tip mass would give 1.33 to 4.1 times the frequency."""
    s = scene(tmp_path, TIP_MASS.replace("mass = 12.0", f"mass = {tip}"), edit=lambda t: t.replace("N = 20", "N = 40"))
    first = solve_modes(s, s.bodies["strip"], 6).frequencies[0]
    beam = cantilever_with_tip_mass(tip / (RHO * B * T * L)) ** 2 / (2 * np.pi * L**2) * np.sqrt(E * B * T**3 / 12
                                                                                                    / (RHO * B * T))
    assert first == pytest.approx(beam, rel=1e-4)


def test_a_reduced_body_carries_its_point_masses(tmp_path):
    body = scene(tmp_path, OFFSET).bodies["strip"]
    red = reduce_shell(body.mesh, body.section, "ecss-mitc3", 4, masses=body.masses, use_cache=False)
    bare = reduce_shell(body.mesh, body.section, "ecss-mitc3", 4, use_cache=False)
    assert red.invariants.mass == pytest.approx(bare.invariants.mass + 5.0, rel=1e-12)
    assert red.invariants.mass == pytest.approx(body.mass, rel=1e-12)
    centre = (bare.invariants.mass * bare.origin + 5.0 * np.array([1.1, 0.05, 0.3])) / red.invariants.mass
    assert np.allclose(red.origin, centre, rtol=0, atol=1e-12)
    assert np.abs(red.invariants.S0).max() < 1e-10 * red.invariants.mass   # the origin is the centre of mass
    assert red.key != bare.key and red.omega2[0] < bare.omega2[0]


@pytest.mark.parametrize("extra,match", [
    ('[bodies.strip.masses.m]\nnear = [2.0, 0.0, 0.0]\nmass = 1.0\ninertia = [0.1, 0.1, 0.1]',
     r"the point mass \[bodies.strip.masses.m\] is carried by one node or by nodes on one line, which hold"),
    ('[bodies.strip.masses.m]\nnear = [2.0, 0.0, 0.0]\nmass = 1.0\npoint = [2.0, 0.0, 0.1]',
     r"is carried by one node or by nodes on one line, which hold a mass on them only"),
    ('[bodies.strip.masses.m]\nset = "u1"\nmass = 1.0\npoint = [2.0, 0.1, 0.1]',
     r"an offset point or an inertia needs three or more nodes not on one line"),
    ('[bodies.strip.masses.m]\nset = "u1"\nmass = -1.0', r"'bodies.strip.masses.m.mass' must be > 0"),
    ('[bodies.strip.masses.m]\nset = "u1"\nmass = 1.0\ninertia = [1.0, -1.0, 1.0]',
     r"'bodies.strip.masses.m.inertia' must be three non-negative principal moments"),
    ('[bodies.strip.masses.m]\nbox = { min = [0.9, -1.0, -1.0], max = [1.3, 1.0, 1.0] }\nmass = 1.0\n'
     'point = [1000.0, 0.0, 0.0]', r"'bodies.strip.masses.m.point' is 999 from the mass's nearest node"),
    ('[bodies.strip.masses.m]\nmass = 1.0', r"selection 'bodies.strip.masses.m' needs exactly one of"),
])
def test_point_masses_their_nodes_cannot_carry_are_refused(tmp_path, extra, match):
    with pytest.raises(SceneError, match=match):
        scene(tmp_path, extra)


def test_the_shipped_tip_mass_strip_reports_its_mass_and_the_beams_frequency(capsys, tmp_path, monkeypatch):
    import json

    from conftest import run_cli

    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))
    code, out, err = run_cli(capsys, "modes", "tip_mass_strip", "--out", str(tmp_path / "out"), "--json")
    assert code == 0, err
    first = json.loads(out)["frequencies_hz"][0]
    beam = cantilever_with_tip_mass(31.4 / (RHO * B * T * L)) ** 2 / (2 * np.pi * L**2) * np.sqrt(E * T**2 / 12 / RHO)
    assert first == pytest.approx(beam, rel=1e-4)   # measured 2e-5 below it at the scene's N = 20
    code, out, err = run_cli(capsys, "modes", "tip_mass_strip", "--out", str(tmp_path / "out"))
    assert "carries 31.4 kg in 1 point mass" in out
