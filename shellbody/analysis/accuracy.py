"""The settings a scene with an [accuracy] table leaves out, chosen to meet its tolerance.

- **Basis** (a body without ``basis``): Craig-Bampton where all of its interfaces are rigid,
  else free.  Measured on the double pendulum (docs/study.md): at equal cost Craig-Bampton is 5
  to 10 times more accurate in the joint angles, because its constraint modes carry the
  interface deformation a free basis lacks.
- **Modes** (a body without ``modes``): a frequency cutoff to start from, then checked like a
  mesh density.  The loads' and drives' bandwidth f_b (their largest RMS frequency over the
  run, :func:`load_bandwidth`) sets f_cut = CUTOFF_FACTOR f_b; the body starts with its
  free-free modes below f_cut, at least MIN_MODES.  The cutoff alone did not predict the
  truncation's error: on the four-bar (models/four_bar_accuracy.toml) it kept 2 Craig-Bampton
  modes, whose truncation moved the coupler's strain energy by 0.12% of its peak, and a request
  for 0.1% measured 0.121%.  So the modes left out are a refinement direction, MODES, beside N
  and M: a pilot at twice the modes gives their share, and they are doubled where it is the
  largest, or first where doubling them alone brings the estimate within its share (a few more
  modal coordinates cost far less than twice the cells).  The densities' shares do not go stale
  when the modes double: the response hardly depends on the modes (on the double pendulum 2, 5,
  10 and 20 Craig-Bampton modes agree to 1e-5 rad at equal step).
- **Mesh density** (a generated mesh without N): Richardson over pilot runs at the first, coarse
  step h0 = 1 / (STEPS_PER_PERIOD f_cut) (or the scene's step), one density at a time: N, and
  M where the scene leaves it out too.  On the current mesh each left-out density is doubled in
  a pilot; its share of the current mesh's error is d 2^k / (2^k - 1), d = max |p - p_doubled|
  over time and k its order: log2 of the ratio of its last two differences, kept within [1, 2]
  (1, the cautious end, before there are two).  Where the shares' sum is within MESH_SHARE of the
  tolerance, that mesh is chosen; else the density with the largest share is doubled, at most
  MAX_REFINEMENTS times.  The doubled mesh's pilot has then run, and its share along the doubled
  density is that finer run's Richardson error d / (2^k - 1): a mesh this share allows is chosen
  without a pilot beyond it (the finest and dearest of the pilots before), and only where that
  share must be refined again is it measured on the new mesh.  The other densities keep their
  shares from the coarser mesh until they could change the decision (the sum within MESH_SHARE, or
  theirs the largest), and are measured on the current mesh then: where the sum allows the mesh, a
  density refined before from the pilot with it halved, whose finer run is the current mesh (its
  Richardson error d / (2^k - 1), k as last observed along it), not the one with it doubled, the
  dearest pilot of all (on the double pendulum's 1e-4 request, M x 8 on 32 768 triangles: 18 s
  of reduction in a request of 76 s).  A pilot asked for twice is run once.  One density
  at a time, because a shell's cells need not refine alike: on the double pendulum
  (benchmarks/mesh_share.py) doubling N (around the arc) from 16 moves the angles by 1.4e-3 rad,
  doubling M (along the hinge) by 7.4e-5.  The mesh's share hardly depends on the step: doubling
  N from 8, 16 and 32 moves them by 5.2e-3, 1.4e-3, 3.7e-4 rad at h = 2.5 ms and by 5.8e-3,
  1.6e-3, 4.8e-4 with Radau at tolerance 1e-5, so pilots at h0 measure it cheaply.  A mesh the scene
  states (N, or a file) is kept and its error is not estimated; so is a stated M.  `cosim`
  measures the mesh's share with monolithic pilots where `run` can run the scene (no signal FMUs
  or connections): the same bodies and joints, so the same share and the same mesh as `run`
  chooses, at a fifth of a co-simulation pilot's cost; its step pilots are co-simulations.
- **Step** (a scene without [simulation] step), on that mesh, with what the mesh left of the
  tolerance: the step's budget b is BUDGET less the estimated share of the mesh and the modes (at
  least BUDGET - MESH_SHARE).  Where the scene states the mesh, whose share is not known,
  BUDGET - UNESTIMATED_MESH is held for it: b is UNESTIMATED_MESH less the modes' share, which
  then stops within MESH_SHARE less that reserve.  One budget for the two, not a fixed half
  each: a mesh just over half the tolerance would otherwise be doubled (the reductions and every
  later pilot on twice the cells) where a step a little finer costs less; on the double
  pendulum the shares sat at 0.503 (1e-3) and 0.52 (1e-4) of the tolerance, and each was
  doubled under halves.  Richardson from the pilots
  at h and h / 2 (h0 first): generalized-alpha is second order, so the finer pilot's error is
  e = max |p(h) - p(h/2)| / 3, and the step whose error is b of the tolerance is
  h* = (h/2) sqrt(b tol / e).  Where h* reaches the pair, h* >= h/2, the finer pilot is the
  result and the step its h/2 (no second integration at h*, which would cost more): `run` replays
  its states with every probe evaluated.  An FMU's steps cannot be replayed, so in `cosim` a step
  pilot records everything where the last pair predicts it within b (second order: the ratio
  at most 4 b), and the chosen one's files become the result's; where a lean pilot meets the
  tolerance, the result is one more run at h* within the pair.  An h* just below the pair, down to
  NEAR_PAIR h/2, is one more run too: were the error there first order instead of second, it would
  be 11% over the step's share b, and with the mesh's m still within the tolerance
  (m + 1.11 (BUDGET - m) <= 1), where a halving costs a pilot of
  twice the steps for a miss of a few percent (on the double pendulum's `cosim` at 1e-3 the pilot
  at 0.625 ms was estimated at 0.40 of the tolerance against 0.397 allowed).  Further below the
  pair the step is halved again (at most MAX_HALVINGS times), and so it is where a pilot of the
  pair had more than 1% of its macro steps split after an FMU discarded them: it did not run at its step, and its
  difference from the other understates the error (on the four-bar's `cosim`, 72 of the 116
  macro steps of 8.7 ms were split).  Extrapolating far below
  the pair is not safe: on the double pendulum
  generalized-alpha's error at t = 1 s falls by 2.9, 1.7 and 7.6 over the halvings from 1 ms, so a
  pair far above the step mispredicts it (by 3.5 times for 1e-4: 1.77e-4 measured against 5.0e-5
  predicted).
  The two estimates together stay within BUDGET of the tolerance (the rest for their own error).
- **Only what is asked**: the pilots record only the accuracy probes (no stress or other probe,
  no snapshots) and are written under ``pilots/``, except `cosim`'s step pilots predicted to be
  the result; the result has everything the scene asks for.
- **A body that need not be flexible** (its first pilot monolithic: `run`, and `cosim` where
  `run` can run the scene; not a body an accuracy probe needs flexible, such as its stress):
  where a body's peak strain energy over the first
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
from .build import angle_function, reduce_body
from .load_sampling import time_signals
from .probes import series_difference

CUTOFF_FACTOR = 5.0
MIN_MODES = 2
PROBE_MODES = 20          # free-free modes computed to count those below the cutoff
STEPS_PER_PERIOD = 20
BUDGET = 0.9             # of the tolerance, for the estimated errors of the mesh, the modes and the step together
MESH_SHARE = 0.6         # of the tolerance, the most the mesh and the modes may take
UNESTIMATED_MESH = 0.5   # of the tolerance, the step's and the modes' where the scene states the mesh
NEAR_PAIR = 0.9          # of the finer pilot's step, the smallest step chosen without halving again
MAX_HALVINGS = 6
MAX_REFINEMENTS = 7
SAMPLES = 4096
RIGID_FRACTION = 1e-3
FLEXIBLE_PROBES = ("strain_energy", "frame_deflection", "von_mises", "displacement")
MODES = "modes"           # the refinement direction of the left-out modes, beside the densities N and M
SPLIT = "split_macro_steps"   # a co-simulation's summary key, and a pilot's series': macro steps split after discards
SPLIT_SHARE = 0.01        # of a pilot's macro steps, the most that may be split for it to count as run at its step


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
    t = np.linspace(0.0, end, SAMPLES)
    series = [f(t) for _, f in time_signals(scene, drives=False)]
    series += [np.array([angle_function(j.angle)(s)[2] for s in t]) for j in scene.joints if j.angle is not None]
    bandwidth = 0.0
    for x in series:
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
    """Per probe, the finer run's estimated error max |p(h) - p(h/2)| / 3 over the coarse times
    (a second-order method)."""
    return {p: series_difference(coarse, fine, p) / 3 for p in probes}


def observed_order(previous: dict[str, float] | None, latest: dict[str, float]) -> dict[str, float]:
    """Per probe, the order log2(previous / latest difference) of three successive meshes, kept
    within [1, 2]; 1 without a previous difference."""
    if previous is None:
        return {p: 1.0 for p in latest}
    return {p: float(np.clip(np.log2(previous[p] / latest[p]), 1.0, 2.0)) if latest[p] > 0 and previous[p] > 0
            else 1.0 for p in latest}


def allowed(probe: str, fine: dict, scene: Scene) -> float:
    """The error the tolerance allows ``probe``, whose series is ``fine[probe]``."""
    return scene.accuracy.bound(float(np.abs(fine[probe]).max()))


def within(errors: dict[str, float], fine: dict, scene: Scene) -> float:
    """The largest ratio of estimated error to allowed error over the probes."""
    return max(_ratio(errors[p], allowed(p, fine, scene)) for p in scene.accuracy.probes)


def worst(errors: dict[str, float], fine: dict, scene: Scene) -> str:
    """The probe nearest its allowed error."""
    return max(scene.accuracy.probes, key=lambda p: _ratio(errors[p], allowed(p, fine, scene)))


def _ratio(error: float, allowed: float) -> float:
    """error / allowed; a probe that stays at zero (a relative tolerance of nothing) allows none."""
    return error / allowed if allowed > 0 else (0.0 if error == 0 else float("inf"))


def plan_bodies(scene: Scene, end: float) -> tuple[float, list[Choice]]:
    """The frequency cutoff and the bodies' choices (the scene is changed)."""
    cutoff = CUTOFF_FACTOR * load_bandwidth(scene, end)
    return cutoff, choose_bodies(scene, cutoff)


