"""`shellbody study` on Dask: one 8-point sweep of the double pendulum (the time step varied,
one reduced body) with 1 worker (serial, no Dask) and with 2 local workers: the wall time of the
whole sweep, the sum of the points' own times, and the speed-up.

Usage:  python benchmarks/study_scaling.py [--end 1.0] [--out FILE]
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from report import publish

STEPS = "4e-3,3e-3,2e-3,1.5e-3,1e-3,7.5e-4,6e-4,5e-4"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--end", type=float, default=1.0)
    ap.add_argument("--out")
    args = ap.parse_args()
    from shellbody.scene.loader import shipped_scene
    from shellbody.study.run_study import run_study

    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/study_scaling.py --end {args.end}`: "
             f"`--vary step={STEPS} --reference step=4e-4`, 8 points and the reference.", "",
             "| workers | sweep wall (s) | sum of the points' times (s) | mean point (s) | speed-up |",
             "|---:|---:|---:|---:|---:|"]
    serial = None
    for workers in (1, 2):
        out = Path(tempfile.mkdtemp())
        start = time.perf_counter()
        s = run_study(shipped_scene("double_pendulum"), [f"step={STEPS}"], ["step=4e-4"], end=args.end,
                      workers=workers, out=out, plot_png=False)
        wall = time.perf_counter() - start
        total = sum(p["seconds"] - p["reduction_seconds"] for p in s["points"])   # the reference left out
        serial = serial or wall
        lines.append(f"| {workers} | {wall:.1f} | {total:.1f} | {total / len(s['points']):.2f} | {serial / wall:.2f} |")
    publish(lines, args.out, "Study on Dask: scaling")


if __name__ == "__main__":
    main()
