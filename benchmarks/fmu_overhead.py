"""Cost of one FMI co-simulation cycle (setReal + doStep + getReal) of the double-pendulum shell FMU
through fmpy's FMU2Slave at h = 1 ms, native and python kinds alternated in one run, against the same
steps taken in-process by shellbody's Python integrator.

Usage:  python benchmarks/fmu_overhead.py [--cycles 1000] [--out FILE]
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from report import publish

H = 1e-3


def torque(t: float) -> float:
    return -200 * np.sin(8 * np.pi * t)


def fmi_cycle(path: Path, substeps: int, n: int) -> tuple[float, float]:
    """Seconds per setReal + doStep + getReal cycle, and of its doStep alone."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    inputs = [vr[f"{i}.{c}"] for i in ("hinge", "tip") for c in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")]
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=f"bench{substeps}")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.setInteger([vr["substeps"]], [substeps])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    t, stepping, start = 0.0, 0.0, time.perf_counter()
    for _ in range(n):
        fmu.setReal(inputs, [0.0] * 5 + [torque(t)] + [0.0] * 6)
        before = time.perf_counter()
        fmu.doStep(t, H)
        stepping += time.perf_counter() - before
        fmu.getReal(outputs)
        t += H
    seconds = (time.perf_counter() - start) / n
    fmu.terminate()
    fmu.freeInstance()
    return seconds, stepping / n


def in_process(substeps: int, n: int) -> float:
    from shellbody.analysis.build import reduce_scene_body
    from shellbody.dynamics.flexible_body import FloatingBody
    from shellbody.dynamics.generalized_alpha import GeneralizedAlpha
    from shellbody.dynamics.system import BodyState, FrameLoad, MultibodySystem
    from shellbody.fmu.variables import NEWTON_TOLERANCE
    from shellbody.scene.loader import load_scene, shipped_scene

    red = reduce_scene_body(load_scene(shipped_scene("double_pendulum")), "shell")
    body = FloatingBody.from_reduced("shell", red)
    load = {"Mz": 0.0}
    system = MultibodySystem([body], [], {}, [FrameLoad("shell", "hinge", lambda t: np.zeros(3),
                                                        lambda t: np.array([0.0, 0.0, load["Mz"]]))])
    solver = GeneralizedAlpha(system, rho_inf=0.9, tol=NEWTON_TOLERANCE)   # as inside the FMU
    s = solver.start(0.0, [BodyState(red.origin.copy(), np.eye(3), np.zeros(red.n_modes), np.zeros(6 + red.n_modes))])
    t, start = 0.0, time.perf_counter()
    for _ in range(n):
        load["Mz"] = torque(t)
        for _ in range(substeps):
            s, _ = solver.step(s, H / substeps)
        body.frame_kinematics("tip", s.bodies[0].R, s.bodies[0].A, s.bodies[0].q)
        t += H
    return (time.perf_counter() - start) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cycles", type=int, default=1000)
    ap.add_argument("--out")
    args = ap.parse_args()
    os.environ.setdefault("SHELLBODY_CACHE", tempfile.mkdtemp())
    from shellbody.fmu.builder import build_fmu
    from shellbody.scene.loader import shipped_scene

    folder = Path(tempfile.mkdtemp())
    paths = {kind: build_fmu(shipped_scene("double_pendulum"), "shell", folder / f"{kind}.fmu", kind=kind)
             for kind in ("native", "python")}
    n, rows = args.cycles, []
    for substeps in (1, 10):
        native, python = fmi_cycle(paths["native"], substeps, n), fmi_cycle(paths["python"], substeps, n)
        direct = in_process(substeps, n)
        rows.append(f"| {substeps} | {native[1] * 1e6:.1f} | {python[1] * 1e6:.0f} | {native[0] * 1e6:.1f} | "
                    f"{python[0] * 1e6:.0f} | {direct * 1e6:.0f} | {python[0] / native[0]:.0f} |")
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/fmu_overhead.py --cycles {n}`, at h = 1 ms, the "
             "double-pendulum shell (5 modes) driven by -200 sin(8 pi t) N m at its hinge, as a free body.", "",
             "| substeps per doStep | native doStep (us) | python doStep (us) | native FMI cycle (us) | "
             "python FMI cycle (us) | same steps in-process, Python (us) | cycle python / native |",
             "|---:|---:|---:|---:|---:|---:|---:|", *rows, "",
             "An FMI cycle is setReal (12 inputs) + doStep + getReal (all outputs) through fmpy; the in-process "
             "column updates the same load and integrates the same steps with shellbody's Python integrator."]
    publish(lines, args.out, "FMU overhead: results")


if __name__ == "__main__":
    main()