def stated_mesh_reserve(scene: Scene) -> float:
    """The share of the tolerance held for meshes the scene states (their error is not estimated):
    BUDGET - UNESTIMATED_MESH where no mesh density is left out, else none."""
    return 0.0 if "N" in refinement_directions(scene) else BUDGET - UNESTIMATED_MESH


def step_budget(scene: Scene, refinements: list[dict]) -> float:
    """The step's share of the tolerance: BUDGET less the estimated share of the mesh and the modes
    (the last of ``refinements``, :func:`choose_mesh`'s estimates) and the stated mesh's reserve;
    UNESTIMATED_MESH where the mesh is stated and the modes too."""
    return BUDGET - stated_mesh_reserve(scene) - (refinements[-1]["ratio"] if refinements else 0.0)


def split_too_often(series: dict) -> bool:
    """Whether more than SPLIT_SHARE of a pilot's macro steps were split after an FMU discarded them:
    then it did not run at its step.  A few do not change that: the double pendulum's 1e-4 `cosim`
    pilot at 78 us had only its last macro step (a sliver of 4.7 us) split, and taking it as split
    halved the step down to the limit and refused the request at an estimated 0.13 of the
    tolerance; on the four-bar 72 of 116 macro steps were split."""
    return series.get(SPLIT, 0) > SPLIT_SHARE * max(len(series["t"]) - 1, 1)


