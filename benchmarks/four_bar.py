"""The four-bar of models/four_bar.toml, a closed loop of four hinges: with a rigid coupler (its
redundancy and its closed-form kinematics) and with a flexible one, Craig-Bampton (as shipped) or free, in
`run` and in `cosim` (constraint coupling) at macro steps of 1 and 7 ms. Errors are the rocker
angle's, against `run` at h = 1 ms with the same coupler, over the times both reached.

Usage:  python benchmarks/four_bar.py [--end 1.0] [--out FILE]
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
import warnings

import numpy as np

from report import publish


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--end", type=float, default=1.0)
    ap.add_argument("--out")
    args = ap.parse_args()
    os.environ.setdefault("SHELLBODY_CACHE", tempfile.mkdtemp())
    from shellbody.analysis.four_bar import four_bar_scene, rocker_angles
    from shellbody.analysis.transient import Transient
    from shellbody.errors import ShellbodyError
    from shellbody.fmu.cosim_run import CosimRun

    folder = tempfile.mkdtemp()

    def history(make):
        """(times, rocker angles, wall seconds, first warning, failure) of one run."""
        times, angles, failure = [], [], None
        start = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                run = make()
                for rec in run.steps():
                    times.append(rec.t)
                    angles.append(rec.values["rocker_angle"])
            except ShellbodyError as exc:
                failure = str(exc)
        notes = [str(w.message) for w in caught if "redundant" in str(w.message)]
        return np.array(times), np.array(angles), time.perf_counter() - start, notes, failure, run

    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/four_bar.py --end {args.end}`.", "",
             "Rigid coupler, `run` at h = 1 ms:", ""]
    t, a, wall, notes, failure, run = history(lambda: Transient(four_bar_scene(folder, "rigid"), end=args.end))
    drive = run.built.system.joints[0]
    error = np.abs(a - rocker_angles([drive.angle(x)[0] for x in t])).max()
    lines += ["| redundancy found | rocker angle against the closed form, max over time (rad) | wall (s) |",
              "|---|---:|---:|", f"| {notes[0] if notes else 'none'} | {error:.1e} | {wall:.1f} |", "",
              "Flexible coupler:", "",
              "| coupler | solver | step (ms) | reached t (s) | rocker angle error (rad) | wall (s) | message |",
              "|---|---|---:|---:|---:|---:|---|"]
    for coupler in ("craig-bampton", "free"):
        scene = four_bar_scene(folder, coupler)
        t_ref, a_ref, wall, notes, failure, _ = history(lambda: Transient(scene, end=args.end))
        lines.append(f"| {coupler} | run | 1 | {t_ref[-1]:.3f} | reference | {wall:.1f} | "
                     f"{notes[0] if notes else ''} |")
        for H in (1e-3, 7e-3):
            t, a, wall, notes, failure, _ = history(lambda: CosimRun(scene, end=args.end, macro_step=H))
            error = np.abs(a - np.interp(t, t_ref, a_ref)).max() if len(t) else float("nan")
            message = "; ".join(notes + ([failure] if failure else []))
            lines.append(f"| {coupler} | cosim | {H * 1e3:g} | {t[-1]:.3f} | {error:.1e} | {wall:.1f} | {message} |")
    publish(lines, args.out, "Four-bar: results")


if __name__ == "__main__":
    main()
