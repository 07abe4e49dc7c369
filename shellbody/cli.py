"""The shellbody command line: a thin layer over the library.

Shell finite elements (ECSS-MITC3, MITC3, DSG3, NS-FEM, MITC3+ and ECSS-MITC3+)
as flexible bodies for multibody simulation and FMI 2.0 co-simulation. Without a command, shellbody
runs the static analysis of a scene (default: the Scordelis-Lo roof).
"""
from __future__ import annotations

import argparse
import contextlib
import difflib
import json
import logging
import math
import sys
import time
import warnings
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from .errors import SceneError, ShellbodyError, ShellbodyWarning

DEFAULT_SCENE = "scordelis_lo"
COMMANDS = ("static", "modes", "run", "build-fmu", "cosim", "study", "scenes")
# the commands whose stages (assembly, factorisation, eigen-solve, reduction) are shown as they start
STAGED = ("static", "modes", "run", "build-fmu", "cosim")


def _scene_path(arg: str | None, default: str = DEFAULT_SCENE) -> Path:
    from .scene.loader import shipped_scene

    if arg is None:
        return shipped_scene(default)
    p = Path(arg)
    if p.exists() or p.suffix == ".toml" or "/" in arg:
        return p
    return shipped_scene(arg)


def _out_dir(args, scene) -> Path:
    """The output folder, made now: a folder that cannot be written is an error before any work."""
    out = Path(args.out) if args.out else Path("shellbody_results") / scene.path.stem
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".shellbody_write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise SceneError(f"cannot write results to '{out}': {exc.strerror or exc}") from None
    return out


def _print_summary(title: str, summary: dict, lines: list[str]) -> None:
    print(title)
    for k, val in summary["probes_final"].items():
        print(f"  {k:<24s} {val: .6e}")
    if summary.get("energy_drift") is not None:
        print(f"  energy balance error  {summary['energy_drift']:.2e} of the peak kinetic + strain energy")
    print(f"  constraint drift      {summary['constraint_drift']:.2e}")
    for line in lines:
        print(f"  {line}")


def cmd_static(args) -> int:
    from .analysis.static import solve_static
    from .output.element_settings import element_lines, element_settings
    from .output.mass_summary import mass_line, mass_summary
    from .output.vtu import write_static
    from .scene.loader import load_scene

    scene = load_scene(_scene_path(args.scene), element=args.element, mesh_density=args.mesh)
    out = _out_dir(args, scene)
    chosen = None
    if scene.accuracy is not None:
        from .output.accurate_static import solve_accurate_static

        _override_bodies(scene, mesh=args.mesh is not None)
        result, scene, chosen = solve_accurate_static(scene, out, args.mesh)
    else:
        result = solve_static(scene)
    files = [str(write_static(out / f"{name}_static.vtu", s.body.mesh, s.displacement, s.stress, s.body.section))
             for name, s in result.bodies.items()]
    masses = {name: mass_summary(b) for name, b in scene.bodies.items()}
    summary = {"strain_energy": result.strain_energy, "probes": result.probes, "dofs": result.dofs,
               "seconds": result.seconds, "bodies": element_settings(scene), "masses": masses,
               **({"chosen": chosen} if chosen else {})}
    if args.json:
        print(json.dumps(summary), file=args.summary_out)
        return 0
    print(f"{scene.name} -- static, {result.dofs} DOFs, {result.seconds:.2f} s")
    for name, line in element_lines(scene).items():
        print(f"  {line}")
        print(f"  {mass_line(name, masses[name])}")
    print(f"  strain energy  {result.strain_energy:.6e}")
    for k, v in result.probes.items():
        print(f"  {k:<24s} {v: .6e}")
    for line in _chosen_lines(summary):
        print(f"  {line}")
    print(f"  wrote {', '.join(files)}")
    return 0