def choose_step(scene: Scene, h: float, coarse: dict, execute: Callable[[float, bool], dict],
                replayable: bool, budget: float) -> tuple[Choice, list[dict], float, bool]:
    """The step by Richardson (module docstring), from the pilot ``coarse`` at step h, for an
    estimated error within ``budget`` of the tolerance (:func:`step_budget`);
    ``execute(h, candidate)`` runs a pilot at step h and returns its series {"t": ..., probe: ...}.
    A candidate pilot can be the result: with ``replayable`` runs every pilot (its states are kept),
    else the one the last pair predicts within the budget (it records everything).  Where the pair
    that meets the tolerance ends in a candidate, the step is that pilot's, h/2, and it is the
    result; else the step is the predicted h* within the pair, for one more run.  Returns the
    choice, the estimates [{"step", "estimated_error", "ratio", "predicted_step", "candidate"}],
    the step, and whether the last pilot is the result."""
    probes, estimates, likely = scene.accuracy.probes, [], False
    for _ in range(MAX_HALVINGS):
        fine_step, candidate = h / 2, replayable or likely
        fine = execute(fine_step, candidate)
        errors = richardson_error(coarse, fine, probes)
        ratio = within(errors, fine, scene)
        predicted = min(h, fine_step * np.sqrt(budget / ratio)) if ratio > 0 else h
        # macro steps split after discards: the pilot did not run at its step, no Richardson pair
        split = split_too_often(coarse) or split_too_often(fine)
        estimates.append({"step": fine_step, "estimated_error": errors, "ratio": ratio, "predicted_step": predicted,
                          "candidate": candidate, "split": split})
        if predicted >= NEAR_PAIR * fine_step and not split:
            p = worst(errors, fine, scene)
            why = (f"Richardson: the pilots at {h:g} and {fine_step:g} s give {p} an estimated error of "
                   f"{errors[p]:.2e} at {fine_step:g} s, {budget * allowed(p, fine, scene):.2e} allowed (the "
                   f"step's {budget:.2g} of its tolerance); ")
            if candidate and predicted >= fine_step:
                return Choice("step", fine_step, why + "that pilot is the result (`run` replays its states with "
                                                       "every probe, `cosim`'s recorded everything): no second "
                                                       "integration"), estimates, fine_step, True
            return Choice("step", predicted, why + f"second order, {predicted:.3g} s leaves that"), \
                estimates, predicted, False
        # second order: the next pilot's error a quarter of this one's, within the budget or not
        h, coarse, likely = fine_step, fine, ratio <= 4 * budget
    raise SolveError(f"{scene.path}: [accuracy]: halving the step {MAX_HALVINGS} times, down to {h:g} s, left an "
                     f"estimated error of {ratio:.2g} times the tolerance; the pilots are written under pilots/")


