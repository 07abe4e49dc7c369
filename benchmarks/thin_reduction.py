"""Reductions of a thin shell, old code against new in one run (benchmarks/trees.py).

The double pendulum's shell (models/double_pendulum.toml, ECSS-MITC3) with the thickness t from its
own 1e-2 m down to 1e-6 m, reduced to 5 free modes and to a Craig-Bampton basis of 5
fixed-interface modes.  Its low modes bend, so omega^2 / t^2 settles as t falls (the transverse
shear's share shrinks as t^2): the table gives the first three omega^2 / t^2 of each tree, or the
error the reduction raised, and the largest relative change from old to new over all the
eigenvalues.

Usage:  python benchmarks/thin_reduction.py [--old COMMIT] [--out FILE]
"""
from __future__ import annotations

import os
import tempfile

import numpy as np

from report import publish
from trees import measure, old_and_new

OLD_COMMIT = "5c3f66d"
THICKNESSES = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6)
BASES = ("free", "craig-bampton")

JOB = r'''
import json, pathlib, sys, tempfile
job = json.loads(sys.argv[1])
from shellbody.analysis.build import reduce_body
from shellbody.errors import ShellbodyError
from shellbody.scene.loader import load_scene, shipped_scene
text = shipped_scene("double_pendulum").read_text().replace("thickness = 0.01\n", f"thickness = {job['t']!r}\n", 1)
path = pathlib.Path(tempfile.mkdtemp()) / "pendulum.toml"
path.write_text(text)
try:
    out = {"omega2": reduce_body(load_scene(path).bodies["shell"], 5, job["basis"]).omega2.tolist()}
except ShellbodyError as exc:
    out = {"error": str(exc)}
print(json.dumps(out))
'''


def shown(run: dict, t: float) -> str:
    if "error" in run:
        return "error: " + run["error"].split(": ", 2)[-1].split(" (")[0]
    return ", ".join(f"{w / t ** 2:.6e}" for w in run["omega2"][:3])


def main() -> None:
    args, trees = old_and_new(__doc__, OLD_COMMIT, 1)
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/thin_reduction.py --old {args.old}`: old = commit "
             f"{args.old}, new = this tree; the double pendulum's shell, 5 modes, omega^2 / t^2 in (rad/s/m)^2.", "",
             "| basis | t (m) | old: first three omega^2 / t^2 | new | largest change, new against old |",
             "|---|---:|---|---|---:|"]
    for basis in BASES:
        for t in THICKNESSES:
            runs = {name: measure(tree, JOB, {"t": t, "basis": basis}, tempfile.mkdtemp())
                    for name, tree in trees.items()}
            old, new = runs["old"], runs["new"]
            change = (f"{np.abs(np.array(new['omega2']) / np.array(old['omega2']) - 1.0).max():.1e}"
                      if "omega2" in old and "omega2" in new else "")
            lines.append(f"| {basis} | {t:g} | {shown(old, t)} | {shown(new, t)} | {change} |")
            print(lines[-1], flush=True)
    publish(lines, args.out, "Reductions of a thin shell: old and new")


if __name__ == "__main__":
    main()
