"""A shell of two thicknesses against the stepped beam, for every element.

The shipped `stepped_cantilever` (a strip 0.02 m thick over its first metre and 0.01 m over its
second, nu = 0, a tip load) at N = 20, 40 and 80 cells along it (mesh scale 1, 2, 4): the tip
deflection over the stepped beam's P/(3E) (7/I_1 + 1/I_2) by the unit-load method, P the total
tip load (its shear deformation adds 3e-5).  Usage:
    python benchmarks/stepped_cantilever.py [--out FILE]
"""
from __future__ import annotations

import argparse
import os

from report import publish, table

from shellbody.analysis.static import solve_static
from shellbody.elements import ELEMENTS
from shellbody.scene.loader import load_scene, shipped_scene

SCALES = (1, 2, 4)


def ratio(element: str, scale: int) -> float:
    scene = load_scene(shipped_scene("stepped_cantilever"), element=element, mesh_scale=scale)
    body, load = scene.bodies["strip"], scene.loads[0]
    E, width, tip = body.section.material.E, 0.2, solve_static(scene).probes["tip"]
    P = load.value[2] * len(load.nodes)
    I1, I2 = width * 0.02**3 / 12, width * 0.01**3 / 12
    return tip / (P / (3 * E) * (7 / I1 + 1 / I2))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out")
    args = ap.parse_args()
    rows = [[f"`{el}`", *(f"{ratio(el, s):.5f}" for s in SCALES)] for el in ELEMENTS]
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/stepped_cantilever.py`: the tip deflection of "
             "`stepped_cantilever` over the stepped beam's (shear deformation adds 3e-5).", "",
             *table(["element", *(f"N = {20 * s}" for s in SCALES)], rows)]
    publish(lines, args.out, "Stepped cantilever: results")


if __name__ == "__main__":
    main()