def asks_flexibility(scene: Scene, name: str) -> bool:
    """Whether an accuracy probe needs body ``name`` flexible (its strain energy, stress, elastic
    displacement or deflection): then it cannot be rigid, and no run says otherwise."""
    return any(p.body == name and p.kind in FLEXIBLE_PROBES for p in scene.probes if p.name in scene.accuracy.probes)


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
    return max(_ratio(series_difference(a, b, p), allowed(p, a, scene)) for p in scene.accuracy.probes)


def refinement_directions(scene: Scene) -> list[str]:
    """What the pilots refine: the generator densities some body leaves out (N, and M where its
    generator has one), and MODES where a flexible body leaves its modes out."""
    left_out = [b for b in scene.bodies.values() if "mesh" not in b.stated]
    densities = (["N"] if left_out else []) + (["M"] if any("mesh.M" not in b.stated for b in left_out) else [])
    return densities + ([MODES] if any("modes" not in b.stated for b in scene.bodies.values()) else [])


def mesh_label(scales: dict[str, float]) -> str:
    return ", ".join(f"{d} x {v:g}" for d, v in scales.items())


def densities(scales: dict[str, float]) -> dict[str, float]:
    """The mesh's part of the refinement ``scales``: N and M."""
    return {d: v for d, v in scales.items() if d != MODES}


def scaled_modes(modes: int, scales: dict[str, float]) -> int:
    """A left-out mode count after the pilots' doublings of the modes (MODES in ``scales``)."""
    return int(round(modes * scales.get(MODES, 1.0)))


def refined_modes(choices: list[Choice], scales: dict[str, float]) -> list[Choice]:
    """The bodies' modes choices with the pilots' doublings of the modes (MODES in ``scales``)."""
    if scales.get(MODES, 1.0) == 1.0:
        return choices
    return [dataclasses.replace(c, value=scaled_modes(c.value, scales),
                                why=f"{c.why}; then doubled to {scaled_modes(c.value, scales)} by the pilots (their "
                                    "share of the error the largest, or doubling them enough; see mesh)")
            if c.setting.endswith(".modes") else c for c in choices]


