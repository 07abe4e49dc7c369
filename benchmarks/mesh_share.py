"""How much the double pendulum's joint angles move when one mesh density doubles, and whether a
coarse step measures it (the [accuracy] request's mesh pilots, shellbody/analysis/accuracy.py).

The shell of double_pendulum.toml on the cylinder_sector generator, 2 Craig-Bampton modes over
1 s: N (around the arc) doubled from 8 to 64 at M = 10, and M (along the hinge) doubled at N = 16
and at N = 64; each pair's largest change of either joint angle over time, with
generalized-alpha at the pilots' step h = 2.5 ms and with Radau at tolerance 1e-5 (its time error
far below the changes measured).

Usage:  python benchmarks/mesh_share.py [--out docs/accuracy_mesh_share.md]
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile

import numpy as np

from report import publish, table

PROBES = ("shell_angle", "plate_angle")
PAIRS = [((8, 10), (16, 10)), ((16, 10), (32, 10)), ((32, 10), (64, 10)), ((16, 10), (16, 20)),
         ((64, 10), (64, 20))]
INTEGRATIONS = {"generalized-alpha, h = 2.5 ms": {"step": 2.5e-3},
                "Radau, tolerance 1e-5 (output every 2.5 ms)": {"step": 2.5e-3, "integrator": "radau",
                                                                 "tolerance": 1e-5}}


def angles(mesh: tuple[int, int], options: dict) -> np.ndarray:
    from shellbody.analysis.transient import Transient
    from shellbody.scene.loader import load_scene, shipped_scene

    scene = load_scene(shipped_scene("double_pendulum"), mesh_options={"N": mesh[0], "M": mesh[1]})
    scene = dataclasses.replace(scene, probes=[p for p in scene.probes if p.name in PROBES])
    run = Transient(scene, end=1.0, modes=2, basis="craig-bampton", **options)
    return np.array([[r.t] + [r.values[p] for p in PROBES] for r in run.steps()])


def change(a: np.ndarray, b: np.ndarray) -> float:
    return max(float(np.abs(a[:, k] - np.interp(a[:, 0], b[:, 0], b[:, k])).max()) for k in (1, 2))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out")
    args = ap.parse_args()
    os.environ.setdefault("SHELLBODY_CACHE", tempfile.mkdtemp())
    meshes = sorted({m for pair in PAIRS for m in pair})
    runs = {name: {m: angles(m, opts) for m in meshes} for name, opts in INTEGRATIONS.items()}
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/mesh_share.py`: the largest change of "
             "either joint angle over 1 s (rad) when one density doubles.", "",
             *table(["doubled", *INTEGRATIONS], [
                 [f"N {a[0]} -> {b[0]} (M = {a[1]})" if a[1] == b[1] else f"M {a[1]} -> {b[1]} (N = {a[0]})",
                  *(f"{change(runs[n][a], runs[n][b]):.2e}" for n in INTEGRATIONS)] for a, b in PAIRS])]
    publish(lines, args.out, "One mesh density doubled: the double pendulum's joint angles")


if __name__ == "__main__":
    main()
