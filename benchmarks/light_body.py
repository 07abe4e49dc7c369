"""Co-simulation of a light rigid body: the double pendulum with the plate's density scaled, the
joint angles of `shellbody cosim` (constraint coupling, H = 1 ms) and of `shellbody run` at
h = 1 ms against `run` at h = 1e-4 (converged), over --end seconds, per number of substeps.

Usage:  python benchmarks/light_body.py [--end 1.0] [--factor 1e-3] [--out FILE]
"""
from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np

from report import publish


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--end", type=float, default=1.0)
    ap.add_argument("--factor", type=float, nargs="+", default=[1e-3, 1e3])
    ap.add_argument("--out")
    args = ap.parse_args()
    os.environ.setdefault("SHELLBODY_CACHE", tempfile.mkdtemp())
    from shellbody.analysis.transient import Transient
    from shellbody.fmu.constraint_coupling import ConstraintCoupling
    from shellbody.fmu.stepping import advance
    from shellbody.scene.loader import load_scene, shipped_scene

    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/light_body.py --end {args.end}`: max joint-angle "
             f"difference (rad) over {args.end} s from `shellbody run` at h = 1e-4.", "",
             "| plate density | run, h = 1 ms | cosim, 1 substep | cosim, 4 substeps | cosim, 10 substeps |",
             "|---:|---:|---:|---:|---:|"]
    for factor in args.factor:
        text = shipped_scene("double_pendulum").read_text().replace(
            "[bodies.shell]", f"[materials.scaled]\nE = 210.0e9\nnu = 0.3\nrho = {7850.0 * factor}\n\n[bodies.shell]")
        path = Path(tempfile.mkdtemp()) / "scaled_plate.toml"
        path.write_text(text.replace('box = { material = "steel"', 'box = { material = "scaled"'))
        scene = load_scene(path)

        def monolithic(h):
            return np.array([(r.values["shell_angle"], r.values["plate_angle"])
                             for r in Transient(scene, end=args.end, step=h).steps()])
        reference = monolithic(1e-4)[::10]
        cells = [np.abs(monolithic(1e-3) - reference).max()]
        for substeps in (1, 4, 10):
            co = ConstraintCoupling(scene, substeps=substeps)
            angles = [(0.0, 0.0)]
            for _ in range(int(round(args.end / 1e-3))):
                advance(co, 1e-3)
                angles.append((co.joint_angle("ground_hinge"), co.joint_angle("plate_hinge")))
            co.close()
            cells.append(np.abs(np.unwrap(np.array(angles), axis=0) - reference).max())
        lines.append(f"| x {factor:g} | " + " | ".join(f"{c:.2g}" for c in cells) + " |")
    publish(lines, args.out, "Light rigid bodies in co-simulation: results")


if __name__ == "__main__":
    main()