def cmd_modes(args) -> int:
    from .analysis.modes import solve_modes
    from .output.element_settings import element_lines, element_settings
    from .output.mass_summary import mass_line, mass_summary
    from .output.vtu import write_modes
    from .scene.loader import load_scene

    if args.count < 1:
        raise SceneError(f"--count must be >= 1, got {args.count}")
    scene = load_scene(_scene_path(args.scene), element=args.element, mesh_density=args.mesh)
    out = _out_dir(args, scene)
    left = [name for name, body in scene.bodies.items() if "mesh" not in body.stated] if args.mesh is None else []
    if scene.accuracy is not None and left:
        warnings.warn(f"{scene.path}: `modes` does not choose a mesh for [accuracy] (its frequencies are no probes): "
                      f"{', '.join(left)} on the generator's own N; give --mesh, or the N that `static` or `run` "
                      "chose (their chosen_scene.toml)", ShellbodyWarning, stacklevel=2)
    report, settings, lines = {}, element_settings(scene), element_lines(scene)
    for name, body in scene.bodies.items():
        r = solve_modes(scene, body, args.count, lumped=args.lumped)
        path = write_modes(out / f"{name}_modes.vtu", body.mesh, r.shapes, r.frequencies, body.section)
        report[name] = {"frequencies_hz": r.frequencies.tolist(), "rigid_modes": r.rigid_modes,
                        "elastic_frequencies_hz": r.frequencies[r.rigid_modes:].tolist(),
                        "dofs": r.operators.n_dof, "seconds": r.seconds, "vtu": str(path),
                        "element": settings[name], "mass": mass_summary(body)}
    if args.json:
        print(json.dumps(report if len(report) > 1 else next(iter(report.values()))), file=args.summary_out)
        return 0
    for name, r in report.items():
        print(f"{scene.name} -- body '{name}': {r['rigid_modes']} rigid modes, {r['dofs']} DOFs, {r['seconds']:.2f} s")
        print(f"  {lines[name]}")
        print(f"  {mass_line(name, r['mass'])}")
        for k, f in enumerate(r["frequencies_hz"], 1):
            tag = "  (rigid)" if k <= r["rigid_modes"] else ""
            print(f"  mode {k:3d}  {f:12.6g} Hz{tag}")
        print(f"  wrote {r['vtu']}")
    return 0


def cmd_run(args) -> int:
    from .analysis.transient import Transient
    from .output.run_writer import write_run
    from .scene.loader import load_scene

    scene = load_scene(_scene_path(args.scene, "double_pendulum"))
    if scene.supports or scene.loads:
        what = "[[supports]]" if scene.supports else f"the {scene.loads[0].kind} load '{scene.loads[0].where}'"
        raise SceneError(f"{scene.path}: {what} is for `shellbody static`; a multibody run ties bodies to the ground "
                         "with [[joints]] and loads their frames with force/torque [[loads]]")
    out = _out_dir(args, scene)
    if scene.accuracy is not None:
        _override_bodies(scene, args.modes, args.basis)
        end = _accuracy_end(scene, args.end)
        summary = _accurate(scene, end, args.step or scene.simulation.step,
                            lambda sc, h: Transient(sc, end=end, step=h), out, "", args)
        step = next(c["value"] for c in summary["chosen"]["settings"] if c["setting"] == "step")
    else:
        run = Transient(scene, end=args.end, step=args.step, modes=args.modes, basis=args.basis,
                        integrator=args.integrator, tolerance=args.tolerance)
        summary, step = write_run(run, out, quiet=args.json, plot=not args.no_plot), run.h
    elements = _run_elements(scene, summary)
    if args.json:
        print(json.dumps(summary), file=args.summary_out)
        return 0
    replayed = " (the last step pilot's, its probes evaluated)" if summary.get("replayed") else ""
    _print_summary(f"{scene.name} -- {summary['steps']} steps of {step:g} s{replayed} in {summary['seconds']:.2f} s "
                   f"(reduction {summary['reduction_seconds']:.2f} s)", summary,
                   elements + _chosen_lines(summary) +
                   [f"wrote {out / 'timeseries.csv'}" + ("" if args.no_plot else f", {out / 'timeseries.png'}")])
    return 0


