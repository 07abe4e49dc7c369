"""The settings a scene with an [accuracy] table leaves out, chosen to meet its tolerance.

- **Basis** (a body without ``basis``): Craig-Bampton where all of its interfaces are rigid,
  else free.  Measured on the double pendulum (docs/study.md): at equal cost Craig-Bampton is 5
  to 10 times more accurate in the joint angles, because its constraint modes carry the
  interface deformation a free basis lacks.
- **Modes** (a body without ``modes``): a frequency cutoff.  The loads' and drives' bandwidth
  f_b (their largest RMS frequency over the run, :func:`load_bandwidth`) sets
  f_cut = CUTOFF_FACTOR f_b; the body keeps its free-free modes below f_cut, at least
  MIN_MODES.  No second run is needed; on the double pendulum 2, 5, 10 and 20 Craig-Bampton
  modes agree to 1e-5 rad at equal step, so the modes are not where its error is.
- **Mesh density** (a generated mesh without N): Richardson at the first, coarse step h0 =
  1 / (STEPS_PER_PERIOD f_cut) (or the scene's step): the mesh refined by 2 in N and M (the
  generator's own N where the scene gives none) until the finer run's estimated error,
  max |p(m) - p(2m)| / 3 over time (second order in the element size), is within SAFETY of the
  tolerance, at most MAX_REFINEMENTS times.  A mesh the scene states is kept, and its error is
  not estimated.
- **Step** (a scene without [simulation] step), on that mesh: Richardson from the run at h0: runs at
  h0 / 2, h0 / 4, ... until the finer run of a pair has an estimated error max |p(h) - p(h/2)| / 3
  (generalized-alpha is second order) within SAFETY of every probe's tolerance, at most
  MAX_HALVINGS times.  With both shares within SAFETY, the two together stay within the
  tolerance.  The finer run of the last pair is the result: nothing is run twice.
- **A body that need not be flexible** (`run`): where a body's peak strain energy over the first
  run stays below RIGID_FRACTION of its peak kinetic energy, the same run with the body rigid
  (same mass and inertia, its interfaces as frames) is made; if the probes then change by less
  than the tolerance, one warning suggests ``kind = "rigid"`` with the measured saving.  The
  body is never switched.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from typing import Callable

from ..errors import SolveError
from ..scene.model import RigidBody, Scene
from .build import angle_function, reduce_body, time_function
from .probes import series_difference

CUTOFF_FACTOR = 5.0
MIN_MODES = 2
PROBE_MODES = 20          # free-free modes computed to count those below the cutoff
STEPS_PER_PERIOD = 20
SAFETY = 0.5
MAX_HALVINGS = 6
MAX_REFINEMENTS = 3
SAMPLES = 4096
RIGID_FRACTION = 1e-3
FLEXIBLE_PROBES = ("strain_energy", "frame_deflection", "von_mises", "displacement")


@dataclass(frozen=True)
class Choice:
    setting: str          # "step", or "<body>.modes" / "<body>.basis"
    value: object
    why: str

    def as_dict(self) -> dict:
        return {"setting": self.setting, "value": self.value, "why": self.why}


def load_bandwidth(scene: Scene, end: float) -> float:
    """The largest RMS frequency sqrt(mean(x'^2) / mean(x^2)) / 2 pi (Hz) of the loads, the drives'
    angular accelerations and the controllers' targets over [0, end]: a sine's frequency over
    whole periods, and close to it over part of one (an FFT's 99% bandwidth is not: a short run
    cannot resolve it); 1 / end where nothing varies."""
    signals = [time_function(v) for load in scene.frame_loads for v in load.value]
    signals += [(lambda t, f=angle_function(j.angle): f(t)[2]) for j in scene.joints if j.angle is not None]
    signals += [time_function(c.target) for c in scene.controllers]
    t = np.linspace(0.0, end, SAMPLES)
    bandwidth = 0.0
    for f in signals:
        x = np.array([f(s) for s in t])
        rate = np.gradient(x, t)
        if np.mean(x * x) > 0:
            bandwidth = max(bandwidth, float(np.sqrt(np.mean(rate * rate) / np.mean(x * x))) / (2 * np.pi))
    return bandwidth or 1.0 / end


def choose_bodies(scene: Scene, cutoff: float) -> list[Choice]:
    """Basis and modes of every flexible body that leaves them out (the scene is changed)."""
    choices = []
    for name, body in scene.bodies.items():
        changes = {}
        if "basis" not in body.stated:
            rigid = bool(body.interfaces) and all(i.kind == "rigid" for i in body.interfaces.values())
            changes["basis"] = "craig-bampton" if rigid else "free"
            choices.append(Choice(f"{name}.basis", changes["basis"],
                                  "all its interfaces are rigid: the constraint modes carry their deformation"
                                  if rigid else "not every interface is rigid (Craig-Bampton needs that)"))
        if "modes" not in body.stated:
            omega2 = reduce_body(body, min(PROBE_MODES, body.mesh.n_nodes - 7), "free").omega2
            below = int(np.sum(np.sqrt(np.maximum(omega2, 0)) / (2 * np.pi) < cutoff))
            changes["modes"] = max(MIN_MODES, below)
            choices.append(Choice(f"{name}.modes", changes["modes"],
                                  f"{below} free-free modes below the cutoff {cutoff:.3g} Hz ({CUTOFF_FACTOR:g} x the "
                                  f"loads' bandwidth), at least {MIN_MODES}"))
        if changes:
            scene.bodies[name] = dataclasses.replace(body, **changes)
    return choices


def first_step(cutoff: float, end: float) -> float:
    return min(1.0 / (STEPS_PER_PERIOD * cutoff), end / 20)


def richardson_error(coarse: dict, fine: dict, probes: list[str]) -> dict[str, float]:
    """Per probe, the finer run's estimated error: max |p(h) - p(h/2)| / 3 over the coarse times."""
    return {p: series_difference(coarse, fine, p) / 3 for p in probes}


def within(errors: dict[str, float], fine: dict, scene: Scene) -> float:
    """The largest ratio of estimated error to allowed error over the probes."""
    return max(_ratio(errors[p], scene.accuracy.bound(float(np.abs(fine[p]).max()))) for p in scene.accuracy.probes)


def _ratio(error: float, allowed: float) -> float:
    """error / allowed; a probe that stays at zero (a relative tolerance of nothing) allows none."""
    return error / allowed if allowed > 0 else (0.0 if error == 0 else float("inf"))


def plan_bodies(scene: Scene, end: float) -> tuple[float, list[Choice]]:
    """The frequency cutoff and the bodies' choices (the scene is changed)."""
    cutoff = CUTOFF_FACTOR * load_bandwidth(scene, end)
    return cutoff, choose_bodies(scene, cutoff)


def choose_step(scene: Scene, h: float, coarse: dict, execute: Callable[[float], dict]) -> tuple[Choice, list[dict]]:
    """The step by Richardson (module docstring), from the run ``coarse`` at step h; ``execute(h)``
    runs the scene at step h and returns its series {"t": ..., probe: ...}.  Returns the choice
    and the estimates [{"step", "estimated_error", "ratio"}]; the last run executed is the chosen."""
    probes, estimates = scene.accuracy.probes, []
    for _ in range(MAX_HALVINGS):
        fine = execute(h / 2)
        errors = richardson_error(coarse, fine, probes)
        ratio = within(errors, fine, scene)
        estimates.append({"step": h / 2, "estimated_error": errors, "ratio": ratio})
        if ratio <= SAFETY:
            worst = max(errors, key=errors.get)
            return Choice("step", h / 2, f"Richardson: the runs at {h:g} and {h / 2:g} s give {worst} an estimated "
                                          f"error of {errors[worst]:.2e} at {h / 2:g} s, within {SAFETY:g} of its "
                                          "tolerance"), estimates
        h, coarse = h / 2, fine
    raise SolveError(f"{scene.path}: [accuracy]: halving the step {MAX_HALVINGS} times, down to {h:g} s, left an "
                     f"estimated error of {ratio:.2g} times the tolerance; the run at {h:g} s is written")


def rigid_variant(scene: Scene, name: str, reduced) -> Scene:
    """The scene with flexible body ``name`` as a rigid body of its mass and inertia (about its
    centre of mass, global axes at t = 0) with its interfaces as frames; the probes that need its
    flexibility are left out."""
    inv = reduced.invariants
    frames = {k: reduced.origin + f.position for k, f in reduced.interfaces.items()}
    rigid = RigidBody(name, inv.mass, inv.J0.copy(), reduced.origin.copy(), frames)
    return dataclasses.replace(scene, bodies={k: b for k, b in scene.bodies.items() if k != name},
                               rigid_bodies={**scene.rigid_bodies, name: rigid},
                               probes=[p for p in scene.probes if not (p.body == name and p.kind in FLEXIBLE_PROBES)])


def probe_change(a: dict, b: dict, scene: Scene) -> float:
    """The largest ratio over the accuracy probes of max |a - b| over time to its allowed error."""
    acc = scene.accuracy
    return max(_ratio(series_difference(a, b, p), acc.bound(float(np.abs(a[p]).max()))) for p in acc.probes)


def choose_mesh(scene: Scene, h: float, coarse: dict,
                execute: Callable[[float, float], dict]) -> tuple[Choice, list[dict], float, dict]:
    """The mesh density by Richardson (module docstring) where a body leaves it out, from the run
    ``coarse`` at step h on the scene's mesh; ``execute(h, scale)`` runs with the generated meshes'
    N and M times ``scale``.  The mesh's share of the error hardly depends on the step (the run
    study: 780 against 3120 triangles differ by 2.4e-4 rad at h = 4 ms and 3.3e-4 at 0.25 ms), so
    this runs at the first, coarse step.  Returns the choice, the estimates, the scale and the
    series of the last run."""
    left_out = [n for n, b in scene.bodies.items() if "mesh" not in b.stated]
    if not left_out:
        return Choice("mesh", "as given", "the scene states it; its error is not estimated"), [], 1.0, coarse
    scale, estimates = 1.0, []
    for _ in range(MAX_REFINEMENTS):
        scale *= 2
        fine = execute(h, scale)
        errors = richardson_error(coarse, fine, scene.accuracy.probes)
        ratio = within(errors, fine, scene)
        estimates.append({"mesh_scale": scale, "estimated_error": errors, "ratio": ratio})
        if ratio <= SAFETY:
            worst = max(errors, key=errors.get)
            return Choice("mesh", scale, f"Richardson at h = {h:g} s: meshes x {scale / 2:g} and x {scale:g} give {worst} "
                                         f"an estimated error of {errors[worst]:.2e} on the finer, within {SAFETY:g} "
                                         f"of its tolerance (bodies {', '.join(left_out)})"), estimates, scale, fine
        coarse = fine
    raise SolveError(f"{scene.path}: [accuracy]: refining the mesh {MAX_REFINEMENTS} times, to {scale:g} x N, left an "
                     f"estimated error of {ratio:.2g} times the tolerance; the run on that mesh is written")
