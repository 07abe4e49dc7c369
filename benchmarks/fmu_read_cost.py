"""What a shell FMU (``--kind python`` or ``native``) costs per co-simulation cycle for what the
host reads, old code against new in one run (benchmarks/trees.py).

The double pendulum's shell (models/double_pendulum_accuracy.toml, 2 Craig-Bampton modes, with the
scene's von Mises probe as the output ``probe.shell_stress``) at 1024, 4096 and 16 384 triangles; per
cycle setReal of the joint loads, doStep of 1 ms and getReal of (a) the interface kinematics and
accelerations, what a constraint coupling reads, (b) those and the stress probe, (c) every output.
Best of ``--repeat`` over 200 cycles (2000 for the native kind), the trees alternating; the FMU's
build and instantiation are not timed.  The stress read in (b) checks that the trees give the same values.

Usage:  python benchmarks/fmu_read_cost.py [--kind python|native] [--old COMMIT] [--repeat 3] [--out FILE]
"""
from __future__ import annotations

import os
import tempfile

from report import publish
from trees import interleaved, measure, old_and_new

OLD_COMMIT = "278f32e"
SCALES = ({"N": 8.0, "M": 1.0}, {"N": 16.0, "M": 2.0}, {"N": 32.0, "M": 4.0})
READS = ("kinematics", "stress", "everything")

JOB = r'''
import dataclasses, json, sys, tempfile, time
from pathlib import Path
import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from shellbody.fmu.builder import build_fmu
from shellbody.scene.loader import load_scene, shipped_scene
job = json.loads(sys.argv[1])
scene = load_scene(shipped_scene("double_pendulum_accuracy"), density_scale=job["scale"])
scene.bodies["shell"] = dataclasses.replace(scene.bodies["shell"], modes=2, basis="craig-bampton")
path = build_fmu(scene, "shell", Path(tempfile.mkdtemp()) / "shell.fmu", kind=job["kind"])
md = read_model_description(path)
vr = {v.name: v.valueReference for v in md.modelVariables}
outputs = [v.name for v in md.modelVariables if v.causality == "output"]
kinematic = [n for n in outputs if not n.startswith("probe.") and n.split(".")[0] in ("hinge", "tip")]
read = {"kinematics": kinematic, "stress": kinematic + ["probe.shell_stress"], "everything": outputs}[job["read"]]
refs, inputs = [vr[n] for n in read], [vr[f"hinge.{c}"] for c in ("Fx", "Fy", "Mz")]
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="bench")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
stress, t, h = [], 0.0, 1e-3
start = time.perf_counter()
for k in range(job["cycles"]):
    fmu.setReal(inputs, [100.0 * np.sin(8 * np.pi * t), 50.0, -200.0 * np.sin(8 * np.pi * t)])
    fmu.doStep(t, h)
    t += h
    values = fmu.getReal(refs)
    if job["read"] == "stress":
        stress.append(values[-1])
seconds = time.perf_counter() - start
fmu.terminate()
fmu.freeInstance()
print(json.dumps({"seconds": seconds, "triangles": scene.bodies["shell"].mesh.n_elements, "stress": stress}))
'''


CYCLES = {"python": 200, "native": 2000}


def main() -> None:
    args, trees = old_and_new(__doc__, OLD_COMMIT, 3, lambda ap: ap.add_argument(
        "--kind", choices=tuple(CYCLES), default="python"))
    caches = {name: tempfile.mkdtemp() for name in trees}
    kind, cycles = args.kind, CYCLES[args.kind]
    unit, scale_to = ("ms", 1e3) if kind == "python" else ("us", 1e6)
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/fmu_read_cost.py --kind {kind} --old {args.old} "
             f"--repeat {args.repeat}`: old = commit {args.old}, new = this tree; the {kind}-kind shell FMU of the "
             f"double pendulum (2 Craig-Bampton modes, a von Mises output), {cycles} cycles of setReal + doStep "
             f"(1 ms) + getReal, best of {args.repeat}.",
             "", f"| triangles | read | old ({unit}/cycle) | new ({unit}/cycle) | new / old | "
             "stress, largest difference |",
             "|---:|---|---:|---:|---:|---:|"]
    for scale in SCALES:
        for what in READS:
            job = {"scale": scale, "read": what, "kind": kind, "cycles": cycles}
            best = interleaved(trees, lambda tree, name: measure(tree, JOB, job, caches[name]), args.repeat)
            old, new = (scale_to * best[k]["seconds"] / cycles for k in ("old", "new"))
            diff = (max(abs(a - b) for a, b in zip(best["old"]["stress"], best["new"]["stress"]))
                    if what == "stress" else float("nan"))
            lines.append(f"| {best['new']['triangles']} | {what} | {old:.3f} | {new:.3f} | {new / old:.2f} | "
                         + (f"{diff:.1e} |" if what == "stress" else "- |"))
            print(lines[-1], flush=True)
    publish(lines, args.out, f"What a {kind}-kind FMU costs per cycle for what the host reads: old and new")

if __name__ == "__main__":
    main()