def _run_elements(scene, summary: dict) -> list[str]:
    """The shell bodies' element settings and masses put in a run's summary, and as lines to print;
    without triangle counts where an [accuracy] table chose the mesh (its chosen lines state it)."""
    from .output.element_settings import element_lines, element_settings
    from .output.mass_summary import mass_line, mass_summary

    summary["bodies"] = element_settings(scene, triangles=scene.accuracy is None)
    summary["masses"] = {name: mass_summary(b) for name, b in scene.bodies.items()}
    return [line for name, element in element_lines(scene, triangles=scene.accuracy is None).items()
            for line in (element, mass_line(name, summary["masses"][name]))]


def _override_bodies(scene, modes: int | None = None, basis: str | None = None, mesh: bool = False) -> None:
    """Command-line modes and basis on every flexible body, as settings the scene states; with
    ``mesh``, the mesh too (the loader applied a command line's density)."""
    import dataclasses

    for name, body in scene.bodies.items():
        changes = {k: v for k, v in (("modes", modes), ("basis", basis)) if v is not None}
        if changes or mesh:
            scene.bodies[name] = dataclasses.replace(body, **changes,
                                                     stated=body.stated | set(changes) | ({"mesh"} if mesh else set()))


def _accuracy_end(scene, end: float | None) -> float:
    end = end if end is not None else scene.simulation.end
    if end is None:
        raise SceneError(f"{scene.path}: a run needs [simulation] end, or --end")
    return end


def _accurate(scene, end, step, make_run, out, prefix, args, given=(), make_mesh_pilot=None) -> dict:
    from .output.accurate_run import write_accurate_run
    return write_accurate_run(scene, end, step, make_run, out, prefix, quiet=args.json, plot=not args.no_plot,
                              given=given, make_mesh_pilot=make_mesh_pilot)


def _chosen_lines(summary: dict) -> list[str]:
    """What an [accuracy] scene's run chose, and why."""
    from .analysis.accuracy import mesh_label

    chosen = summary.get("chosen")
    if not chosen:
        return []
    lines = [f"chose {c['setting']} = {c['value']:g}: {c['why']}" if isinstance(c["value"], float)
             else f"chose {c['setting']} = {c['value']}: {c['why']}" for c in chosen["settings"]]
    if "runs" not in chosen:   # a static analysis: its pilots are solves, the chosen mesh's the result
        solves = "; ".join(f"{mesh_label(r['mesh_scale']) or 'as given'} {r['seconds']:.2f} s"
                           for r in chosen["pilots"])
        return lines + [f"pilots (static solves): {solves}; {chosen['seconds']:.2f} s in all",
                        f"wrote {chosen['scene']}: the scene with this mesh stated, which `static` takes without "
                        "pilots"]
    pilots = [r for r in chosen["runs"] if r["pilot"]]
    if pilots:
        runs = "; ".join(f"{r['step']:.4g} s" + (f" ({mesh_label(r['mesh_scale'])})" if r["mesh_scale"] else "")
                         + (" monolithic" if r["monolithic"] else "") for r in pilots)
        lines.append(f"pilots (under pilots/): {runs}; {chosen['seconds']:.2f} s in all, the result included")
    lines.append(f"wrote {chosen['scene']}: the scene with these settings stated, which `run`, `cosim` and "
                 "`build-fmu` take without pilots")
    return lines


def cmd_build_fmu(args) -> int:
    from .fmu.builder import build_fmu, default_kind

    kind = args.kind or default_kind()
    if args.kind is None and kind == "python":
        print("no C compiler found ($CC or cc): building the python kind, which needs this Python "
              "environment on the host", file=sys.stderr)
    path = build_fmu(_scene_path(args.scene, "double_pendulum"), args.body, args.output,
                     modal_outputs=args.modal_outputs, energies=args.energies, kind=kind)
    if args.json:
        print(json.dumps({"fmu": str(path), "kind": kind}), file=args.summary_out)
    else:
        print(f"wrote {path} ({kind})")
    return 0


