"""The ``shellbody`` command line: a thin layer over the library."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import SceneError, ShellbodyError

DEFAULT_SCENE = "scordelis_lo"
COMMANDS = ("static", "modes", "run", "build-fmu", "cosim")


def _scene_path(arg: str | None, default: str = DEFAULT_SCENE) -> Path:
    from .scene.loader import shipped_scene

    if arg is None:
        return shipped_scene(default)
    p = Path(arg)
    if p.exists() or p.suffix == ".toml" or "/" in arg:
        return p
    return shipped_scene(arg)


def _out_dir(args, scene) -> Path:
    return Path(args.out) if args.out else Path("shellbody_results") / scene.path.stem


def cmd_static(args) -> int:
    from .analysis.static import solve_static
    from .output.vtu import write_static
    from .scene.loader import load_scene

    scene = load_scene(_scene_path(args.scene), element=args.element, mesh_density=args.mesh)
    result = solve_static(scene)
    out = _out_dir(args, scene)
    files = [str(write_static(out / f"{name}_static.vtu", s.body.mesh, s.displacement, s.stress))
             for name, s in result.bodies.items()]
    summary = {"strain_energy": result.strain_energy, "probes": result.probes, "dofs": result.dofs,
               "seconds": result.seconds}
    if args.json:
        print(json.dumps(summary))
        return 0
    elements = ", ".join(f"{b.name}: {b.element.name}, {b.mesh.n_elements} triangles" for b in scene.bodies.values())
    print(f"{scene.name} -- static, {elements}, {result.dofs} DOFs, {result.seconds:.2f} s")
    print(f"  strain energy  {result.strain_energy:.6e}")
    for k, v in result.probes.items():
        print(f"  {k:<24s} {v: .6e}")
    print(f"  wrote {', '.join(files)}")
    return 0


def cmd_modes(args) -> int:
    from .analysis.modes import solve_modes
    from .output.vtu import write_modes
    from .scene.loader import load_scene

    scene = load_scene(_scene_path(args.scene), element=args.element, mesh_density=args.mesh)
    out = _out_dir(args, scene)
    report = {}
    for name, body in scene.bodies.items():
        r = solve_modes(scene, body, args.count, lumped=args.lumped)
        path = write_modes(out / f"{name}_modes.vtu", body.mesh, r.shapes, r.frequencies)
        report[name] = {"frequencies_hz": r.frequencies.tolist(), "rigid_modes": r.rigid_modes,
                        "elastic_frequencies_hz": r.frequencies[r.rigid_modes:].tolist(),
                        "dofs": r.operators.n_dof, "seconds": r.seconds, "vtu": str(path)}
    if args.json:
        print(json.dumps(report if len(report) > 1 else next(iter(report.values()))))
        return 0
    for name, r in report.items():
        print(f"{scene.name} -- body '{name}': {r['rigid_modes']} rigid modes, {r['dofs']} DOFs, {r['seconds']:.2f} s")
        for k, f in enumerate(r["frequencies_hz"], 1):
            tag = "  (rigid)" if k <= r["rigid_modes"] else ""
            print(f"  mode {k:3d}  {f:12.6g} Hz{tag}")
        print(f"  wrote {r['vtu']}")
    return 0


def cmd_run(args) -> int:
    import time

    from tqdm import tqdm

    from .analysis.transient import Transient
    from .output.timeseries import TimeSeriesWriter, plot_timeseries
    from .output.vtu import write_body_snapshot
    from .scene.loader import load_scene

    scene = load_scene(_scene_path(args.scene, "double_pendulum"))
    out = _out_dir(args, scene)
    run = Transient(scene, end=args.end, step=args.step, modes=args.modes, basis=args.basis)
    system = run.built.system
    snapshots = sorted(scene.simulation.snapshots if scene.simulation else [])
    start = time.perf_counter()
    final, drift, e_err, e_scale, steps = {}, 0.0, 0.0, 0.0, 0
    every = scene.simulation.output_every if scene.simulation else 1
    with TimeSeriesWriter(out / "timeseries.csv", run.columns) as csv_out, \
            tqdm(total=run.end, desc=scene.name, unit="s", unit_scale=False, disable=args.json or None,
                 bar_format="{l_bar}{bar}| t = {n:.4g} of {total:.4g} s [{elapsed}<{remaining}]") as bar:
        for rec in run.steps():
            v = rec.values
            if steps % every == 0 or rec.t >= run.end - 1e-12 * run.end:
                csv_out.write(v)
            drift = max(drift, v["constraint_residual"])
            e_err = max(e_err, abs(v["energy_error"]))
            e_scale = max(e_scale, v["kinetic_energy"] + v["strain_energy"])
            while snapshots and rec.t >= snapshots[0] - 1e-12:
                snap_t = snapshots.pop(0)
                for name, red in run.built.reduced.items():
                    b = rec.state.bodies[system.index[name]]
                    write_body_snapshot(out / f"{name}_t{snap_t:.4f}.vtu", red, b.R, b.A, b.q)
            final = {p.name: v[p.name] for p in run.probes}
            bar.update(rec.t - bar.n)
            steps += 1
    seconds = time.perf_counter() - start
    plot = plot_timeseries(out / "timeseries.csv", [p.name for p in run.probes] + ["energy_error", "constraint_residual"],
                           out / "timeseries.png", scene.name)
    summary = {"probes_final": final, "energy_drift": e_err / e_scale if e_scale > 0 else 0.0,
               "constraint_drift": drift, "steps": steps - 1, "seconds": seconds,
               "reduction_seconds": run.built.reduction_seconds}
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"{scene.name} -- {steps - 1} steps of {run.h:g} s in {seconds:.2f} s "
          f"(reduction {run.built.reduction_seconds:.2f} s)")
    for k, val in final.items():
        print(f"  {k:<24s} {val: .6e}")
    print(f"  energy balance error  {summary['energy_drift']:.2e} of the peak kinetic + strain energy")
    print(f"  constraint drift      {drift:.2e}")
    print(f"  wrote {out / 'timeseries.csv'}, {plot}")
    return 0


def cmd_build_fmu(args) -> int:
    from .fmu.builder import build_fmu

    path = build_fmu(_scene_path(args.scene, "double_pendulum"), args.body, args.output,
                     modal_outputs=args.modal_outputs, energies=args.energies)
    if args.json:
        print(json.dumps({"fmu": str(path)}))
    else:
        print(f"wrote {path}")
    return 0


def cmd_cosim(args) -> int:
    import time

    from tqdm import tqdm

    from .analysis.probes import AngleUnwrap
    from .fmu.builder import reduce_scene_body
    from .output.vtu import write_body_snapshot
    from .fmu.orchestrator import (COSIM_PROBE_KINDS, ConstraintCoupling, CouplingError, PenaltyCoupling, StepControl,
                                   adaptive_advance, advance)
    from .output.timeseries import TimeSeriesWriter, plot_timeseries
    from .scene.loader import load_scene

    scene = load_scene(_scene_path(args.scene, "double_pendulum"))
    out = _out_dir(args, scene)
    end = args.end if args.end is not None else (scene.simulation.end if scene.simulation else None)
    H = args.macro_step if args.macro_step is not None else (scene.simulation.step if scene.simulation else None)
    if end is None or H is None or not (0 < H <= end):
        raise SceneError(f"{scene.path}: cosim needs 0 < macro step <= end (got {H}, {end}); "
                         "give [simulation] or --end and --macro-step")
    sim = scene.simulation
    control = StepControl(args.tolerance or (sim.tolerance if sim else 1e-6), H, sim.min_step if sim else 1e-9) \
        if args.adaptive or (sim and sim.adaptive) else None
    start = time.perf_counter()
    if args.coupling == "penalty":
        co = PenaltyCoupling(scene, stiffness=args.stiffness, damping_time=args.damping_time, substeps=args.substeps)
    else:
        co = ConstraintCoupling(scene, substeps=args.substeps)
    probes = [p for p in scene.probes if p.kind in COSIM_PROBE_KINDS]
    e0 = co.energies()
    energy_columns = ["kinetic_energy", "strain_energy", "potential_energy", "energy_error"] if e0 is not None else []
    columns = ["t"] + [p.name for p in probes] + energy_columns + ["macro_step", "constraint_residual",
                                                                   "velocity_residual", "iterations", "fmu_calls"]
    unwrap = AngleUnwrap()
    work, power, e_err, e_scale = 0.0, co.applied_power(), 0.0, 0.0

    def row(step, taken=0.0):
        values = {"t": co.t, "macro_step": taken, "constraint_residual": step.position_residual if step else 0.0,
                  "velocity_residual": step.residual if step else 0.0,
                  "iterations": float(step.iterations if step else 0), "fmu_calls": float(co.fmu_calls())}
        for p in probes:
            v = co.probe(p)
            values[p.name] = unwrap(p.name, v) if p.kind == "joint_angle" else v
        if e0 is not None:  # energy balance: E - E0 - work of the applied loads (trapezoidal)
            e = co.energies()
            values.update(kinetic_energy=e[0], strain_energy=e[1], potential_energy=e[2],
                          energy_error=float(e.sum() - e0.sum() - work))
        return values

    drift, macro = 0.0, 0
    final = {}
    snapshots = list(co.snapshot_times)
    reduced = {name: reduce_scene_body(scene, name) for name in co.fmus} if snapshots else {}   # from the cache
    with TimeSeriesWriter(out / "cosim_timeseries.csv", columns) as csv_out, \
            tqdm(total=end, desc=f"{scene.name} (cosim)", disable=args.json or None,
                 bar_format="{l_bar}{bar}| t = {n:.4g} of {total:.4g} s [{elapsed}<{remaining}]") as bar:
        csv_out.write(row(None))
        try:
            H_next = H
            while co.t < end - 1e-12 * end:
                t_before = co.t
                if control is not None:
                    steps, H_next = adaptive_advance(co, min(H_next, end - co.t), control)
                else:
                    steps = advance(co, min(H, end - co.t))
                for step in steps:
                    macro += 1
                    drift = max(drift, step.position_residual)
                new_power = co.applied_power()
                work += 0.5 * (co.t - t_before) * (power + new_power)
                power = new_power
                values = row(step, co.t - t_before)
                csv_out.write(values)
                while snapshots and co.t >= snapshots[0] - 1e-12:
                    snap_t = snapshots.pop(0)
                    for name, red in reduced.items():
                        state = co.fmus[name].frame_state()    # None for a foreign FMU without these outputs
                        if state is not None:
                            write_body_snapshot(out / f"{name}_t{snap_t:.4f}.vtu", red, *state)
                final = {p.name: values[p.name] for p in probes}
                if e0 is not None:
                    e_err = max(e_err, abs(values["energy_error"]))
                    e_scale = max(e_scale, values["kinetic_energy"] + values["strain_energy"])
                bar.update(co.t - bar.n)
        except CouplingError as exc:
            raise SceneError(f"co-simulation stopped: {exc}; results up to t = {co.t:.6g} are in "
                             f"{out / 'cosim_timeseries.csv'}") from None
        finally:
            co.close()
    seconds = time.perf_counter() - start
    plot_timeseries(out / "cosim_timeseries.csv", [p.name for p in probes] + ["constraint_residual"],
                    out / "cosim_timeseries.png", f"{scene.name} (co-simulation)")
    energy_drift = e_err / e_scale if e0 is not None and e_scale > 0 else None
    summary = {"probes_final": final, "constraint_drift": drift, "energy_drift": energy_drift, "macro_steps": macro,
               "fmu_calls": co.fmu_calls(), "seconds": seconds}
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"{scene.name} -- co-simulation, {macro} macro steps, {co.fmu_calls()} FMU doSteps, {seconds:.2f} s")
    for k, val in final.items():
        print(f"  {k:<24s} {val: .6e}")
    print(f"  constraint drift      {drift:.2e}")
    if energy_drift is not None:
        print(f"  energy balance error  {energy_drift:.2e} of the peak kinetic + strain energy")
    print(f"  wrote {out / 'cosim_timeseries.csv'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="shellbody", description=__doc__)
    sub = parser.add_subparsers(dest="command")

    def scene_and_output(p, default=DEFAULT_SCENE):
        p.add_argument("scene", nargs="?", help=f"scene file or shipped scene name (default {default})")
        p.add_argument("--json", action="store_true", help="print a JSON summary only")
        p.add_argument("--out", help="output folder (default shellbody_results/<scene>)")

    def common(p):
        scene_and_output(p)
        p.add_argument("--element", help="override every body's element: mitc3, ecss-mitc3, dsg3, ns-fem")
        p.add_argument("--mesh", type=int, help="override the mesh density N of generated meshes")

    s = sub.add_parser("static", help="linear static analysis")
    common(s)
    s.set_defaults(func=cmd_static)
    m = sub.add_parser("modes", help="natural frequencies and mode shapes")
    common(m)
    m.add_argument("--count", type=int, default=10, help="number of modes, rigid modes included")
    m.add_argument("--lumped", action="store_true", help="use the lumped mass matrix")
    m.set_defaults(func=cmd_modes)
    r = sub.add_parser("run", help="monolithic multibody simulation (floating frame of reference)")
    scene_and_output(r, "double_pendulum")
    r.add_argument("--end", type=float, help="end time (s), overriding [simulation] end")
    r.add_argument("--step", type=float, help="time step (s), overriding [simulation] step")
    r.add_argument("--modes", type=int, help="modes per flexible body, overriding the scene")
    r.add_argument("--basis", choices=["free", "craig-bampton"], help="modal basis, overriding the scene")
    r.set_defaults(func=cmd_run)
    f = sub.add_parser("build-fmu", help="an FMI 2.0 Co-Simulation FMU of one flexible body")
    f.add_argument("scene", help="scene file or shipped scene name")
    f.add_argument("--body", required=True, help="the flexible body to package")
    f.add_argument("-o", "--output", help="FMU file (default <body>.fmu)")
    f.add_argument("--modal-outputs", action="store_true",
                   help="also expose the modal coordinates and the floating frame's pose")
    f.add_argument("--energies", action="store_true",
                   help="also expose the kinetic, strain and gravity potential energies")
    f.add_argument("--json", action="store_true", help="print a JSON summary only")
    f.set_defaults(func=cmd_build_fmu)
    c = sub.add_parser("cosim", help="co-simulation of shell FMUs and rigid bodies through the joint constraints")
    scene_and_output(c, "double_pendulum")
    c.add_argument("--end", type=float, help="end time (s)")
    c.add_argument("--macro-step", type=float, help="macro (communication) step H (s)")
    c.add_argument("--coupling", choices=["constraint", "penalty"], default="constraint",
                   help="joint constraints solved each step, or explicit spring-dampers")
    c.add_argument("--stiffness", type=float, default=1e6, help="penalty stiffness k (N/m, N m/rad)")
    c.add_argument("--damping-time", type=float, default=1e-3, help="penalty damping c = k * this (s)")
    c.add_argument("--substeps", type=int, default=1, help="integration steps per macro step inside each FMU")
    c.add_argument("--adaptive", action="store_true",
                   help="adapt the macro step by step doubling ([simulation] adaptive = true does the same); "
                        "--macro-step is then the largest step")
    c.add_argument("--tolerance", type=float, help="local error per adaptive macro step (m; default "
                                                   "[simulation] tolerance or 1e-6)")
    c.set_defaults(func=cmd_cosim)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or (argv[0] not in COMMANDS and argv[0] not in ("-h", "--help")):
        argv.insert(0, "static")  # the main job: a static analysis, of the default scene if none is named
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ShellbodyError as exc:
        print(f"shellbody: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("shellbody: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
