"""A scene that asks for an accuracy (models/double_pendulum_accuracy.toml, the joint angles
within a tolerance over 1 s): what `run` chose, its time with the pilot runs, and the error then
measured against a converged reference (10 Craig-Bampton modes, h = 5e-5 s, 12 480 triangles), next
to the cheapest fixed point of the committed study (docs/study/double_pendulum_run/points.csv)
that meets the same tolerance.

Usage:  python benchmarks/accuracy_request.py [--tolerances 1e-3 1e-4] [--out FILE]
"""
from __future__ import annotations

import argparse
import csv
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from report import publish

PROBES = ("shell_angle", "plate_angle")
STUDY = Path(__file__).resolve().parent.parent / "docs" / "study" / "double_pendulum_run" / "points.csv"


def series(run) -> dict:
    rows = [[r.t] + [r.values[p] for p in PROBES] for r in run.steps()]
    data = np.array(rows)
    return {"t": data[:, 0], **{p: data[:, 1 + k] for k, p in enumerate(PROBES)}}


def error(a: dict, ref: dict) -> float:
    return max(float(np.abs(a[p] - np.interp(a["t"], ref["t"], ref[p])).max()) for p in PROBES)


def cheapest_fixed(tol: float) -> str:
    rows = [r for r in csv.DictReader(open(STUDY)) if r["status"] == "ok" and r["reference"] == "False"
            and float(r["error"]) <= tol]
    if not rows:
        return "none of the 120"
    r = min(rows, key=lambda r: float(r["seconds"]))
    return f"{r['modes']} {r['basis']} modes, h = {float(r['step']) * 1e3:g} ms, mesh x {r['mesh']}: {float(r['seconds']):.1f} s"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--tolerances", type=float, nargs="+", default=[1e-3, 1e-4])
    ap.add_argument("--out")
    args = ap.parse_args()
    os.environ.setdefault("SHELLBODY_CACHE", tempfile.mkdtemp())
    from shellbody.analysis.transient import Transient
    from shellbody.errors import ShellbodyError
    from shellbody.output.accurate_run import write_accurate_run
    from shellbody.scene.loader import load_scene, shipped_scene

    reference = load_scene(shipped_scene("double_pendulum"), mesh_scale=4)
    ref = series(Transient(reference, end=1.0, step=5e-5, modes=10, basis="craig-bampton"))
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/accuracy_request.py`, end 1 s.", "",
             "| tolerance (rad) | chosen | estimated error, step + mesh (rad) | measured error (rad) | "
             "wall, pilots included (s) | cheapest fixed point of the study meeting it |",
             "|---:|---|---:|---:|---:|---|"]
    for tol in args.tolerances:
        folder = Path(tempfile.mkdtemp())
        scene_file = folder / "scene.toml"
        scene_file.write_text(shipped_scene("double_pendulum_accuracy").read_text()
                              .replace("tolerance = 1e-3", f"tolerance = {tol!r}"))
        scene = load_scene(scene_file)
        start = time.perf_counter()
        try:
            summary = write_accurate_run(scene, 1.0, None, lambda sc, h: Transient(sc, end=1.0, step=h), folder,
                                         quiet=True, plot=False)
        except ShellbodyError as exc:   # refused: the message says how far it got
            lines.append(f"| {tol:g} | refused after {time.perf_counter() - start:.0f} s: {exc} | | | | "
                         f"{cheapest_fixed(tol)} |")
            continue
        chosen = summary["chosen"]
        picked = ", ".join(f"{c['setting']} = {c['value']:g}" if isinstance(c["value"], float)
                           else f"{c['setting']} = {c['value']}" for c in chosen["settings"])
        picked += f" ({scene.bodies['shell'].mesh.n_elements} triangles at x 1)"
        data = np.genfromtxt(folder / "timeseries.csv", delimiter=",", names=True)
        measured = error({"t": data["t"], **{p: data[p] for p in PROBES}}, ref)
        estimate = max(chosen["pilots"][-1]["estimated_error"].values())
        if chosen["refinements"]:
            estimate += max(chosen["refinements"][-1]["estimated_error"].values())
        lines.append(f"| {tol:g} | {picked} | {estimate:.2e} | {measured:.2e} | {chosen['seconds']:.1f} | "
                     f"{cheapest_fixed(tol)} |")
    publish(lines, args.out, "A scene that asks for an accuracy")


if __name__ == "__main__":
    main()