def cmd_cosim(args) -> int:
    from .fmu.cosim_run import CosimRun, accuracy_coupling_tolerance
    from .output.run_writer import write_run
    from .scene.loader import load_scene

    scene = load_scene(_scene_path(args.scene, "double_pendulum"))
    out = _out_dir(args, scene)
    options = dict(stiffness=args.stiffness, damping_time=args.damping_time) if args.coupling == "penalty" else {}
    given, coupling_tolerance = [], args.coupling_tolerance
    if scene.accuracy is not None and args.coupling == "constraint" and coupling_tolerance is None:
        given.append(accuracy_coupling_tolerance(scene))
        coupling_tolerance = given[0].value
    make_run = lambda sc, h: CosimRun(sc, end=args.end, macro_step=h, coupling=args.coupling, substeps=args.substeps,
                                      adaptive=True if args.adaptive else None, tolerance=args.tolerance,
                                      coupling_tolerance=coupling_tolerance, **options)
    if scene.accuracy is not None:
        from .output.accurate_run import monolithic_mesh_pilots

        end = _accuracy_end(scene, args.end)
        summary = _accurate(scene, end, args.macro_step or scene.simulation.step, make_run, out, "cosim_", args, given,
                            make_mesh_pilot=monolithic_mesh_pilots(scene, end))
    else:
        summary = write_run(make_run(scene, args.macro_step), out, prefix="cosim_", quiet=args.json,
                            plot=not args.no_plot)
    elements = _run_elements(scene, summary)
    if args.json:
        print(json.dumps(summary), file=args.summary_out)
        return 0
    _print_summary(f"{scene.name} -- co-simulation, {summary['macro_steps']} macro steps, {summary['fmu_calls']} "
                   f"FMU doSteps, {summary['seconds']:.2f} s", summary, elements + _chosen_lines(summary) +
                   [f"wrote {out / 'cosim_timeseries.csv'}"
                    + ("" if args.no_plot else f", {out / 'cosim_timeseries.png'}")])
    return 0


def cmd_study(args) -> int:
    from .study.run_study import run_study, summary_json

    summary = run_study(_scene_path(args.scene, "double_pendulum"), args.vary, args.reference, args.runner, args.end,
                        args.probes.split(",") if args.probes else None, args.tol, args.workers, args.scheduler,
                        Path(args.out) if args.out else None, plot_png=not args.no_plot, metric=args.metric)
    if args.json:
        print(summary_json(summary), file=args.summary_out)
        return 0
    failed = [p for p in summary["points"] if p["status"] != "ok"]
    print(f"study of {len(summary['points'])} points against {summary['reference']['settings']} "
          f"({summary['reference']['chosen']}); {len(failed)} failed")
    for p in summary["points"]:
        text = f"error {p['error']:.3g}, {p['seconds']:.3g} s" if p["status"] == "ok" else p["message"]
        print(f"  {', '.join(f'{k}={v}' for k, v in p['settings'].items()):<40s} {text}")
    if summary["recommendation"]:
        print(summary["recommendation"])
    print(f"wrote {', '.join(summary['files'])}")
    return 0


def cmd_scenes(args) -> int:
    from .scene.loader import shipped_scenes

    scenes = shipped_scenes()
    if args.json:
        print(json.dumps(scenes), file=args.summary_out)
        return 0
    width = max(map(len, scenes))
    for name, text in scenes.items():
        print(f"{name:<{width}}  {text}")
    return 0


def _number(kind, lower: float, strict: bool):
    """An argparse type: a finite number above ``lower`` (or at least, unless ``strict``)."""
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a{'n integer' if kind is int else ' number'}: {text!r}") from None
        if not math.isfinite(value) or (value <= lower if strict else value < lower):
            raise argparse.ArgumentTypeError(f"must be a finite number {'>' if strict else '>='} {lower:g}, "
                                             f"got {text}")
        return value
    return parse


POSITIVE, NON_NEGATIVE, COUNT = _number(float, 0, True), _number(float, 0, False), _number(int, 1, False)


