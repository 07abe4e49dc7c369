"""The one writer loop of ``shellbody run`` and ``shellbody cosim``: CSV rows written as the run
goes, VTU snapshots, a progress bar, the energy balance and constraint drift, a PNG and the summary.

A run is anything with ``name``, ``end``, ``columns``, ``units`` (column -> unit),
``probe_names`` and ``plotted`` (the columns to plot), ``snapshot_times``, ``output_every``,
``steps()`` yielding records with ``t`` and ``values``, ``deformed_bodies()``
(name, reduced body, R, A, q of each flexible body now) and ``summary()``
(its own entries of the summary); both :class:`shellbody.analysis.transient.Transient`
and :class:`shellbody.fmu.cosim_run.CosimRun` are.
"""
from __future__ import annotations

import time
import warnings
from pathlib import Path

from ..errors import SceneError, ShellbodyError, ShellbodyWarning
from .timeseries import TimeSeriesWriter, plot_timeseries


# On the double pendulum over 1 s the energy balance error is 4.4e-5, 7.1e-4 and 4.6e-3 of the peak
# energy at h = 1, 4 and 10 ms (final angle within 0.009 rad of h = 1 ms), and 0.19 at 50 ms over
# 0.1 s, where the angle is 10% off: an error of a few percent means the step does not resolve the motion
ENERGY_DRIFT_WARNING = 0.05


def write_run(run, out: Path, prefix: str = "", quiet: bool = False, plot: bool = True) -> dict:
    """Run ``run`` to its end, writing ``<out>/<prefix>timeseries.csv`` (and .png) and the snapshots
    ``<out>/<prefix><body>_t<time>.vtu``; returns the summary."""
    from tqdm import tqdm

    from .vtu import write_body_snapshot, write_collection

    csv_path = out / f"{prefix}timeseries.csv"
    snapshots = list(run.snapshot_times)
    final, drift, e_err, e_scale, n, last_t = {}, 0.0, 0.0, 0.0, 0, 0.0
    late: list[tuple[float, float]] = []   # snapshots written from a later step: (asked, written)
    written: dict[str, list[tuple[float, Path]]] = {}   # per body: the snapshot files and their states' times
    start = time.perf_counter()
    with TimeSeriesWriter(csv_path, run.columns) as csv_out, \
            tqdm(total=run.end, desc=run.name, unit="s", disable=quiet or None,
                 bar_format="{l_bar}{bar}| t = {n:.4g} of {total:.4g} s [{elapsed}<{remaining}]") as bar:
        try:
            for rec in run.steps():
                v = rec.values
                if n % run.output_every == 0 or rec.t >= run.end - 1e-12 * run.end:
                    csv_out.write(v)
                drift = max(drift, v["constraint_residual"])
                if v.get("energy_error") is not None:
                    e_err = max(e_err, abs(v["energy_error"]))
                    e_scale = max(e_scale, v["kinetic_energy"] + v["strain_energy"])
                while snapshots and rec.t >= snapshots[0] - 1e-12:
                    snap_t = snapshots.pop(0)
                    if rec.t - snap_t > 1e-9 * run.end:
                        late.append((snap_t, rec.t))
                    for name, red, R, A, q, loads in run.deformed_bodies():
                        file = write_body_snapshot(out / f"{prefix}{name}_t{snap_t:.4f}.vtu", red, R, A, q, loads)
                        written.setdefault(name, []).append((rec.t, file))
                        write_collection(out / f"{prefix}{name}_snapshots.pvd", written[name])
                final = {p: v[p] for p in run.probe_names}
                bar.update(rec.t - bar.n)
                n, last_t = n + 1, rec.t
        except ShellbodyError as exc:
            kept = f"results up to t = {last_t:.6g} are in {csv_path}" if n else "before its first record"
            raise SceneError(f"{run.name} stopped: {exc}; {kept}") from None
    seconds = time.perf_counter() - start
    if snapshots:
        warnings.warn(f"{run.name}: snapshot time(s) {', '.join(f'{t:g}' for t in snapshots)} lie after the run's "
                      f"end (t = {last_t:.6g}); no VTU file was written for them", ShellbodyWarning, stacklevel=2)
    if late:
        warnings.warn(f"{run.name}: no step ended at snapshot time(s) "
                      f"{', '.join(f'{a:g}' for a, _ in late)}; each was written from the first step after it "
                      f"(t = {', '.join(f'{b:.6g}' for _, b in late)}, the times in the .pvd collection)",
                      ShellbodyWarning, stacklevel=2)
    if plot:
        plot_timeseries(csv_path, run.plotted, out / f"{prefix}timeseries.png", run.name, run.units)
    energy_known = "energy_error" in run.columns
    energy_drift = (e_err / e_scale if e_scale > 0 else 0.0) if energy_known else None
    if energy_drift is not None and energy_drift > ENERGY_DRIFT_WARNING:
        warnings.warn(f"{run.name}: the energy balance error reached {energy_drift:.1%} of the peak kinetic + "
                      "strain energy; the step is too coarse for this motion (take a smaller step)", ShellbodyWarning,
                      stacklevel=2)
    return {"probes_final": final, "constraint_drift": drift, "energy_drift": energy_drift, "seconds": seconds,
            **run.summary()}
