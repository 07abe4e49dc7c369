"""Static and modal benchmarks of the shipped scenes, for all four elements, and the
sensitivity of the curved-shell results to the drilling penalty, the shear
stabilisation and the ECSS smoothing across symmetry planes.

Prints Markdown; `--out FILE` also writes it.  Usage:
    python benchmarks/static_benchmarks.py [--out docs/benchmarks_results.md]
"""
from __future__ import annotations

import argparse
import os

import numpy as np

from shellbody.analysis.modes import solve_modes
from shellbody.analysis.static import solve_static
from shellbody.material import Section
from shellbody.scene.loader import load_scene, shipped_scene

from report import publish

ELEMENTS = ("ecss-mitc3", "mitc3", "dsg3", "ns-fem")
FV12 = np.array([1.622, 2.360, 2.922, 4.190, 4.190, 7.356, 7.356, 7.668])


def probe(scene, name, element, N, thickness=None, drilling=None, alpha=None, mirror=True):
    sc = load_scene(shipped_scene(scene), element=element, mesh_density=N)
    body = next(iter(sc.bodies.values()))
    if thickness is not None:
        body.section = Section(body.section.material, thickness)
    if drilling is not None:
        body.drilling = drilling
    if alpha is not None:
        body.shear_stabilization = alpha
    if not mirror:
        body.symmetry_planes = []
    return solve_static(sc).probes[name], body


def table(title, header, rows):
    out = [f"### {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out + [""]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out")
    args = ap.parse_args()
    lines = [f"Machine: {os.cpu_count()} cores. Regenerate with `python benchmarks/static_benchmarks.py`. "
             "Defaults: drilling eps_d = 1e-2, shear stabilisation alpha = 0.1, ECSS smoothing with mirrored "
             "neighbours on symmetry planes.", ""]
    sl = [(el, [-probe("scordelis_lo", "deflection", el, N)[0] / 0.3024 for N in (4, 8, 16, 32)]) for el in ELEMENTS]
    lines += table("Scordelis-Lo roof, w / 0.3024", ["element", "N=4", "N=8", "N=16", "N=32"],
                   [[el] + [f"{v:.4f}" for v in vals] for el, vals in sl])
    pc = [(el, [-probe("pinched_cylinder", "radial_displacement", el, N)[0] / 1.8248e-5 for N in (8, 16, 32)])
          for el in ELEMENTS]
    lines += table("Pinched cylinder, w / 1.8248e-5", ["element", "N=8", "N=16", "N=32"],
                   [[el] + [f"{v:.4f}" for v in vals] for el, vals in pc])
    rows = []
    for scene, coef in (("plate_simply_supported", 4.062e-3), ("plate_clamped", 1.267e-3)):
        for el in ELEMENTS:
            vals = []
            for t in (1e-2, 1e-3, 1e-4):
                w, body = probe(scene, "centre_deflection", el, 16, thickness=t)
                vals.append(w * body.section.flexural_rigidity / coef)
            rows.append([scene, el] + [f"{v:.4f}" for v in vals])
    lines += table("Square plates at N = 16, w / w_Kirchhoff", ["scene", "element", "t/a=1e-2", "t/a=1e-3", "t/a=1e-4"],
                   rows)
    rows = []
    for el in ELEMENTS:
        for N in (16, 32):
            sc = load_scene(shipped_scene("fv12_free_plate"), element=el, mesh_density=N)
            r = solve_modes(sc, sc.bodies["plate"], 14)
            rows.append([el, str(N)] + [f"{v:.4f}" for v in r.frequencies[6:] / FV12])
    lines += table("NAFEMS FV12 free plate, f / f_ref (after 6 rigid modes)",
                   ["element", "N"] + [f"{f:g} Hz" for f in FV12], rows)

    lines += ["## Sensitivity of the curved-shell results", ""]
    rows = []
    for eps in (1e-4, 1e-3, 1e-2, 1e-1):
        row = [f"{eps:g}"]
        for el in ("ecss-mitc3", "mitc3"):
            row += [f"{-probe('scordelis_lo', 'deflection', el, N, drilling=eps)[0] / 0.3024:.4f}" for N in (16, 32)]
        row += [f"{-probe('pinched_cylinder', 'radial_displacement', 'ecss-mitc3', 32, drilling=eps)[0] / 1.8248e-5:.4f}"]
        rows.append(row)
    lines += table("Drilling penalty eps_d (alpha = 0.1)",
                   ["eps_d", "ECSS SL N=16", "ECSS SL N=32", "MITC3 SL N=16", "MITC3 SL N=32", "ECSS pinched N=32"], rows)
    rows = []
    for alpha in (0.0, 0.05, 0.1, 0.2):
        row = [f"{alpha:g}"]
        for el in ("ecss-mitc3", "mitc3"):
            row += [f"{-probe('scordelis_lo', 'deflection', el, N, alpha=alpha)[0] / 0.3024:.4f}" for N in (16, 32)]
        w, body = probe("plate_clamped", "centre_deflection", "ecss-mitc3", 16, thickness=1e-3, alpha=alpha)
        row += [f"{w * body.section.flexural_rigidity / 1.267e-3:.4f}"]
        rows.append(row)
    lines += table("Shear stabilisation alpha (eps_d = 1e-2)",
                   ["alpha", "ECSS SL N=16", "ECSS SL N=32", "MITC3 SL N=16", "MITC3 SL N=32",
                    "ECSS clamped plate t=1e-3 N=16"], rows)
    from shellbody.mesh.generators import rectangular_plate
    rows = []
    for alpha in (0.0, 0.1):
        for pattern in ("right", "alternate"):
            for el in ("mitc3", "ecss-mitc3"):
                row = [f"{alpha:g}", pattern, el]
                for scene, coef in (("plate_simply_supported", 4.062e-3), ("plate_clamped", 1.267e-3)):
                    for t in (1e-3, 1e-4):
                        sc = load_scene(shipped_scene(scene), element=el)
                        body = sc.bodies["plate"]
                        body.mesh = rectangular_plate(1.0, N=16, pattern=pattern)
                        body.section = Section(body.section.material, t)
                        body.shear_stabilization = alpha
                        w = solve_static(sc).probes["centre_deflection"]
                        row.append(f"{w * body.section.flexural_rigidity / coef:.4f}")
                rows.append(row)
    lines += table("Shear locking of thin plates at N = 16 without (alpha = 0) and with the stabilisation, "
                   "w / w_Kirchhoff", ["alpha", "diagonals", "element", "SS t/a=1e-3", "SS 1e-4", "clamped 1e-3",
                                       "clamped 1e-4"], rows)
    rows = [[str(N)] + [f"{-probe('scordelis_lo', 'deflection', 'ecss-mitc3', N, mirror=m)[0] / 0.3024:.4f}"
                        for m in (True, False)] for N in (4, 8, 16, 32)]
    lines += table("ECSS-MITC3 on the Scordelis-Lo quarter model: symmetry edges smoothed with the mirror image "
                   "(equal to the full model) or as free boundary edges",
                   ["N", "mirrored (default)", "boundary"], rows)
    publish(lines, args.out, "Benchmarks: results")


if __name__ == "__main__":
    main()