def build_parser() -> argparse.ArgumentParser:
    try:
        package_version = version("shellbody")
    except PackageNotFoundError:
        package_version = "unknown (not installed)"
    parser = argparse.ArgumentParser(prog="shellbody", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"shellbody {package_version}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    def scene_and_output(p, default=DEFAULT_SCENE):
        p.add_argument("scene", nargs="?", help=f"scene file or shipped scene name (default {default})")
        p.add_argument("--json", action="store_true", help="print a JSON summary only")
        p.add_argument("--out", help="output folder (default shellbody_results/<scene>)")

    def common(p):
        scene_and_output(p)
        p.add_argument("--element", help="override every body's element: mitc3, ecss-mitc3, dsg3, ns-fem, mitc3+, mitc3+-flat, ecss-mitc3+")
        p.add_argument("--mesh", type=COUNT, help="override the mesh density N of generated meshes")

    def timed(p, step_flag, step_help):
        scene_and_output(p, "double_pendulum")
        p.add_argument("--end", type=POSITIVE, help="end time (s), overriding [simulation] end")
        p.add_argument(step_flag, type=POSITIVE, help=step_help)
        p.add_argument("--no-plot", action="store_true", help="write no PNG")

    s = sub.add_parser("static", help="linear static analysis")
    common(s)
    s.set_defaults(func=cmd_static)
    m = sub.add_parser("modes", help="natural frequencies and mode shapes")
    common(m)
    m.add_argument("--count", type=COUNT, default=10, help="number of modes, rigid modes included (default 10)")
    m.add_argument("--lumped", action="store_true", help="use the lumped mass matrix")
    m.set_defaults(func=cmd_modes)
    r = sub.add_parser("run", help="monolithic multibody simulation (floating frame of reference)")
    timed(r, "--step", "time step (s), overriding [simulation] step")
    r.add_argument("--modes", type=_number(int, 0, False), help="modes per flexible body, overriding the scene")
    r.add_argument("--basis", choices=["free", "craig-bampton"], help="modal basis, overriding the scene")
    r.add_argument("--integrator", choices=["generalized-alpha", "radau"],
                   help="time integrator, overriding [simulation] integrator (radau: error-controlled, order 5; "
                        "--step is then the output interval)")
    r.add_argument("--tolerance", type=POSITIVE, help="error tolerance, overriding [simulation] tolerance")
    r.set_defaults(func=cmd_run)
    f = sub.add_parser("build-fmu", help="an FMI 2.0 Co-Simulation FMU of one flexible body")
    f.add_argument("scene", help="scene file or shipped scene name")
    f.add_argument("--body", required=True, help="the flexible body to package")
    f.add_argument("-o", "--output", help="FMU file (default <body>.fmu)")
    f.add_argument("--modal-outputs", action="store_true",
                   help="also expose the modal coordinates and the floating frame's pose")
    f.add_argument("--energies", action="store_true",
                   help="also expose the kinetic, strain and gravity potential energies")
    f.add_argument("--kind", choices=["native", "python"],
                   help="native: the body in C, self-contained (default where a C compiler is found); "
                        "python: pythonfmu, needs this Python environment on the host")
    f.add_argument("--json", action="store_true", help="print a JSON summary only")
    f.set_defaults(func=cmd_build_fmu)
    c = sub.add_parser("cosim", help="co-simulation of shell FMUs and rigid bodies through the joint constraints")
    timed(c, "--macro-step", "macro (communication) step H (s), overriding [simulation] step")
    c.add_argument("--coupling", choices=["constraint", "penalty"], default="constraint",
                   help="joint constraints solved each step, or explicit spring-dampers (default constraint)")
    c.add_argument("--stiffness", type=POSITIVE, default=1e6, help="penalty stiffness k (N/m, N m/rad; default 1e6)")
    c.add_argument("--damping-time", type=NON_NEGATIVE, default=1e-3,
                   help="penalty damping c = k * this (s; default 1e-3)")
    c.add_argument("--coupling-tolerance", type=POSITIVE,
                   help="constraint coupling: Newton stops at this velocity residual (m/s, rad/s; default 1e-4); "
                        "1e-5 makes the joint forces, and so the recovered stresses, converged (docs/cosim.md)")
    c.add_argument("--substeps", type=COUNT,
                   help="integration steps per macro step inside each FMU and for the master's rigid bodies "
                        "(default 1, or 4 where a rigid body weighs less than 1e-2 of a flexible body it is "
                        "jointed to); with more than one the joint multipliers are quadratic over the macro step "
                        "and continuous (docs/cosim.md)")
    c.add_argument("--adaptive", action="store_true",
                   help="adapt the macro step by step doubling ([simulation] adaptive = true does the same); "
                        "--macro-step is then the largest step")
    c.add_argument("--tolerance", type=POSITIVE, help="local error per adaptive macro step (m; default "
                                                      "[simulation] tolerance or 1e-6)")
    c.set_defaults(func=cmd_cosim)
    st = sub.add_parser("study", help="measure the speed-accuracy trade over a grid of settings")
    scene_and_output(st, "double_pendulum")
    st.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...",
                    help="a setting and its values (element, mesh, pattern, modes, basis, step, tolerance, macro_step, "
                         "coupling, substeps, coupling_tolerance); the points are every combination")
    st.add_argument("--reference", action="append", default=[], metavar="KEY=V",
                    help="the reference's value of a varied setting (default: its finest value)")
    st.add_argument("--runner", choices=["static", "modes", "run", "cosim"], default="run",
                    help="what each point solves (default run)")
    st.add_argument("--end", type=POSITIVE, help="end time (s) of run and cosim points")
    st.add_argument("--probes", help="comma-separated probes to compare (default: the joint angles, else "
                                     "positions and displacements; the scene's probes for static)")
    st.add_argument("--tol", type=POSITIVE, help="name the cheapest point whose error is within this")
    st.add_argument("--metric", choices=["probes", "peak_strain_energy"], default="probes",
                    help="the error of the front and of --tol: the largest probe error (default) or the peak "
                         "strain energy's relative error")
    st.add_argument("--workers", type=COUNT, default=1,
                    help="points at once on a local Dask cluster (default 1: one after another)")
    st.add_argument("--scheduler", help="the address of a running Dask scheduler to send the points to")
    st.add_argument("--no-plot", action="store_true", help="write no PNG")
    st.set_defaults(func=cmd_study)
    ls = sub.add_parser("scenes", help="list the shipped scenes")
    ls.add_argument("--json", action="store_true", help="print them as JSON")
    ls.set_defaults(func=cmd_scenes)
    return parser


