"""The spin-up of a flexible strip (models/spin_up.toml, after Kane, Ryan & Banerjee) with and
without geometric stiffening, against a rotating Euler-Bernoulli beam with and without it
(:mod:`shellbody.analysis.rotating_beam`): the peak tip deflection in the hub frame, its time,
and the residual vibration after the spin-up (half the peak-to-peak from the end of the spin-up).
A second table varies Young's modulus, so the peak deflection, for both floating frames.

Usage:  python benchmarks/spin_up.py [--end 20] [--step 0.01] [--out FILE]
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time

from report import publish

FRAMES = (("hub", "attached to the hub"), (None, "mean axes"))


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
             "| model | floating frame | geometric stiffening | peak (m) | at t (s) | residual vibration (m) | wall (s) |",
             "|---|---|---|---:|---:|---:|---:|"]
    for frame, stiffening in (("hub", True), (None, True), ("hub", False)):
        start = time.perf_counter()
        result = compare_spin_up(stiffening, args.end, args.step, frame)
        wall = time.perf_counter() - start
        rows = [("shellbody run", dict(FRAMES)[frame], result["model"], f"{wall:.1f}")]
        if frame == "hub":
            rows.append(("Euler-Bernoulli beam", "", result["reference"], ""))
        for label, where, row, seconds in rows:
            residual = f"{row['residual']:.3e}" if result["failure"] is None or seconds == "" else \
                f"diverges: Newton fails at t = {result['end']:.2f} s"
            lines.append(f"| {label} | {where} | {'on' if stiffening else 'off'} | {row['peak']:.4g} | "
                         f"{row['peak_time']:.2f} | {residual} | {seconds} |")
    lines += ["", "Geometric stiffening on; E scaled, so the peak deflection over the length L = 8 m changes:", "",
              "| E scale | beam peak / L | beam residual (m) | " + " | ".join(f"residual / beam, {w}" for _, w in FRAMES)
              + " |", "|---:|---:|---:|" + "---:|" * len(FRAMES)]
    for scale in (0.5, 1.0, 2.0):
        results = [compare_spin_up(True, args.end, args.step, frame, scale) for frame, _ in FRAMES]
        beam = results[0]["reference"]
        lines.append(f"| {scale:g} | {beam['peak'] / 8.0:.3f} | {beam['residual']:.3e} | "
                     + " | ".join(f"{r['model']['residual'] / beam['residual']:.3f}" for r in results) + " |")
    publish(lines, args.out, "Spin-up: results")


if __name__ == "__main__":
    main()
