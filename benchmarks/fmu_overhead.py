"""Cost of one FMI co-simulation cycle (setReal + doStep + getReal) of the double-pendulum
shell FMU through fmpy's FMU2Slave at h = 1 ms, against the same step taken in-process.

Usage:  python benchmarks/fmu_overhead.py [--cycles 2000] [--out FILE]
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from report import publish


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cycles", type=int, default=2000)
    ap.add_argument("--out")
    args = ap.parse_args()
    os.environ.setdefault("SHELLBODY_CACHE", tempfile.mkdtemp())
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from shellbody.dynamics.flexible_body import FloatingBody
    from shellbody.dynamics.generalized_alpha import GeneralizedAlpha
    from shellbody.dynamics.system import BodyState, FrameLoad, MultibodySystem
    from shellbody.analysis.build import reduce_scene_body
    from shellbody.fmu.builder import build_fmu
    from shellbody.fmu.variables import NEWTON_TOLERANCE
    from shellbody.scene.loader import load_scene, shipped_scene

    h, n = 1e-3, args.cycles
    path = build_fmu(shipped_scene("double_pendulum"), "shell", Path(tempfile.mkdtemp()) / "shell.fmu")
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    inputs = [vr[f"{i}.{c}"] for i in ("hinge", "tip") for c in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")]
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    rows = []
    for substeps in (1, 10):
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName=f"bench{substeps}")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.setInteger([vr["substeps"]], [substeps])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        t = 0.0
        start = time.perf_counter()
        for k in range(n):
            fmu.setReal(inputs, [0.0] * 5 + [-200 * np.sin(8 * np.pi * t)] + [0.0] * 6)
            fmu.doStep(t, h)
            fmu.getReal(outputs)
            t += h
        fmi = (time.perf_counter() - start) / n
        fmu.terminate()
        fmu.freeInstance()

        red = reduce_scene_body(load_scene(shipped_scene("double_pendulum")), "shell")
        body = FloatingBody.from_reduced("shell", red)
        torque = {"Mz": 0.0}
        system = MultibodySystem([body], [], {}, [FrameLoad("shell", "hinge", lambda t: np.zeros(3),
                                                            lambda t: np.array([0.0, 0.0, torque["Mz"]]))])
        solver = GeneralizedAlpha(system, rho_inf=0.9, tol=NEWTON_TOLERANCE)   # as inside the FMU
        s = solver.start(0.0, [BodyState(red.origin.copy(), np.eye(3), np.zeros(red.n_modes),
                                         np.zeros(6 + red.n_modes))])
        t = 0.0
        start = time.perf_counter()
        for k in range(n):
            torque["Mz"] = -200 * np.sin(8 * np.pi * t)
            for _ in range(substeps):
                s, _ = solver.step(s, h / substeps)
            body.frame_kinematics("tip", s.bodies[0].R, s.bodies[0].A, s.bodies[0].q)
            t += h
        direct = (time.perf_counter() - start) / n
        rows.append((substeps, fmi * 1e6, direct * 1e6, fmi / direct))
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/fmu_overhead.py`, {n} cycles at h = 1 ms, the "
             "double-pendulum shell (5 modes) driven by -200 sin(8 pi t) N m at its hinge, as a free body.", "",
             "| substeps per doStep | FMI cycle (us) | same step in-process (us) | ratio |", "|---:|---:|---:|---:|"]
    lines += [f"| {s} | {f:.0f} | {d:.0f} | {r:.2f} |" for s, f, d, r in rows]
    lines += ["", "The FMI cycle is setReal (12 inputs) + doStep + getReal (all outputs); the in-process step "
              "updates the same load and integrates the same steps."]
    publish(lines, args.out, "FMU overhead: results")


if __name__ == "__main__":
    main()