def _with_command(argv: list[str], parser: argparse.ArgumentParser) -> list[str]:
    """The default command ``static`` where none is given; a misspelled command is an error."""
    if argv and (argv[0] in COMMANDS or argv[0] in ("-h", "--help", "--version")):
        return argv
    if argv and not Path(argv[0]).exists() and "/" not in argv[0] and not argv[0].endswith(".toml"):
        close = difflib.get_close_matches(argv[0], COMMANDS, n=1, cutoff=0.7)
        if close:
            parser.error(f"unknown command '{argv[0]}' (did you mean '{close[0]}'?)")
    return ["static"] + argv


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    if issubclass(category, ShellbodyWarning):
        print(f"shellbody: warning: {message}", file=sys.stderr)
    else:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


class _SinceStart(logging.Formatter):
    """A stage message with the seconds since the command began."""

    def __init__(self) -> None:
        super().__init__()
        self.start = time.perf_counter()

    def format(self, record: logging.LogRecord) -> str:
        return f"shellbody: {time.perf_counter() - self.start:7.1f} s  {record.getMessage()}"


@contextlib.contextmanager
def _stages_shown(args):
    """The library's stage messages (logger ``shellbody``, INFO) on stderr while the command runs, where a
    person watches (stderr a terminal, as for the progress bars) and the output is not --json."""
    if args.command not in STAGED or getattr(args, "json", False) or not sys.stderr.isatty():
        yield
        return
    logger, handler = logging.getLogger("shellbody"), logging.StreamHandler(sys.stderr)
    handler.setFormatter(_SinceStart())
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(logging.NOTSET)


def main(argv: list[str] | None = None) -> int:
    warnings.showwarning = _show_warning
    parser = build_parser()
    argv = _with_command(list(sys.argv[1:] if argv is None else argv), parser)
    args = parser.parse_args(argv)
    # with --json, stdout holds the summary alone: what else is printed meanwhile (an FMU's log
    # lines, which fmpy's logger prints to stdout) goes to stderr
    args.summary_out = sys.stdout
    try:
        with contextlib.redirect_stdout(sys.stderr) if getattr(args, "json", False) else contextlib.nullcontext(), \
                _stages_shown(args):
            return args.func(args)
    except ShellbodyError as exc:
        print(f"shellbody: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("shellbody: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
