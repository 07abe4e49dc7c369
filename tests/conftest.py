import numpy as np
import pytest

from shellbody.material import Material, Section


OPEN_FMUS = []   # FMU instances (fmpy FMU2Slave) a test made; freed when it ends


@pytest.fixture(autouse=True)
def free_fmu_instances():
    """Terminate and free every registered FMU instance after each test, so that no test sees another's."""
    yield
    from fmpy.fmi1 import FMICallException

    while OPEN_FMUS:
        fmu = OPEN_FMUS.pop()
        try:
            fmu.terminate()
        except FMICallException:
            pass
        fmu.freeInstance()


@pytest.fixture
def section() -> Section:
    return Section(Material(E=1.0e6, nu=0.3, rho=1.0), thickness=0.05)


def check_mass_and_rigid_modes(ops, mass: float, label: str = "") -> None:
    """The shell's translational mass along x is ``mass`` (1e-12), and its stiffness holds the six
    rigid-body modes (1e-9 of its largest entry)."""
    from shellbody.rigid_motion import rigid_body_modes

    x = np.zeros(ops.n_dof)
    x[0::6] = 1.0
    assert x @ ops.mass_parts()[0] @ x == pytest.approx(mass, rel=1e-12), label
    K, R = ops.stiffness(), rigid_body_modes(ops.mesh.nodes)
    assert np.abs(K @ R).max() < 1e-9 * abs(K).max(), label


def distorted_patch_nodes(rng: np.random.Generator, n: int = 5) -> np.ndarray:
    """Interior nodes of an n x n unit-square grid moved at random by up to 0.3 cells."""
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    pts = np.column_stack([x.ravel(), y.ravel()])
    interior = (pts > 0).all(1) & (pts < 1).all(1)
    pts[interior] += rng.uniform(-0.3, 0.3, (interior.sum(), 2)) / (n - 1)
    return pts


def run_cli(capsys, *args):
    """Run the CLI in-process; returns (exit code, stdout, stderr)."""
    from shellbody.cli import main

    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def thin_roof(folder, scale: float):
    """The Scordelis-Lo roof made ``scale`` times thinner, the load scaled with the bending stiffness
    (scale^3), written into ``folder``: the scaled condition number is 5.4e9, 5.3e13, 4.8e14 and 5.8e15
    at 1e-3, 3e-6, 1e-6 and 3e-7 (with a drilling penalty at every node instead of nodal directors
    3.9e12, 3.9e14 and 4.0e15 at 1e-4, 1e-5 and 3e-6)."""
    from shellbody.scene.loader import shipped_scene

    text = shipped_scene("scordelis_lo").read_text()
    path = folder / f"thin_roof_{scale:g}.toml"
    path.write_text(text.replace("thickness = 0.25", f"thickness = {0.25 * scale:g}")
                    .replace("value = [0.0, 0.0, -90.0]", f"value = [0.0, 0.0, {-90.0 * scale ** 3:g}]"))
    return path
