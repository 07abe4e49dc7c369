"""In-plane single pendulum (paper Figs. 16-19): angle, rate, tip deflection and strain
energy for ECSS-MITC3, MITC3 and NS-FEM meshes against a converged fine mesh.

Usage:  python benchmarks/single_pendulum.py [--out docs]
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from shellbody.analysis.transient import Transient
from shellbody.scene.loader import load_scene, shipped_scene

QUANTITIES = ("angle", "rate", "tip_deflection_y", "strain_energy")


def histories(element: str, N: int, damping: float, pattern: str | None = None) -> dict[str, np.ndarray]:
    scene = load_scene(shipped_scene("single_pendulum"), element=element, mesh_density=N,
                       mesh_options={"M": max(1, N // 10)} | ({"pattern": pattern} if pattern else {}))
    scene.bodies["beam"].damping = [damping]
    run = Transient(scene)
    rows = [r.values for r in run.steps()]
    return {q: np.array([r[q] for r in rows]) for q in QUANTITIES + ("t",)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="docs")
    args = ap.parse_args()
    lines = [f"Machine: {os.cpu_count()} cores. Regenerate with `python benchmarks/single_pendulum.py`.",
             "models/single_pendulum.toml (Craig-Bampton, 5 fixed-interface modes + 6 constraint vectors, "
             "h = 20 us, 20 ms). The constant moment is a step load: the beam vibrates in its first in-plane mode "
             "(about 5 kHz) around the quasi-static deflection, so pointwise errors of the elastic quantities "
             "measure mostly the phase of that vibration, which shifts with every small change of frequency. "
             "The study is therefore run undamped and with 5% modal damping, which lets the transient decay.", ""]
    # the default alternating diagonals, undamped and damped; and the one-way diagonals of the
    # generators' former default, damped, on which the in-plane strip converges much faster
    for damping, pattern in ((0.0, None), (0.05, None), (0.05, "right")):
        ref = histories("ecss-mitc3", 160, damping, pattern)
        check = histories("mitc3", 160, damping, pattern)
        lines += [f"### Modal damping {damping:.0%}" + (f", {pattern} diagonals" if pattern else ""), "",
                  "Reference: ECSS-MITC3 at 160 x 16 cells; MITC3 at the same mesh differs from it by " +
                  ", ".join(f"{q} {np.abs(check[q] - ref[q]).max() / np.abs(ref[q]).max():.1e}" for q in QUANTITIES) +
                  ". Max error over time relative to the reference's peak value:", "",
                  "| element | mesh | " + " | ".join(QUANTITIES) + " |", "|---|---|" + "---:|" * len(QUANTITIES)]
        for N in (10, 20, 40):
            for el in ("ecss-mitc3", "mitc3", "ns-fem"):
                h = histories(el, N, damping, pattern)
                errs = [np.abs(h[q] - ref[q]).max() / np.abs(ref[q]).max() for q in QUANTITIES]
                lines.append(f"| {el} | {N} x {max(1, N // 10)} | " + " | ".join(f"{e:.2e}" for e in errs) + " |")
        lines.append("")
    text = "\n".join(lines)
    Path(args.out, "single_pendulum_results.md").write_text("# Single pendulum: results\n\n" + text + "\n")
    print(text)


if __name__ == "__main__":
    main()
