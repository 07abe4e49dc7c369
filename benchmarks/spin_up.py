"""The spin-up of a flexible strip (models/spin_up.toml, after Kane, Ryan & Banerjee) with and
without geometric stiffening, against a rotating Euler-Bernoulli beam with and without it
(:mod:`shellbody.analysis.rotating_beam`): the peak tip deflection in the hub frame, its time,
and the residual vibration after the spin-up (half the peak-to-peak over its last 5 s).

Usage:  python benchmarks/spin_up.py [--end 20] [--step 0.01] [--out FILE]
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time

from report import publish


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--end", type=float, default=20.0)
    ap.add_argument("--step", type=float, default=0.01)
    ap.add_argument("--out")
    args = ap.parse_args()
    os.environ.setdefault("SHELLBODY_CACHE", tempfile.mkdtemp())
    from shellbody.analysis.spin_up import SPIN, compare_spin_up

    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/spin_up.py --end {args.end} --step {args.step}`: "
             f"tip deflection of the strip in the hub frame (m), spin-up to {SPIN[0]} rad/s over {SPIN[1]} s.", "",
             "| model | geometric stiffening | peak (m) | at t (s) | residual vibration (m) | wall (s) |",
             "|---|---|---:|---:|---:|---:|"]
    for stiffening in (True, False):
        start = time.perf_counter()
        result = compare_spin_up(stiffening, args.end, args.step)
        wall = time.perf_counter() - start
        for label, row in (("shellbody run", result["model"]), ("Euler-Bernoulli beam", result["reference"])):
            lines.append(f"| {label} | {'on' if stiffening else 'off'} | {row['peak']:.4g} | {row['peak_time']:.2f} | "
                         f"{row['residual']:.2e} | {f'{wall:.1f}' if label == 'shellbody run' else ''} |")
    publish(lines, args.out, "Spin-up: results")


if __name__ == "__main__":
    main()
