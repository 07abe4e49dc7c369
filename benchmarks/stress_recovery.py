"""Stress recovery of reduced bodies against the full finite-element solution.

1. Static: the double pendulum's shell held at its hinge, a tip force or torque; the peak von
   Mises stress (top surface) of the reduced body, free or Craig-Bampton, with and without the
   static correction of the interface loads (modal acceleration method), over the full FE one.
2. Dynamic: `shellbody run` of the double pendulum; the peak of the same probe over the run,
   corrected (what the probe reports) and without the correction, per basis and mode count.

Usage:  python benchmarks/stress_recovery.py [--end 1.0] [--out FILE]
"""
from __future__ import annotations

import argparse
import os
import tempfile

import numpy as np

from report import publish


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--end", type=float, default=1.0)
    ap.add_argument("--out")
    args = ap.parse_args()
    os.environ.setdefault("SHELLBODY_CACHE", tempfile.mkdtemp())
    from shellbody.analysis.build import reduce_body
    from shellbody.analysis.interface_statics import full_static, reduced_static
    from shellbody.analysis.modal_probes import modal_probe
    from shellbody.analysis.probes import evaluate_probe
    from shellbody.analysis.stress import recover_stress
    from shellbody.analysis.transient import Transient
    from shellbody.scene.loader import load_scene, shipped_scene

    scene = load_scene(shipped_scene("double_pendulum"))
    body = scene.bodies["shell"]
    probe = next(p for p in scene.probes if p.name == "shell_stress")
    bases = [("free", 5), ("free", 10), ("free", 20), ("free", 50), ("craig-bampton", 5), ("craig-bampton", 20)]
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/stress_recovery.py --end {args.end}`: the double "
             "pendulum's shell, von Mises stress on the top surface, peak over the shell.", "",
             "Static, hinge held: reduced peak / full FE peak.", "",
             "| load | full FE (MPa) | basis | modes | without correction | with correction |",
             "|---|---:|---|---:|---:|---:|"]
    for label, w in (("tip force 100 N (y)", np.array([0, 100.0, 0, 0, 0, 0])),
                     ("tip torque 10 N m (z)", np.array([0, 0, 0, 0, 0, 10.0]))):
        u = full_static(body, "hinge", {"tip": w})
        ops = reduce_body(body, 5, "free").operators()
        full = evaluate_probe(probe, u, 0.0, recover_stress(ops, u), body.mesh.triangles)
        for basis, modes in bases:
            red = reduce_body(body, modes, basis)
            q, f = reduced_static(red, "hinge", {"tip": w})
            mp = modal_probe(probe, red)
            lines.append(f"| {label} | {full / 1e6:.3f} | {basis} | {modes} | {mp.value(q, 0 * f) / full:.4f} | "
                         f"{mp.value(q, f) / full:.10f} |")
    lines += ["", f"Dynamic, `shellbody run` over {args.end} s at h = 1 ms: peak over the run (MPa).", "",
              "| basis | modes | without correction | with correction (the probe) |", "|---|---:|---:|---:|"]
    for basis, modes in bases:
        run = Transient(scene, end=args.end, modes=modes, basis=basis)
        mp = run.modal[probe.name]
        system = run.built.system
        plain = corrected = 0.0
        for rec in run.steps():
            q = rec.state.bodies[system.index["shell"]].q
            f = system.interface_loads(rec.state.bodies, rec.state.lam, rec.t, "shell")
            plain, corrected = max(plain, mp.value(q, 0 * f)), max(corrected, rec.values[probe.name])
        lines.append(f"| {basis} | {modes} | {plain / 1e6:.1f} | {corrected / 1e6:.1f} |")
    publish(lines, args.out, "Stress recovery of reduced bodies: results")


if __name__ == "__main__":
    main()
