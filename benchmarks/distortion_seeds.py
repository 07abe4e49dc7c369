"""Mesh-distortion sensitivity of MITC3 and ECSS-MITC3 over many random seeds, plain and stabilised.

For the clamped cylinder and the clamped hyperboloid at t/L = 1e-3 (membrane-dominated, the
paper's Sect. 5), computes e_e = sqrt(|E - E_ref| / E_ref) (Eq. 93) on the regular mesh and on
distorted meshes (interior nodes moved by up to 0.25 cells, boundary nodes along their edge) for
11 seeds, at N = 16 and 32, with alpha = 0 (the published elements) and alpha = 0.1 (the
Lyly-Stenberg stabilisation).  E_ref is the mean of the Richardson extrapolations of plain MITC3
and ECSS-MITC3 on regular meshes at N = 32, 64, 128.
Usage:  python benchmarks/distortion_seeds.py [--out docs/distortion_seeds_results.md]
"""
from __future__ import annotations

import argparse
import os
from dataclasses import replace

import numpy as np
from tqdm import tqdm

from convergence_study import richardson
from report import publish
from shellbody.analysis.static import solve_static
from shellbody.material import Section
from shellbody.scene.loader import load_scene, shipped_scene

PROBLEMS = ("cylinder_clamped", "hyperboloid_clamped")
THICKNESS = 1e-3
SEEDS = range(1, 12)
DISTORTION = 0.25
ELEMENTS = ("mitc3", "ecss-mitc3")


def energy(problem: str, element: str, N: int, alpha: float, seed: int | None) -> float:
    options = {"distortion": DISTORTION, "seed": seed} if seed is not None else None
    sc = load_scene(shipped_scene(problem), element=element, mesh_density=N, mesh_options=options)
    body = next(iter(sc.bodies.values()))
    body.section = Section(body.section.material, THICKNESS)
    body.options = replace(body.options, shear_stabilization=alpha)
    return solve_static(sc).strain_energy


def problem_table(problem: str) -> list[str]:
    refs = [richardson([energy(problem, el, N, 0.0, None) for N in (32, 64, 128)])[0] for el in ELEMENTS]
    e_ref = float(np.mean(refs))
    lines = [f"### {problem}, t/L = {THICKNESS:g}", "",
             f"E_ref = {e_ref:.7e} (MITC3 {refs[0]:.7e}, ECSS {refs[1]:.7e}; spread "
             f"{abs(refs[0] - refs[1]) / e_ref:.1e})", "",
             "| alpha | N | element | e_e regular | e_e distorted: median (min-max) | ratio distorted / regular: "
             "median (min-max) | seeds with E > E_ref | seeds where ECSS beats MITC3 |",
             "|---:|---:|---|---:|---|---|---:|---:|"]
    for alpha in (0.0, 0.1):
        for N in (16, 32):
            err = lambda E: np.sqrt(abs(E - e_ref) / e_ref)
            regular = {el: energy(problem, el, N, alpha, None) for el in ELEMENTS}
            dist = {el: np.array([energy(problem, el, N, alpha, s) for s in tqdm(SEEDS, desc=f"{problem} {el} N={N}",
                                                                              leave=False)]) for el in ELEMENTS}
            wins = int(np.sum(err(dist["ecss-mitc3"]) < err(dist["mitc3"])))
            for el in ELEMENTS:
                e = err(dist[el])
                ratio = e / err(regular[el])
                lines.append(f"| {alpha:g} | {N} | {el} | {err(regular[el]):.4f} | {np.median(e):.4f} "
                             f"({e.min():.4f}-{e.max():.4f}) | {np.median(ratio):.2f} ({ratio.min():.2f}-{ratio.max():.2f}) "
                             f"| {int(np.sum(dist[el] > e_ref))} of {len(SEEDS)} | "
                             f"{f'{wins} of {len(SEEDS)}' if el == 'ecss-mitc3' else ''} |")
    return lines + [""]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out")
    args = ap.parse_args()
    lines = [f"Machine: {os.cpu_count()} cores. Regenerate with `python benchmarks/distortion_seeds.py`. "
             f"Distortion {DISTORTION} cells, seeds {SEEDS.start}-{SEEDS.stop - 1}; defaults otherwise "
             "(nodal directors, alternating diagonals, projection transfer).", ""]
    for problem in PROBLEMS:
        lines += problem_table(problem)
    publish(lines, args.out, "Distortion sensitivity over seeds")


if __name__ == "__main__":
    main()
