"""The shipped benchmark scenes against published values (MacNeal & Harder 1985, Ko, Lee, Lee &
Bathe 2017, Timoshenko's plate coefficients, NAFEMS FV12; docs/benchmarks.md).

ECSS-MITC3 is held to the tolerances below; the tighter goals of the element issue, and which of
them it misses, are in docs/elements.md. MITC3, DSG3 and NS-FEM are printed beside it (run
pytest -s to see them) and not forced to pass.
"""
import numpy as np
import pytest

from shellbody.analysis.modes import solve_modes
from shellbody.analysis.static import solve_static
from shellbody.material import Section
from shellbody.scene.loader import load_scene, shipped_scene

BASELINES = ("mitc3", "dsg3", "ns-fem")


def static_probe(scene: str, probe: str, element: str, N: int, thickness: float | None = None,
                 pattern: str | None = None):
    sc = load_scene(shipped_scene(scene), element=element, mesh_density=N,
                    mesh_options={"pattern": pattern} if pattern else None)
    body = next(iter(sc.bodies.values()))
    if thickness is not None:
        body.section = Section(body.section.material, thickness)
    return solve_static(sc).probes[probe], body.section


def report(label: str, values: dict) -> None:
    print(f"\n{label}: " + ", ".join(f"{k} {v:.4f}" for k, v in values.items()))


@pytest.mark.parametrize("N,tol", [(16, 0.03), (32, 0.015)])
def test_scordelis_lo_roof(N, tol):
    # MacNeal & Harder 1985: 0.3024 at the middle of the free edge.
    ratio = {el: -static_probe("scordelis_lo", "deflection", el, N)[0] / 0.3024 for el in ("ecss-mitc3",) + BASELINES}
    report(f"Scordelis-Lo N={N}, w / 0.3024", ratio)
    assert abs(ratio["ecss-mitc3"] - 1) <= tol


def test_pinched_cylinder():
    # Ko, Lee, Lee & Bathe 2017: 1.8248e-5 under the load.
    ratio = {el: -static_probe("pinched_cylinder", "radial_displacement", el, 32)[0] / 1.8248e-5
             for el in ("ecss-mitc3",) + BASELINES}
    report("Pinched cylinder N=32, w / 1.8248e-5", ratio)
    assert abs(ratio["ecss-mitc3"] - 1) <= 0.05


def test_the_point_load_sees_the_phase_of_the_alternating_diagonals_and_the_roof_does_not():
    """ECSS-MITC3's pinched cylinder at N = 32 is within the 2% asked of it only where the diagonals
    do not meet at the loaded corner; Scordelis-Lo, loaded all over, gives the same with both phases
    (docs/elements.md: no one pattern meets all three goals)."""
    pinched = {p: -static_probe("pinched_cylinder", "radial_displacement", "ecss-mitc3", 32, pattern=p)[0] / 1.8248e-5
               for p in ("alternate", "alternate-shifted")}
    roof = {p: -static_probe("scordelis_lo", "deflection", "ecss-mitc3", 16, pattern=p)[0] / 0.3024
            for p in ("alternate", "alternate-shifted")}
    report("ECSS-MITC3 pinched N=32 / roof N=16 by phase", {f"pinched {k}": v for k, v in pinched.items()}
           | {f"roof {k}": v for k, v in roof.items()})
    assert pinched["alternate"] < 0.98 <= pinched["alternate-shifted"] < 1.0
    assert roof["alternate-shifted"] == pytest.approx(roof["alternate"], rel=1e-3)


@pytest.mark.parametrize("scene,coefficient", [("plate_simply_supported", 4.062e-3), ("plate_clamped", 1.267e-3)])
def test_thin_plates_do_not_lock(scene, coefficient):
    # Kirchhoff centre deflection coefficient * q a^4 / D (Timoshenko), a = q = 1.  The plain element
    # (no shear stabilisation) on the alternating pattern: the deflection does not fall away as t/a
    # shrinks (no locking) and converges to Kirchhoff from below
    ratio = {}
    for N in (16, 32):
        for t in (1e-3, 1e-4):
            w, sec = static_probe(scene, "centre_deflection", "ecss-mitc3", N, thickness=t)
            ratio[N, t] = w * sec.flexural_rigidity / coefficient
    report(f"{scene} ECSS-MITC3, w / Kirchhoff", {f"N={N} t/a={t:g}": v for (N, t), v in ratio.items()})
    for N in (16, 32):
        assert abs(ratio[N, 1e-4] / ratio[N, 1e-3] - 1) <= 3e-3
    for t in (1e-3, 1e-4):
        assert ratio[16, t] < ratio[32, t] < 1.0
        assert ratio[32, t] >= 0.985


FV12 = np.array([1.622, 2.360, 2.922, 4.190, 4.190, 7.356, 7.356, 7.668])  # NAFEMS FV12, Hz


@pytest.mark.parametrize("N", [16, 32])
def test_fv12_free_plate_frequencies(N):
    ratios = {}
    for el in ("ecss-mitc3",) + BASELINES:
        sc = load_scene(shipped_scene("fv12_free_plate"), element=el, mesh_density=N)
        r = solve_modes(sc, sc.bodies["plate"], 14)
        assert r.rigid_modes == 6
        assert np.all(np.abs(r.eigenvalues[:6]) < 1e-6 * r.eigenvalues[6])
        ratios[el] = r.frequencies[6:] / FV12
    print(f"\nFV12 N={N}, f / f_ref:")
    for el, v in ratios.items():
        print(f"  {el:<11s}", np.array2string(v, precision=4))
    err = np.abs(ratios["ecss-mitc3"] - 1)
    if N == 16:
        assert err[:5].max() <= 0.01   # the first four distinct frequencies (4.190 is double)
    else:
        assert err.max() <= 0.01
