"""The modes of thin plates, old code against new in one run (benchmarks/trees.py).

NAFEMS FV12 (the free 10 m square plate, ECSS-MITC3, N = 16, 6 rigid modes deflated) and FV16 (the
same plate clamped along one edge, K definite) with the thickness t from 5e-3 m down to 5e-8 m, by
`shellbody.analysis.modes.solve_modes`.  Once the shear deformation is negligible (t/a below 5e-5
it moves a frequency by under 1e-7) a plate's frequencies scale with t, so each is compared with
the new tree's frequency at t = 5e-4 m times t / 5e-4: the table gives the largest relative gap over
the six lowest elastic modes, or the error the solve raised, and the wall time (one run each).
A second table gives the cost at FV12's own thickness, 0.05 m, from N = 16 to 128 (best of
``--repeat``, the trees alternating), and how far the new frequencies are from the old; a third,
from the new tree only, the measure by which `lowest_modes` judges the resolution (N = 16 and 32).

Usage:  python benchmarks/thin_modes.py [--old COMMIT] [--repeat 2] [--out FILE]
"""
from __future__ import annotations

import os
import tempfile

import numpy as np

from report import publish
from trees import interleaved, measure, old_and_new

OLD_COMMIT = "5c3f66d"
THICKNESSES = (5e-3, 5e-4, 5e-5, 5e-6, 5e-7, 5e-8)
REFERENCE_THICKNESS = 5e-4
DENSITIES = (16, 32, 64, 128)
RESOLUTION = ((16, (5e-5, 5e-6, 1.5e-6, 5e-7)), (32, (5e-5, 5e-6, 1.5e-6)))
PLATES = (("FV12, free", ""), ("FV16, one edge clamped", '\n[[supports]]\nset = "u0"\nfix = "all"\n'))

JOB = r'''
import json, pathlib, sys, tempfile, time
job = json.loads(sys.argv[1])
from shellbody.analysis.modes import solve_modes
from shellbody.errors import ShellbodyError
from shellbody.scene.loader import load_scene, shipped_scene
text = shipped_scene("fv12_free_plate").read_text().replace("thickness = 0.05", f"thickness = {job['t']!r}")
text = text.replace("N = 16", f"N = {job['N']}")
path = pathlib.Path(tempfile.mkdtemp()) / "plate.toml"
path.write_text(text + job["supports"])
scene = load_scene(path)
estimates = []
if job.get("unchecked"):   # the resolution's measure recorded, and its refusal lifted
    import numpy as np
    from shellbody import eigen
    eigen.REFINED = np.inf
    refined = eigen.refined_solve
    def recorded(*args, **kwargs):
        x, error = refined(*args, **kwargs)
        estimates.append(error)
        return x, error
    eigen.refined_solve = recorded
start = time.perf_counter()
try:
    result = solve_modes(scene, scene.bodies["plate"], job["count"])
    out = {"hz": result.frequencies[result.rigid_modes:].tolist()}
except ShellbodyError as exc:
    out = {"error": str(exc)}
out["seconds"] = time.perf_counter() - start
out["estimate"] = max(estimates) if estimates else None
print(json.dumps(out))
'''


def outcome(run: dict, reference: np.ndarray | None, t: float) -> str:
    """The largest relative gap to the scaled reference, or the error's gist."""
    if "error" in run:
        return "error: " + run["error"].split(": ", 1)[-1].split(";")[0].split(" (")[0]
    gap = np.abs(np.array(run["hz"]) / (reference * t / REFERENCE_THICKNESS) - 1.0).max()
    return f"{gap:.1e}"


def main() -> None:
    args, trees = old_and_new(__doc__, OLD_COMMIT, 2)
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/thin_modes.py --old {args.old} --repeat "
             f"{args.repeat}`: old = commit {args.old}, new = this tree; ECSS-MITC3, N = 16, six elastic modes, "
             "one run each. The gap is the largest |f / (f(5e-4) t / 5e-4) - 1| over them, f(5e-4) from the new "
             "tree.", "",
             "| plate | t (m) | old: gap or error | old (s) | new: gap or error | new (s) |",
             "|---|---:|---|---:|---|---:|"]
    for plate, supports in PLATES:
        job = {"supports": supports, "count": 6 if supports else 12, "N": 16}
        reference = np.array(measure(trees["new"], JOB, dict(job, t=REFERENCE_THICKNESS), tempfile.mkdtemp())["hz"])
        for t in THICKNESSES:
            runs = {name: measure(tree, JOB, dict(job, t=t), tempfile.mkdtemp()) for name, tree in trees.items()}
            lines.append(f"| {plate} | {t:g} | {outcome(runs['old'], reference, t)} | {runs['old']['seconds']:.2f} | "
                         f"{outcome(runs['new'], reference, t)} | {runs['new']['seconds']:.2f} |")
            print(lines[-1], flush=True)
    lines += ["", f"FV12 at t = 0.05 m, best of {args.repeat}; the change is the largest relative one of the six "
              "elastic frequencies.", "",
              "| N | triangles | old (s) | new (s) | new / old | frequencies, new against old |", "|---:|---:|---:|---:|---:|---:|"]
    for n in DENSITIES:
        job = {"supports": "", "count": 12, "N": n, "t": 0.05}
        best = interleaved(trees, lambda tree, _: measure(tree, JOB, job, tempfile.mkdtemp()), args.repeat)
        old, new = best["old"], best["new"]
        change = np.abs(np.array(new["hz"]) / np.array(old["hz"]) - 1.0).max()
        lines.append(f"| {n} | {2 * n * n} | {old['seconds']:.2f} | {new['seconds']:.2f} | "
                     f"{new['seconds'] / old['seconds']:.2f} | {change:.1e} |")
        print(lines[-1], flush=True)
    lines += ["", "The resolution, new tree only: the largest error estimate of the refined solves (`REFINED`, "
              "1e-6, refuses above it; lifted here to show the frequencies it refuses), and the gap to the same "
              "density's f(5e-4) t / 5e-4.", "",
              "| plate | N | t (m) | refinement's estimate | gap | verdict |", "|---|---:|---:|---:|---:|---|"]
    for plate, supports in PLATES:
        for n, thicknesses in RESOLUTION:
            job = {"supports": supports, "count": 6 if supports else 12, "N": n}
            reference = np.array(measure(trees["new"], JOB, dict(job, t=REFERENCE_THICKNESS), tempfile.mkdtemp())["hz"])
            for t in thicknesses:
                run = measure(trees["new"], JOB, dict(job, t=t, unchecked=True), tempfile.mkdtemp())
                estimate = run["estimate"]
                verdict = "no refined solve" if estimate is None else "refused" if estimate > 1e-6 else "resolved"
                lines.append(f"| {plate} | {n} | {t:g} | {'' if estimate is None else f'{estimate:.1e}'} | "
                             f"{outcome(run, reference, t)} | {verdict} |")
                print(lines[-1], flush=True)
    publish(lines, args.out, "The modes of thin plates: old and new")


if __name__ == "__main__":
    main()
