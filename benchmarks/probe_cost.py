"""What a run's probes cost per step, old code against new in one run (benchmarks/trees.py).

The double pendulum of models/double_pendulum_accuracy.toml (2 Craig-Bampton modes) at densities
from 128 to 16 384 triangles, 0.05 s at h = 78.125 us (640 steps, the step [accuracy] chooses for
1e-4 rad): the run with every probe of the scene (among them the largest von Mises stress on the
shell's top surface, a linear map of the modal coordinates and interface loads at every corner of
every triangle), and the same run with the joint angles alone; per step the wall time of each
(best of ``--repeat``, the trees alternating; the reduction, cached beforehand, not timed) and
their difference, the probes' cost. The stress probe's largest difference between the trees
checks that they compute the same values.

Usage:  python benchmarks/probe_cost.py [--old COMMIT] [--repeat 3] [--out FILE]
"""
from __future__ import annotations

import os
import tempfile

from report import publish
from trees import interleaved, measure, old_and_new

OLD_COMMIT = "3f36317"
SCALES = ({"N": 1.0, "M": 1.0}, {"N": 8.0, "M": 1.0}, {"N": 16.0, "M": 2.0}, {"N": 32.0, "M": 4.0})

JOB = r'''
import dataclasses, json, sys, time
job = json.loads(sys.argv[1])
from shellbody.analysis.transient import Transient
from shellbody.scene.loader import load_scene, shipped_scene
scene = load_scene(shipped_scene("double_pendulum_accuracy"), density_scale=job["scale"])
scene.bodies["shell"] = dataclasses.replace(scene.bodies["shell"], modes=2, basis="craig-bampton")
if not job["probes"]:
    scene = dataclasses.replace(scene, probes=[p for p in scene.probes if p.kind == "joint_angle"])
run = Transient(scene, end=0.05, step=7.8125e-5)
start = time.perf_counter()
stress = [r.values["shell_stress"] for r in run.steps()] if job["probes"] else [sum(1 for _ in run.steps())]
seconds = time.perf_counter() - start
print(json.dumps({"seconds": seconds, "steps": run.n_steps, "triangles": scene.bodies["shell"].mesh.n_elements,
                  "stress": stress}))
'''


def main() -> None:
    args, trees = old_and_new(__doc__, OLD_COMMIT, 3)
    caches = {name: tempfile.mkdtemp() for name in trees}
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/probe_cost.py --old {args.old} "
             f"--repeat {args.repeat}`: old = "
             f"commit {args.old}, new = this tree; the double pendulum, 2 Craig-Bampton modes, 640 steps of "
             f"78.125 us, best of {args.repeat}, reductions cached beforehand.", "",
             "| triangles | old: every probe, angles alone (ms/step) | new: every probe, angles alone (ms/step) | "
             "probes' cost old, new (ms/step) | new / old | stress, largest difference (relative) |",
             "|---:|---:|---:|---:|---:|---:|"]
    for scale in SCALES:
        best = {(name, probes): r for probes in (True, False)
                for name, r in interleaved(trees, lambda tree, name, p=probes: measure(
                    tree, JOB, {"scale": scale, "probes": p}, caches[name]), args.repeat).items()}
        per_step = {k: 1e3 * v["seconds"] / v["steps"] for k, v in best.items()}
        cost = {name: per_step[(name, True)] - per_step[(name, False)] for name in trees}
        old_s, new_s = best[("old", True)]["stress"], best[("new", True)]["stress"]
        gap = max(abs(a - b) for a, b in zip(old_s, new_s)) / max(abs(a) for a in old_s)
        lines.append(f"| {best[('new', True)]['triangles']} | {per_step[('old', True)]:.3f}, "
                     f"{per_step[('old', False)]:.3f} | {per_step[('new', True)]:.3f}, {per_step[('new', False)]:.3f} | "
                     f"{cost['old']:.3f}, {cost['new']:.3f} | {cost['new'] / cost['old']:.2f} | {gap:.1e} |")
        print(lines[-1], flush=True)
    publish(lines, args.out, "What a run's probes cost per step: old and new")


if __name__ == "__main__":
    main()
