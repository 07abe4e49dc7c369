"""The monolithic solver, old against new, side by side on one machine.

The old code is OLD_COMMIT (the commit before the solver's speed-up) or ``--old COMMIT``, checked out in a git worktree
under benchmarks/out/; every measurement runs in a fresh subprocess against one tree or the other,
old and new interleaved, and the best of ``--repeat`` is kept.  Measured on the shell double
pendulum with 5 Craig-Bampton modes unless said otherwise:

- time per simulated second at h = 1 ms: the bare integrator steps, and a run (probes, energy
  balance; no file output); Newton iterations, residual evaluations and factorisations per step;
- time to 1e-3 and 1e-4 rad in both joint angles at t = 1 s, against a converged reference
  (generalized-alpha, h = 5e-5, 10 Craig-Bampton modes): generalized-alpha over halving steps,
  and the Radau option over its tolerances (output every 1 ms);
- start-up: the wall time of `shellbody run double_pendulum --end 0.01`, with and without the PNG;
- the final joint angles of the default scene (5 free modes, h = 1 ms), old against new;
- the manipulator scene's run.

Usage:  python benchmarks/dynamics_speed.py [--repeat 3] [--old COMMIT] [--out docs/dynamics_speed_results.md]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from report import publish
from trees import OUT, ROOT, interleaved, measure, old_tree

OLD_COMMIT = "26a532a407806119a0c6b5a22936ab802ecca32d"
ALPHA_STEPS = (1e-3, 5e-4, 2.5e-4, 1.25e-4)
RADAU_TOLERANCES = (1e-3, 3e-4, 1e-4, 3e-5)
TARGETS = (1e-3, 1e-4)

# One measurement, run in a subprocess against one tree; prints a JSON line.
JOB = r'''
import json, sys, time
import numpy as np
job = json.loads(sys.argv[1])
from shellbody.analysis.transient import Transient
from shellbody.scene.loader import load_scene, shipped_scene
import shellbody.dynamics.generalized_alpha as ga
solves = [0]
plain_solve = np.linalg.solve
def counted(*a, **k):
    solves[0] += 1
    return plain_solve(*a, **k)
scene = load_scene(shipped_scene(job["scene"]))
body = scene.bodies.get("shell")
if job.get("basis"):
    body.basis = job["basis"]
if job.get("modes"):
    body.modes = job["modes"]
extra = {"integrator": job["integrator"], "tolerance": job["tolerance"]} if job.get("integrator") else {}
run = Transient(scene, end=job["end"], step=job["step"], **extra)
system = run.built.system
if not hasattr(run.solver, "factorizations"):
    np.linalg.solve = counted   # the old solver factorises through np.linalg.solve
evaluations = [0]
plain_mass = system.mass
def mass(*a, **k):   # both solvers evaluate the mass matrix once per residual evaluation
    evaluations[0] += 1
    return plain_mass(*a, **k)
system.mass = mass
iterations = steps = 0
t0 = time.perf_counter()
if job["mode"] == "bare" and job.get("integrator") == "radau":   # one output, at the end
    for s in run.solver.run(run.solver.start(0.0, run.built.states), [job["end"]]):
        pass
    steps = run.solver.steps
elif job["mode"] == "bare":
    s = run.solver.start(0.0, run.built.states)
    for _ in range(int(round(job["end"] / job["step"]))):
        s, its = run.solver.step(s, job["step"])
        iterations, steps = iterations + its, steps + 1
else:
    for rec in run.steps():
        s = rec.state
        iterations, steps = iterations + rec.iterations, steps + 1
seconds = time.perf_counter() - t0
np.linalg.solve = plain_solve
angles = [system.joint_angle_and_rate(s.bodies, j.name)[0] for j in system.joints]
solver = run.solver
print(json.dumps({"seconds": seconds, "angles": angles, "t": s.t, "steps": steps,
                  "iterations": iterations / max(steps, 1),
                  "evaluations": getattr(solver, "evaluations", evaluations[0]),   # the C step calls no system.mass
                  "factorizations": getattr(solver, "factorizations", solves[0])}))
'''


def startup(tree: Path, cache: str, plot: bool) -> float:
    env = dict(os.environ, PYTHONPATH=str(tree), SHELLBODY_CACHE=cache)
    with tempfile.TemporaryDirectory() as folder:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "shellbody.cli", "run", "double_pendulum", "--end", "0.01", "--out",
                        folder] + ([] if plot else ["--no-plot"]), env=env, check=True, capture_output=True)
        return time.perf_counter() - t0


def reference(cache: str) -> list[float]:
    path = OUT / "dynamics_reference.json"
    if path.exists():
        return json.loads(path.read_text())["angles"]
    r = measure(ROOT, JOB, {"scene": "double_pendulum", "basis": "craig-bampton", "modes": 10, "end": 1.0,
                       "step": 5e-5, "mode": "bare"}, cache)
    path.write_text(json.dumps(r))
    return r["angles"]


def error(r: dict, ref: list[float]) -> float:
    return max(abs(a - b) for a, b in zip(r["angles"], ref))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--old", default=OLD_COMMIT, help="the commit to compare with")
    ap.add_argument("--out")
    args = ap.parse_args()
    cache = tempfile.mkdtemp()
    trees = {"old": old_tree(args.old), "new": ROOT}
    ref = reference(cache)
    cb5 = {"scene": "double_pendulum", "basis": "craig-bampton", "end": 1.0}
    flag = "" if args.old == OLD_COMMIT else f" --old {args.old[:10]}"
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/dynamics_speed.py --repeat {args.repeat}{flag}`: old = "
             f"commit {args.old[:10]}, new = this tree; subprocesses, old and new interleaved, best of "
             f"{args.repeat}. Shell double pendulum, 5 Craig-Bampton modes (17 velocity DOFs on the shell), "
             "generalized-alpha rho_inf = 0.9 unless said otherwise.", ""]

    variants = {**trees, "new, NumPy only": ROOT}
    numpy_only = {"new, NumPy only": {"SHELLBODY_KERNEL": "python"}}
    per = {mode: interleaved(variants, lambda t, name, m=mode: measure(t, JOB, {**cb5, "step": 1e-3, "mode": m}, cache,
                                                                       **numpy_only.get(name, {})), args.repeat)
           for mode in ("bare", "run")}
    lines += ["## Time per simulated second, h = 1 ms", "",
              "New: with the C kernel (a C compiler is found) and with the NumPy code only "
              "(`SHELLBODY_KERNEL=python`).", "",
              "| | old | new | new / old | new, NumPy only | NumPy only / old |", "|---|---:|---:|---:|---:|---:|"]
    for mode, label in (("bare", "integrator steps (s)"), ("run", "run with probes and energy balance (s)")):
        o, n, p = (per[mode][k]["seconds"] for k in ("old", "new", "new, NumPy only"))
        lines.append(f"| {label} | {o:.3f} | {n:.3f} | {n / o:.2f} | {p:.3f} | {p / o:.2f} |")
    o, n = per["bare"]["old"], per["bare"]["new"]
    lines += [f"| Newton iterations per step | {o['iterations']:.2f} | {n['iterations']:.2f} | | | |",
              f"| residual evaluations per step | {o['evaluations'] / o['steps']:.2f} | "
              f"{n['evaluations'] / n['steps']:.2f} | | | |",
              f"| factorisations (old) or inversions (new) of the iteration matrix per step | "
              f"{o['factorizations'] / o['steps']:.2f} | {n['factorizations'] / n['steps']:.2f} | | | |",
              f"| joint angles at t = 1 s (rad) | {o['angles'][0]:.9f}, {o['angles'][1]:.9f} | "
              f"{n['angles'][0]:.9f}, {n['angles'][1]:.9f} | | | |", ""]

    rows, runs = [], {}
    for h in ALPHA_STEPS:
        runs[("alpha", h)] = interleaved(trees, lambda t, _, h=h: measure(t, JOB, {**cb5, "step": h, "mode": "bare"}, cache),
                                         args.repeat)
        o, n = runs[("alpha", h)]["old"], runs[("alpha", h)]["new"]
        rows.append(f"| generalized-alpha, h = {h:g} | {error(o, ref):.2e} | {o['seconds']:.2f} | "
                    f"{error(n, ref):.2e} | {n['seconds']:.2f} |")
    for tol in RADAU_TOLERANCES:
        job = {**cb5, "step": 1e-3, "mode": "bare", "integrator": "radau", "tolerance": tol}
        runs[("radau", tol)] = interleaved({"new": ROOT}, lambda t, _, j=job: measure(t, JOB, j, cache), args.repeat)
        n = runs[("radau", tol)]["new"]
        rows.append(f"| radau, tolerance {tol:g} ({n['steps']} steps) | | | {error(n, ref):.2e} | {n['seconds']:.2f} |")
    lines += ["## Error at t = 1 s against the reference, and integration time", "",
              f"Reference: generalized-alpha, h = 5e-5, 10 Craig-Bampton modes; angles {ref[0]:.9f}, {ref[1]:.9f} "
              "(known to about 1e-5 rad: generalized-alpha's angles move by 6e-6 to 8e-6 between h = 5e-5, 2.5e-5 "
              "and 1.25e-5 over 0.1 s). Error: the larger of the two joint angles' errors. Time: the integration "
              "alone (generalized-alpha's steps; Radau to t = 1 s with one output), with the C kernel.", "",
              "| integration | old error (rad) | old (s) | new error (rad) | new (s) |", "|---|---:|---:|---:|---:|"]
    lines += rows + [""]

    def cheapest(kind, tree, target):
        ok = [(r[tree]["seconds"], key[1]) for key, r in runs.items() if key[0] == kind and tree in r
              and error(r[tree], ref) <= target]
        return min(ok) if ok else None

    lines += ["## Time to an accuracy at t = 1 s", "",
              "| target | old generalized-alpha (s) | new generalized-alpha (s) | new radau (s) | "
              "best new / old |", "|---|---:|---:|---:|---:|"]
    for target in TARGETS:
        o, n, r = cheapest("alpha", "old", target), cheapest("alpha", "new", target), cheapest("radau", "new", target)
        cell = lambda c, what: f"{c[0]:.2f} ({what} {c[1]:g})" if c else "not reached"
        best = min(x[0] for x in (n, r) if x) if (n or r) else None
        ratio = f"{best / o[0]:.2f}" if best and o else "-"
        lines.append(f"| {target:g} rad | {cell(o, 'h')} | {cell(n, 'h')} | {cell(r, 'tol')} | {ratio} |")
    lines.append("")

    up = {plot: interleaved(trees, lambda t, _, p=plot: startup(t, cache, p), args.repeat) for plot in (True, False)}
    lines += ["## Start-up: `shellbody run double_pendulum --end 0.01` (wall, s)", "",
              "| | old | new |", "|---|---:|---:|",
              f"| with the PNG | {up[True]['old']['seconds']:.2f} | {up[True]['new']['seconds']:.2f} |",
              f"| --no-plot | {up[False]['old']['seconds']:.2f} | {up[False]['new']['seconds']:.2f} |", ""]

    default = interleaved(trees, lambda t, _: measure(t, JOB, {"scene": "double_pendulum", "end": 1.0, "step": 1e-3,
                                                       "mode": "run"}, cache), args.repeat)
    manip = interleaved(trees, lambda t, _: measure(t, JOB, {"scene": "manipulator", "end": 0.5, "step": 1e-3,
                                                     "mode": "run"}, cache), args.repeat)
    o, n = default["old"]["angles"], default["new"]["angles"]
    lines += ["## Default scene and the manipulator", "",
              "| | old | new |", "|---|---:|---:|",
              f"| double pendulum (5 free modes, h = 1 ms), 1 s run (s) | {default['old']['seconds']:.2f} | "
              f"{default['new']['seconds']:.2f} |",
              f"| its final angles (rad) | {o[0]:.10f}, {o[1]:.10f} | {n[0]:.10f}, {n[1]:.10f} |",
              f"| largest change of a final angle (rad) | | {max(abs(a - b) for a, b in zip(o, n)):.1e} |",
              f"| manipulator, 0.5 s run (s) | {manip['old']['seconds']:.2f} | {manip['new']['seconds']:.2f} |", ""]
    publish(lines, args.out, "Dynamics speed: old and new monolithic solver")


if __name__ == "__main__":
    main()
