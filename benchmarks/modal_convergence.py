"""Modal convergence of the shell double pendulum (paper Fig. 21).

Strain-energy histories with 2, 5, 10 and 40 modes, for the free and the
Craig-Bampton basis, against a 40-mode Craig-Bampton reference (the 40-mode
free basis is not converged, see the table), plus the wall time of the
reduction and of the time integration.  Writes a Markdown table and a PNG.
The reductions run with an empty cache of their own, so their times are those
of the reductions, not of loading cached ones.
Usage:  python benchmarks/modal_convergence.py [--out docs]
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from shellbody.analysis.transient import Transient
from shellbody.scene.loader import load_scene, shipped_scene


def history(scene, modes: int, basis: str):
    run = Transient(scene, modes=modes, basis=basis)
    t0 = time.perf_counter()
    rows = [(r.t, r.values["shell_strain_energy"], r.values["shell_angle"]) for r in run.steps()]
    seconds = time.perf_counter() - t0
    t, u, a = map(np.array, zip(*rows))
    n_vec = run.built.reduced["shell"].n_modes
    return t, u, a, n_vec, seconds, run.built.reduction_seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="docs")
    args = ap.parse_args()
    out = Path(args.out)
    os.environ["SHELLBODY_CACHE"] = tempfile.mkdtemp()
    (out / "figures").mkdir(parents=True, exist_ok=True)
    scene = load_scene(shipped_scene("double_pendulum"))
    t, u_ref, a_ref, n_ref, ref_s, _ = history(scene, 40, "craig-bampton")
    peak_ref = u_ref.max()
    lines = [f"Machine: {os.cpu_count()} cores. Regenerate with `python benchmarks/modal_convergence.py`.",
             "Shell double pendulum (models/double_pendulum.toml), h = 1 ms, 1 s, rho_inf = 0.9. Reference: 40 "
             f"Craig-Bampton modes ({n_ref} vectors), peak strain energy {peak_ref:.5f} J. The Craig-Bampton basis "
             "has the given number of "
             "fixed-interface modes plus 6 constraint vectors (2 interfaces, rigid motion removed).", "",
             "| basis | modes | vectors | peak U error | RMS U error / peak | max shell angle error (rad) | "
             "integration (s) | reduction (s) |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), sharey=True)
    reach = {}
    for ax, basis in zip(axes, ("free", "craig-bampton")):
        ax.plot(t, u_ref, "k", lw=2, label="40 Craig-Bampton modes (reference)")
        for m in (2, 5, 10, 40):
            if basis == "craig-bampton" and m == 40:
                continue
            tt, u, a, n_vec, sec, red = history(scene, m, basis)
            peak = abs(u.max() - peak_ref) / peak_ref
            rms = np.sqrt(np.mean((u - u_ref) ** 2)) / peak_ref
            lines.append(f"| {basis} | {m} | {n_vec} | {peak:.2%} | {rms:.2%} | {np.abs(a - a_ref).max():.2e} | "
                         f"{sec:.2f} | {red:.2f} |")
            if peak <= 0.01 and basis not in reach:
                reach[basis] = (m, n_vec)
            ax.plot(tt, u, lw=1, label=f"{m} modes ({n_vec} vectors)")
        ax.set_title(f"{basis} basis")
        ax.set_xlabel("t (s)")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("shell strain energy (J)")
    fig.tight_layout()
    fig.savefig(out / "figures" / "modal_convergence.png", dpi=110)
    plt.close(fig)
    lines += ["", "1% peak-strain-energy error first reached with: " +
              (", ".join(f"{b}: {m} modes ({n} vectors)" for b, (m, n) in reach.items()) or "neither, up to 10 modes"),
              "", f"Reference run: {ref_s:.2f} s of integration.", "",
              "![modal convergence](figures/modal_convergence.png)"]
    text = "\n".join(lines)
    (out / "modal_convergence_results.md").write_text("# Modal convergence: results\n\n" + text + "\n")
    print(text)


if __name__ == "__main__":
    main()
