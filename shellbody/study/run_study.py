"""``shellbody study``: measure the speed-accuracy trade of a scene over a grid of settings
(:mod:`.knobs`), run point by point (:mod:`.sweep`), and report it (:mod:`.report`)."""
from __future__ import annotations

import json
import os
from pathlib import Path

from ..dynamics.native_kernel import kernel_dir
from ..errors import SceneError
from ..scene.loader import load_scene
from .knobs import RUNNERS, parse_reference, parse_vary
from .report import concurrency, evaluate, markdown, pareto, plot, recommend, settings_text, write_csv
from .sweep import plan, sweep

DEFAULT_PROBE_KINDS = ("joint_angle", "frame_position", "displacement")
METRICS = ("probes", "peak_strain_energy")   # what "error" means for the front and the recommendation


def default_probes(scene, runner: str) -> list[str]:
    """The scene's joint angles (else its positions and displacements) for run and cosim, its
    probes for static; modes have their frequencies."""
    if runner == "modes":
        return []
    kinds = ("joint_angle",) if any(p.kind == "joint_angle" for p in scene.probes) else DEFAULT_PROBE_KINDS
    names = [p.name for p in scene.probes if p.kind in kinds] if runner != "static" else \
        [p.name for p in scene.probes]
    if not names:
        raise SceneError(f"{scene.path}: the scene has no probe to compare; give --probes")
    return names


def check_probes(scene, stated: list[str], runner: str) -> None:
    """The probes given with --probes, refused before any point runs where the scene lacks one, or
    where the runner compares frequencies instead."""
    if stated and runner == "modes":
        raise SceneError("--probes: the modes runner compares the bodies' frequencies; it takes no probes")
    names = [p.name for p in scene.probes]
    unknown = [p for p in stated if p not in names]
    if unknown:
        raise SceneError(f"--probes: {scene.path} has no probe {', '.join(map(repr, unknown))} "
                         f"(its probes: {', '.join(names)})")


def run_study(scene_path: Path, vary: list[str], reference: list[str] = (), runner: str = "run",
              end: float | None = None, probes: list[str] | None = None, tol: float | None = None,
              workers: int = 1, scheduler: str | None = None, out: Path | None = None, count: int = 6,
              plot_png: bool = True, metric: str = "probes") -> dict:
    """Run the study and write ``points.csv``, ``study.md`` and ``study.png`` (``study_<metric>``
    for another metric) to ``out``; returns
    {"reference", "points", "pareto", "recommendation", ...}."""
    if runner not in RUNNERS:
        raise SceneError(f"unknown runner '{runner}' (runners: {', '.join(RUNNERS)})")
    if metric not in METRICS:
        raise SceneError(f"unknown metric '{metric}' (metrics: {', '.join(METRICS)})")
    if workers < 1:
        raise SceneError(f"--workers must be >= 1, got {workers}")
    knobs = parse_vary(list(vary), runner)
    ref_settings, how = parse_reference(list(reference), runner, knobs)
    scene = load_scene(scene_path)
    stated_probes = list(probes or [])
    check_probes(scene, stated_probes, runner)
    probes = stated_probes or default_probes(scene, runner)
    if runner == "modes":
        probes = [f"{name}.f{k + 1}" for name in scene.bodies for k in range(count)]
    out = Path(out) if out else Path("shellbody_results") / f"{scene_path.stem}_study"
    out.mkdir(parents=True, exist_ok=True)
    # the study's own cache: reduction times are builds (the first time) and the workers share it; the
    # C kernel stays where it was compiled (else every study, and each of its workers, compiled it again)
    os.environ.setdefault("SHELLBODY_KERNEL_CACHE", str(kernel_dir()))
    os.environ["SHELLBODY_CACHE"] = str((out / "cache").resolve())
    specs = plan(scene_path, runner, knobs, ref_settings, probes, end, out, count)
    records = sweep(specs, out, workers, scheduler)
    rows, _ = evaluate(records, out, probes, runner, metric)
    unit = "relative" if runner in ("static", "modes") or metric != "probes" else "probe units, max over time"
    front = pareto(rows)
    recommendation = recommend(rows, tol, unit)
    names = list(knobs)
    _, at_once = concurrency(records)
    header = [f"`shellbody study {scene_path.name} --runner {runner} "
              + " ".join(f"--vary {k}={','.join(map(str, v))}" for k, v in knobs.items())
              + "".join(f" --reference {r}" for r in reference) + (f" --end {end}" if end else "")
              + (f" --probes {','.join(stated_probes)}" if stated_probes else "")
              + (f" --tol {tol}" if tol is not None else "") + (f" --metric {metric}" if metric != "probes" else "")
              + f"`: {len(rows)} points on {os.cpu_count()} cores, "
              f"at most {at_once} at once{' (concurrent points slow each other down)' if at_once > 1 else ''}.",
              f"Reference: {settings_text(ref_settings)} ({how}). Error: "
              + (f"the largest over the probes {', '.join(probes)} ({unit})." if metric == "probes" else
                 "the peak strain energy's (relative)."),
              "Reduction: once per distinct body, before the points run, into the study's own cache "
              "(`cache/` in the output folder), so its time is a build's, not a cache load's."
              if runner in ("run", "cosim") else "Each point's time is its whole solve: assembly, "
              "factorisation, stresses."]
    if recommendation:
        header.append(f"Recommendation: {recommendation}.")
    write_csv(rows, probes, names, out / "points.csv")
    stem = "study" if metric == "probes" else f"study_{metric}"
    (out / f"{stem}.md").write_text("\n".join(markdown(rows, probes, names, header, unit)) + "\n")
    if plot_png:
        plot(rows, front, names, tol, unit, out / f"{stem}.png")
    return {"reference": {"settings": ref_settings, "chosen": how}, "runner": runner, "probes": probes,
            "unit": unit, "points": [_point(r) for r in rows if not r["reference"]],
            "pareto": [r["settings"] for r in front], "recommendation": recommendation,
            "at_once": at_once, "files": [str(out / n) for n in ("points.csv", f"{stem}.md", f"{stem}.png")
                                          if (out / n).exists()]}


def _point(row: dict) -> dict:
    """A point of the JSON summary."""
    keys = ("settings", "status", "seconds", "reduction_seconds", "solve_seconds", "peak_memory_mb", "concurrent",
            "error", "errors", "warnings")
    return {**{k: row[k] for k in keys}, "message": row["error_message"]}


def summary_json(summary: dict) -> str:
    return json.dumps(summary, default=float, allow_nan=True)