def choose_static_mesh(scene: Scene, execute: Callable[[dict], dict]) -> tuple[Choice, list[dict], dict]:
    """The mesh of a static analysis that leaves its generated meshes' density out: every left-out
    density doubled together, solve after solve (``execute(scales)`` solves with the densities
    times ``scales`` and returns {"t": [0], probe: [value]}), until the last doubling's change d,
    the finer mesh's Richardson error at first order, d / (2^1 - 1), is within BUDGET of the
    tolerance; that finer mesh is chosen.  Together, not one density at a time as in
    :func:`choose_mesh`: on the Scordelis-Lo roof the densities interact (doubling N from x 4
    moves the deflection by 3.5e-4 at M x 2, while N x 4 with M x 32 is still 1.8e-3 from the
    converged 0.3022), so choose_mesh's shares summed to 2.35e-3 on N x 4, M x 2 where the error
    was 3.4e-3, and a 1% request met 1.14%.  First order,
    the cautious end, not the observed one: there the order of three successive meshes falls
    from 1.7 to 1.06 as they refine (the deflection at N x 1 to x 32 together: 0.286405,
    0.296785, 0.300032, 0.301130, 0.301668, 0.301925), so an early observed order estimated
    1.48e-3 where the error was 2.13e-3.  A static solve costs little, so the pilots may refine
    both densities whatever the shell needs.  A doubling of two densities counts as two of the
    MAX_REFINEMENTS, so the cells grow at most as much as in `run` (2^7 times the scene's).
    Returns the choice, the estimates and the scales."""
    densities = [d for d in refinement_directions(scene) if d != MODES]
    if not densities:
        return Choice("mesh", "as given", "the scene states it; its error is not estimated"), [], {}
    probes, estimates = scene.accuracy.probes, []
    scale = 1.0
    coarse = execute({})
    for _ in range(MAX_REFINEMENTS // len(densities)):
        scale *= 2
        fine = execute({d: scale for d in densities})
        errors = {p: series_difference(coarse, fine, p) for p in probes}
        ratio = within(errors, fine, scene)
        estimates.append({"mesh_scale": {d: scale for d in densities}, "estimated_error": errors, "ratio": ratio})
        if ratio <= BUDGET:
            p = worst(errors, fine, scene)
            label = mesh_label({d: scale for d in densities})
            return Choice("mesh", label, f"Richardson over static solves, {', '.join(densities)} doubled together: "
                                         f"{p} has an estimated error of {errors[p]:.2e} on {label} (the last "
                                         f"doubling's change, first order), within {BUDGET:g} of its tolerance"), \
                estimates, {d: scale for d in densities}
        coarse = fine
    raise SolveError(f"{scene.path}: [accuracy]: doubling the mesh {MAX_REFINEMENTS // len(densities)} times, to "
                     f"{mesh_label({d: scale for d in densities})}, left an estimated error of {ratio:.2g} times the "
                     "tolerance; state the mesh's N and M to go finer, or ask for a larger tolerance")


def choose_mesh(scene: Scene, h: float, coarse: dict | None,
                execute: Callable[[float, dict], dict]) -> tuple[Choice, list[dict], dict, dict]:
    """The mesh density and the modes by Richardson (module docstring) where a body leaves them out,
    from the pilot ``coarse`` at step h on the scene's mesh (None where the scene states every mesh
    and all modes); ``execute(h, scales)`` runs a pilot with the left-out densities and modes times
    ``scales`` ({"N": s, "M": s, MODES: s}).  Returns the mesh's choice, the estimates, the scales
    and the series of the chosen mesh's pilot."""
    directions = refinement_directions(scene)
    if not directions:
        return Choice("mesh", "as given", "the scene states it; its error is not estimated"), [], {}, coarse
    probes, estimates, refinements = scene.accuracy.probes, [], 0
    limit = MESH_SHARE - stated_mesh_reserve(scene)   # the modes' alone where the mesh is stated
    scales = {d: 1.0 for d in directions}
    previous: dict[str, dict | None] = {d: None for d in directions}
    shares, pilots, differences, orders, measured_on, predicted = {}, {}, {}, {}, {}, set()
    ran: dict[tuple, dict] = {tuple(sorted(scales.items())): coarse}

    def run(at: dict[str, float]) -> dict:   # a pilot; the same mesh and modes asked again are not rerun
        key = tuple(sorted(at.items()))
        if key not in ran:
            ran[key] = execute(h, at)
        return ran[key]

    def measure(d: str) -> None:   # the share of density d on the current mesh, by one pilot
        pilots[d] = run({**scales, d: 2 * scales[d]})
        differences[d] = {p: series_difference(coarse, pilots[d], p) for p in probes}
        orders[d] = observed_order(previous[d], differences[d])
        shares[d] = {p: differences[d][p] * 2 ** orders[d][p] / (2 ** orders[d][p] - 1) for p in probes}
        measured_on[d] = dict(scales)
        predicted.discard(d)

    def remeasure(d: str) -> None:   # a stale share of a refined d, from the pilot with d halved
        lower = run({**scales, d: scales[d] / 2})
        previous[d] = {p: series_difference(lower, coarse, p) for p in probes}
        shares[d] = {p: previous[d][p] / (2 ** orders[d][p] - 1) for p in probes}
        measured_on[d] = dict(scales)
        predicted.add(d)   # refining d further needs its pilot

    def doubled(d: str) -> dict[str, float]:   # its share once doubled: the finer run's d / (2^k - 1)
        return {p: differences[d][p] / (2 ** orders[d][p] - 1) for p in probes}

    for d in directions:
        measure(d)
    while True:
        errors = {p: sum(shares[d][p] for d in directions) for p in probes}
        ratio = within(errors, coarse, scene)
        largest = max(directions, key=lambda d: within(shares[d], coarse, scene))
        # measured on a coarser mesh (a share does not go stale with the modes: the response hardly
        # depends on them, module docstring)
        stale = [d for d in directions if densities(measured_on[d]) != densities(scales)]
        # doubling the modes costs a few modal coordinates, a density twice the cells: the modes
        # first where that alone brings the estimate within the limit
        target = largest
        if ratio > limit and MODES in directions and MODES not in stale + sorted(predicted):
            if within({p: errors[p] - shares[MODES][p] + doubled(MODES)[p] for p in probes}, coarse, scene) <= limit:
                target = MODES
        # a share that could change the decision is measured on this mesh first; a predicted one
        # stands where it allows the mesh, but refining further needs its pilot
        deciding = stale if ratio <= limit else [d for d in stale + sorted(predicted) if d == target]
        if deciding:
            for d in deciding:
                # where this mesh may be chosen, a refined density's stale share comes from the
                # coarser side: the pilot with d halved costs a fraction of the one with d doubled
                remeasure(d) if ratio <= limit and d in stale and scales[d] >= 2 else measure(d)
            continue
        estimates.append({"mesh_scale": dict(scales), "estimated_error": errors,
                          "shares": {d: dict(v) for d, v in shares.items()}, "predicted": sorted(predicted),
                          "ratio": ratio})
        if ratio <= limit:
            p = worst(errors, coarse, scene)
            parts = " + ".join(f"{shares[d][p]:.2e} along {d}" + (" (from the last doubling)" if d in predicted
                                                                        else "") for d in directions)
            stated = "" if densities(scales) else (f"the scene states it, its error not estimated "
                                                   f"({stated_mesh_reserve(scene):g} of the tolerance held for it); ")
            return Choice("mesh", mesh_label(densities(scales)) if densities(scales) else "as given",
                          f"{stated}Richardson at h = {h:g} s, {', '.join(directions)} doubled in a pilot each: "
                          f"{p} has an estimated error of {parts}, within {limit:g} of its tolerance (the step "
                          f"gets {BUDGET - MESH_SHARE + limit:g} less {ratio:.2f})"), \
                estimates, scales, coarse
        if refinements == MAX_REFINEMENTS:
            break
        # the doubled mesh's pilot has run: its share along the doubled direction is the finer
        # run's Richardson error, no pilot beyond it until that share must be refined
        scales, coarse = {**scales, target: 2 * scales[target]}, pilots[target]
        shares[target] = doubled(target)
        previous[target], measured_on[target] = differences[target], dict(scales)
        predicted.add(target)
        refinements += 1
    raise SolveError(f"{scene.path}: [accuracy]: refining the mesh {MAX_REFINEMENTS} times, to {mesh_label(scales)}, "
                     f"left an estimated error of {ratio:.2g} times the tolerance, more than the {limit:g} the "
                     "mesh and the modes may take; state the mesh's N and M to go finer (its error is then not "
                     "estimated), or ask for a larger tolerance; the pilots are written under pilots/")
