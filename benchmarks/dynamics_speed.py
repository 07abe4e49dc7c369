"""Wall time of the reduction and of 1 s of the shell double pendulum (5 modes, h = 1 ms).

The reduction runs with an empty cache; the integration is timed bare (the
generalized-alpha steps only) and as a full run with probes and energy
bookkeeping.  Repeats each timing and prints the best and the median.
Usage:  python benchmarks/dynamics_speed.py [--repeat 3] [--out FILE]
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

from report import publish


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out")
    args = ap.parse_args()
    os.environ["SHELLBODY_CACHE"] = tempfile.mkdtemp()
    from shellbody.analysis.transient import Transient
    from shellbody.analysis.build import build_system
    from shellbody.dynamics.generalized_alpha import GeneralizedAlpha
    from shellbody.scene.loader import load_scene, shipped_scene

    scene = load_scene(shipped_scene("double_pendulum"))
    reduction, bare, full = [], [], []
    for k in range(args.repeat):
        os.environ["SHELLBODY_CACHE"] = tempfile.mkdtemp()
        built = build_system(scene)
        reduction.append(built.reduction_seconds)
        solver = GeneralizedAlpha(built.system, rho_inf=scene.simulation.rho_inf)
        s = solver.start(0.0, built.states)
        t0 = time.perf_counter()
        for _ in range(1000):
            s, _ = solver.step(s, 1e-3)
        bare.append(time.perf_counter() - t0)
        run = Transient(scene)
        t0 = time.perf_counter()
        for _ in run.steps():
            pass
        full.append(time.perf_counter() - t0)
    fmt = lambda v: f"{min(v):.2f} (median {np.median(v):.2f})"
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/dynamics_speed.py`, {args.repeat} repeats, "
             "best (median) in seconds.", "",
             "| shell double pendulum, 780 triangles, 5 free modes, h = 1 ms | s |", "|---|---:|",
             f"| reduction (assembly, eigen-solve, invariants; empty cache) | {fmt(reduction)} |",
             f"| 1 s of time integration (1000 generalized-alpha steps) | {fmt(bare)} |",
             f"| 1 s as a run with probes and energy balance (no file output) | {fmt(full)} |",
             "", "Target: 2 s or less for the time integration. The paper reports 24 min of CPU for this scene "
             "(its Table 1)."]
    publish(lines, args.out, "Dynamics speed: results")


if __name__ == "__main__":
    main()
