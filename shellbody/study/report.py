"""A study's results: each point's error against the reference, the Pareto front of error
against wall time, the cheapest point within a tolerance, and the files (CSV, Markdown, PNG)."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..analysis.probes import series_difference

DYNAMIC = ("run", "cosim")


def load_series(record: dict, out: Path) -> dict[str, np.ndarray] | None:
    path = out / "series" / f"{record['key']}.npz"
    if record.get("status") != "ok" or not path.exists():
        return None
    with np.load(path) as d:
        return {k: d[k] for k in d.files}


def probe_errors(series: dict, ref: dict, probes: list[str], runner: str) -> dict:
    """Per probe: for run and cosim the largest error over the times both reached ("max", probe
    units, the reference interpolated to the point's times) and the error at the end; for static
    and modes the relative error.  Plus the peak strain energy's relative error."""
    out = {}
    for p in probes:
        if runner in DYNAMIC:
            t, t_ref = series["t"], ref["t"]
            out[p] = {"max": series_difference(series, ref, p), "end": float(abs(series[p][-1] - ref[p][-1]))
                      if abs(t[-1] - t_ref[-1]) <= 1e-9 * max(1.0, t_ref[-1]) else math.nan}
        else:
            rel = float(abs(series[p][0] - ref[p][0]) / max(abs(ref[p][0]), 1e-300))
            out[p] = {"max": rel, "end": rel}
    if "strain_energy" in series and "strain_energy" in ref:
        peak, peak_ref = np.nanmax(series["strain_energy"]), np.nanmax(ref["strain_energy"])
        out["peak_strain_energy"] = float(abs(peak - peak_ref) / peak_ref) if peak_ref > 0 else math.nan
    return out


def concurrency(records: list[dict]) -> tuple[list[int], int]:
    """Per record, how many other points ran while it did; and the most that ran at once."""
    spans = [(r["start"], r["end"]) for r in records]
    others = [sum(1 for j, (s2, e2) in enumerate(spans) if j != i and s2 < e and s < e2)
              for i, (s, e) in enumerate(spans)]
    events = sorted([(s, 1) for s, _ in spans] + [(e, -1) for _, e in spans])
    at_once = peak = 0
    for _, step in events:
        at_once += step
        peak = max(peak, at_once)
    return others, peak


def evaluate(records: list[dict], out: Path, probes: list[str], runner: str,
             metric: str = "probes") -> tuple[list[dict], dict]:
    """Rows (one per point: settings, seconds, errors) and the reference's record; a row's
    "error" is the largest probe error, or with ``metric = "peak_strain_energy"`` that error."""
    reference = next(r for r in records if r.get("reference"))
    ref = load_series(reference, out)
    overlap, _ = concurrency(records)
    rows = []
    for record, others in zip(records, overlap):
        row = {"settings": record["settings"], "reference": record.get("reference", False),
               "status": record.get("status"), "error_message": record.get("error", ""),
               "reduction_seconds": record.get("reduction_seconds", 0.0),
               "setup_seconds": record.get("setup_seconds", math.nan), "solve_seconds": record.get("solve_seconds", math.nan),
               "peak_memory_mb": record.get("peak_memory_mb", math.nan), "concurrent": others > 0,
               "warnings": record.get("warnings", [])}
        row["seconds"] = row["reduction_seconds"] + row["setup_seconds"] + row["solve_seconds"]
        series = load_series(record, out)
        if series is not None and ref is not None:
            row["errors"] = probe_errors(series, ref, probes, runner)
            row["error"] = max(row["errors"][p]["max"] for p in probes) if metric == "probes" else \
                row["errors"].get(metric, math.nan)
        else:
            row["errors"], row["error"] = {}, math.nan
        rows.append(row)
    return rows, reference


def pareto(rows: list[dict]) -> list[dict]:
    """The points no other point beats in both wall time and error (the reference left out)."""
    ok = sorted((r for r in rows if r["status"] == "ok" and not r["reference"] and np.isfinite(r["error"])),
                key=lambda r: (r["seconds"], r["error"]))
    front, best = [], math.inf
    for r in ok:
        if r["error"] < best:
            front.append(r)
            best = r["error"]
    return front


def recommend(rows: list[dict], tol: float | None, unit: str) -> str:
    if tol is None:
        return ""
    ok = [r for r in rows if r["status"] == "ok" and not r["reference"] and r["error"] <= tol]
    if not ok:
        best = min((r for r in rows if r["status"] == "ok" and not r["reference"] and np.isfinite(r["error"])),
                   key=lambda r: r["error"], default=None)
        return (f"no point reached an error within {tol:g} {unit}" +
                (f"; the most accurate was {settings_text(best['settings'])} with {best['error']:.3g}" if best else ""))
    r = min(ok, key=lambda r: r["seconds"])
    return (f"the cheapest setting within {tol:g} {unit}: {settings_text(r['settings'])} "
            f"(error {r['error']:.3g}, {r['seconds']:.3g} s)")


def settings_text(settings: dict) -> str:
    return ", ".join(f"{k} = {v}" for k, v in settings.items())


def write_csv(rows: list[dict], probes: list[str], knobs: list[str], path: Path) -> None:
    columns = knobs + ["reference", "status", "seconds", "reduction_seconds", "setup_seconds", "solve_seconds",
                       "peak_memory_mb", "concurrent", "error"] + [f"{p}_{w}" for p in probes for w in ("max", "end")] \
        + ["peak_strain_energy", "error_message"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            e = r["errors"]
            w.writerow([r["settings"].get(k) for k in knobs] + [r["reference"], r["status"], r["seconds"],
                       r["reduction_seconds"], r["setup_seconds"], r["solve_seconds"], r["peak_memory_mb"],
                       r["concurrent"], r["error"]] + [e.get(p, {}).get(x, math.nan) for p in probes
                                                       for x in ("max", "end")]
                      + [e.get("peak_strain_energy", math.nan), r["error_message"]])


def markdown(rows: list[dict], probes: list[str], knobs: list[str], header: list[str], unit: str) -> list[str]:
    def num(x, fmt):
        return "" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, fmt)

    lines = header + ["", "| " + " | ".join(knobs) + f" | wall (s) | reduction (s) | solve (s) | memory (MB) | "
                      f"error ({unit}) | peak strain energy | concurrent | note |",
                      "|" + "---|" * len(knobs) + "---:|---:|---:|---:|---:|---:|---|---|"]
    for r in rows:
        note = "reference" if r["reference"] else r["error_message"] or "; ".join(r["warnings"])
        lines.append("| " + " | ".join(str(r["settings"].get(k)) for k in knobs) +
                     f" | {num(r['seconds'], '.3g')} | {num(r['reduction_seconds'], '.3g')} | "
                     f"{num(r['solve_seconds'], '.3g')} | {num(r['peak_memory_mb'], '.3g')} | "
                     f"{num(r['error'], '.2e')} | {num(r['errors'].get('peak_strain_energy'), '.2e')} | "
                     f"{'yes' if r['concurrent'] else ''} | {note} |")
    return lines


def plot(rows: list[dict], front: list[dict], knobs: list[str], tol: float | None, unit: str, path: Path) -> None:
    """Log-log error against wall time: marker by the first knob's value, colour by the second's."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r["status"] == "ok" and not r["reference"] and np.isfinite(r["error"])]
    markers, colours = "osD^v<>pXh*", plt.get_cmap("tab10")
    first = list(dict.fromkeys(r["settings"][knobs[0]] for r in ok))
    second = list(dict.fromkeys(r["settings"].get(knobs[1]) for r in ok)) if len(knobs) > 1 else [None]
    fig, ax = plt.subplots(figsize=(7, 5))
    floor = min((r["error"] for r in ok if r["error"] > 0), default=1e-16) / 10
    for r in ok:
        i, j = first.index(r["settings"][knobs[0]]), second.index(r["settings"].get(knobs[1]) if len(knobs) > 1 else None)
        ax.loglog(r["seconds"], max(r["error"], floor), markers[i % len(markers)], color=colours(j % 10), ms=7,
                  mfc="none" if r["concurrent"] else colours(j % 10))
    for i, v in enumerate(first):
        ax.plot([], [], markers[i % len(markers)], color="0.3", label=f"{knobs[0]} = {v}")
    for j, v in enumerate(second if len(knobs) > 1 else []):
        ax.plot([], [], "s", color=colours(j % 10), label=f"{knobs[1]} = {v}")
    if front:
        ax.step([r["seconds"] for r in front], [max(r["error"], floor) for r in front], "k--", where="post",
                lw=1, label="Pareto front")
    if tol is not None:
        ax.axhline(tol, color="r", lw=0.8, label=f"tolerance {tol:g}")
    ax.set_xlabel("wall time per point (s)")
    ax.set_ylabel(f"error against the reference ({unit})")
    ax.grid(True, which="both", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
