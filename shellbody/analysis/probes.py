"""Evaluate scene probes on a solved body."""
from __future__ import annotations

import numpy as np

from ..scene.model import Probe
from .stress import SurfaceStress

REDUCE = {"mean": np.mean, "max": np.max, "min": np.min, "maxabs": lambda v: v[np.argmax(np.abs(v))]}


def evaluate_probe(probe: Probe, u: np.ndarray, energy: float, stress: SurfaceStress | None,
                   triangles: np.ndarray) -> float:
    if probe.kind == "strain_energy":
        return float(energy)
    if probe.kind == "displacement":
        nodal = u.reshape(-1, 6)[probe.nodes, 3:] if probe.rotation else u.reshape(-1, 6)[probe.nodes, :3]
        return float(REDUCE[probe.reduce](nodal @ probe.direction))
    corner = stress.corner_von_mises[probe.surface]
    if probe.nodes is None:
        return float(REDUCE[probe.reduce](corner.ravel()))
    at = np.isin(triangles, probe.nodes)
    return float(REDUCE[probe.reduce](corner[at]))
