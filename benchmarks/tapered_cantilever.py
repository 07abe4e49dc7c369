"""A shell tapered by its corner thicknesses against the tapered beam, for every element.

The strip of `stepped_cantilever` (2 m by 0.2 m, nu = 0, clamped, a tip load), its thickness
falling linearly from 0.02 m at the root to 0.01 m at the tip, given as the corner thicknesses
(T1 to T3) of a Nastran file's CTRIA3 cards and read with ``thickness = "mesh"``: N = 10 to 80
cells along it, 2 across.  The reference is the tapered beam's tip deflection by the unit-load
method, bending and shear, int_0^L P (L - x)^2 / (E I(x)) + P / (kappa G b t(x)) dx.  "Not
across" smooths no edge where the element thickness changes (each element its own part), which
is what the smoothing elements did with a thickness per element before the parts of continuous
thickness.  Usage:
    python benchmarks/tapered_cantilever.py [--out FILE]
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
from pathlib import Path

import numpy as np
from report import publish, table
from scipy.integrate import quad

from shellbody.analysis.static import solve_static
from shellbody.elements import ELEMENTS
from shellbody.mesh import generators
from shellbody.scene.loader import load_scene, shipped_scene

E, WIDTH, LENGTH, ROOT, TIP, LOAD = 2.0e11, 0.2, 2.0, 0.02, 0.01, 30.0
CELLS = (10, 20, 40, 80)
SMOOTHED = ("ecss-mitc3", "ecss-mitc3+", "ns-fem")


def thickness(x):
    return ROOT + (TIP - ROOT) * np.asarray(x) / LENGTH


def reference() -> float:
    bending = lambda x: LOAD * (LENGTH - x) ** 2 / (E * WIDTH * thickness(x) ** 3 / 12)
    shear = lambda x: LOAD / (5 / 6 * E / 2 * WIDTH * thickness(x))
    return quad(lambda x: bending(x) + shear(x), 0.0, LENGTH, epsabs=0, epsrel=1e-13)[0]


def tapered_scene(folder: Path, N: int, element: str) -> Path:
    """The scene, and its Nastran mesh of N x 2 cells with the taper at the CTRIA3 corners."""
    mesh = generators.rectangular_plate(LENGTH, WIDTH, N=N, M=2)
    t = thickness(mesh.nodes[:, 0]).tolist()
    cards = ["PSHELL,1,1,.015,1"] + [f"GRID,{i + 1},,{x!r},{y!r},{z!r}" for i, (x, y, z) in enumerate(mesh.nodes.tolist())]
    cards += [f"CTRIA3,{e + 1},1,{a + 1},{b + 1},{c + 1}\n,,0,{t[a]!r},{t[b]!r},{t[c]!r}"
              for e, (a, b, c) in enumerate(mesh.triangles.tolist())]
    (folder / "strip.bdf").write_text("\n".join(cards) + "\n")
    text = shipped_scene("stepped_cantilever").read_text()
    text = text[:text.index("[bodies.strip.thickness]")] + 'thickness = "mesh"\n\n[bodies.strip.mesh]\nfile = ' \
        '"strip.bdf"\n\n[bodies.strip.sets]\nu0 = { plane = { point = [0.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0] } }' \
        '\nu1 = { plane = { point = [2.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0] } }\n\n' + text[text.index("[[supports]]"):]
    path = folder / "tapered.toml"
    path.write_text(text.replace('element = "ecss-mitc3"', f'element = "{element}"'))
    return path


def ratios(element: str, across: bool) -> list[float]:
    out = []
    for N in CELLS:
        with tempfile.TemporaryDirectory() as folder:
            scene = load_scene(tapered_scene(Path(folder), N, element))
        body = scene.bodies["strip"]
        if not across:
            body.section = dataclasses.replace(body.section, parts=np.arange(body.mesh.n_elements))
        out.append(solve_static(scene).probes["tip"] / reference())
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out")
    args = ap.parse_args()
    rows = []
    for element in ELEMENTS:
        before = " / ".join(f"{r:.6f}" for r in ratios(element, False)) if element in SMOOTHED else "(no smoothing)"
        rows.append([f"`{element}`", *(f"{r:.6f}" for r in ratios(element, True)), before])
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/tapered_cantilever.py`: the tip deflection over "
             f"the tapered beam's, bending and shear ({reference():.6e} m).", "",
             *table(["element", *(f"N = {N}" for N in CELLS), "not across, N = " + " / ".join(map(str, CELLS))],
                    rows, "l" + "r" * len(CELLS) + "l")]
    publish(lines, args.out, "Tapered cantilever: results")


if __name__ == "__main__":
    main()
