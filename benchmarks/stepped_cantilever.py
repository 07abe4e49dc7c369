"""Shells of two thicknesses and of two materials against the stepped beam, for every element.

The shipped `stepped_cantilever` (a strip 0.02 m thick over its first metre and 0.01 m over its
second, nu = 0, a tip load) and `two_material_strip` (0.01 m thick, steel over its first metre and
aluminium over its second, nu = 0) at N = 20, 40 and 80 cells along them (mesh scale 1, 2, 4): the
tip deflection over the stepped beam's P/3 (7/(E_1 I_1) + 1/(E_2 I_2)) by the unit-load method, P
the total tip load (its shear deformation adds 3e-5 and 2.3e-5).  Usage:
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
WIDTH = 0.2
# scene: (E_1 I_1, E_2 I_2) of the root and tip metres
STEPS = {"stepped_cantilever": (2.0e11 * WIDTH * 0.02**3 / 12, 2.0e11 * WIDTH * 0.01**3 / 12),
         "two_material_strip": (2.0e11 * WIDTH * 0.01**3 / 12, 7.0e10 * WIDTH * 0.01**3 / 12)}


def ratio(name: str, element: str, scale: int) -> float:
    scene = load_scene(shipped_scene(name), element=element, mesh_scale=scale)
    load, tip = scene.loads[0], solve_static(scene).probes["tip"]
    P = load.value[2] * len(load.nodes)
    root, free = STEPS[name]
    return tip / (P / 3 * (7 / root + 1 / free))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out")
    args = ap.parse_args()
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/stepped_cantilever.py`: the tip deflection over "
             "the stepped beam's."]
    for name, what, shear in (("stepped_cantilever", "two thicknesses", "3e-5"),
                              ("two_material_strip", "two materials", "2.3e-5")):
        rows = [[f"`{el}`", *(f"{ratio(name, el, s):.5f}" for s in SCALES)] for el in ELEMENTS]
        lines += ["", f"`{name}` ({what}; shear deformation adds {shear}):", "",
                  *table(["element", *(f"N = {20 * s}" for s in SCALES)], rows)]
    publish(lines, args.out, "Stepped cantilever: results")


if __name__ == "__main__":
    main()
