"""The spin-up scene (models/spin_up.toml) run by :class:`.transient.Transient` and compared with
the rotating-beam reference (:mod:`.rotating_beam`): peak tip deflection, its time, residual
vibration."""
from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import SolveError
from ..scene.loader import load_scene, shipped_scene
from .rotating_beam import tip_deflection
from .transient import Transient

SPIN = (6.0, 15.0)   # final spin (rad/s) and spin-up time (s) of the scene's driven hub


def _summary(t: np.ndarray, v: np.ndarray, T_s: float) -> dict:
    k = int(np.argmax(np.abs(v)))
    after = v[t >= T_s]
    return {"peak": float(abs(v[k])), "peak_time": float(t[k]),
            "residual": float(np.ptp(after) / 2) if after.size else 0.0}


def compare_spin_up(stiffening: bool, end: float = 20.0, step: float = 0.01, frame: str | None = "hub",
                    stiffness_scale: float = 1.0) -> dict:
    """The scene's tip deflection in the hub frame against the beam's, both summarised; ``frame``:
    the strip's floating frame (None: mean axes), ``stiffness_scale`` multiplies Young's modulus."""
    scene = load_scene(shipped_scene("spin_up"))
    body = scene.bodies["strip"]
    material = dataclasses.replace(body.section.material, E=body.section.material.E * stiffness_scale)
    body = scene.bodies["strip"] = dataclasses.replace(body, geometric_stiffening=stiffening, frame=frame,
                                                       section=dataclasses.replace(body.section, material=material))
    E, rho, h = body.section.material.E, body.section.material.rho, body.section.thickness
    width, length = float(np.ptp(body.mesh.nodes[:, 1])), float(np.ptp(body.mesh.nodes[:, 0]))
    run = Transient(scene, end=end, step=step)
    times, v, failure = [], [], None
    try:
        for rec in run.steps():
            theta = run.built.system.joints[0].angle(rec.t)[0]
            # the tip relative to the hub, along the direction of rotation about y (-(sin, 0, cos) theta)
            v.append(-(rec.values["tip_x"] * np.sin(theta) + rec.values["tip_z"] * np.cos(theta)))
            times.append(rec.t)
    except SolveError as exc:   # a linear model spun above its softest frequency diverges, as the beam does
        failure = str(exc)
    t = np.array(times)
    reference = tip_deflection(length, E * width * h**3 / 12, rho * width * h, *SPIN, t, stiffening)
    return {"model": _summary(t, np.array(v), SPIN[1]), "reference": _summary(t, reference, SPIN[1]),
            "failure": failure, "end": float(t[-1])}
