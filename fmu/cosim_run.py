"""A co-simulation run of a scene: settings checked before anything starts, then
``CosimRun.steps()`` yields one record per macro step, as ``Transient.steps()`` does.

The energy balance error is E(t) - E(0) - W, with E = kinetic + strain +
gravity potential of all bodies and W the work of the applied and signal loads
(trapezoidal rule); joint forces do no work.  It needs energy outputs from every
shell FMU (built FMUs have them; a ready FMU may not, and then it is left out).
"""
from __future__ import annotations

import warnings

from dataclasses import dataclass

import numpy as np

from ..analysis.accuracy import SPLIT, Choice
from ..analysis.build import reduce_scene_body
from ..analysis.load_sampling import warn_if_step_misses_loads
from ..analysis.probes import AngleUnwrap, column_units
from ..dynamics.generalized_alpha import next_stop, step_toward
from ..errors import SceneError, ShellbodyWarning
from ..scene.model import Scene, check_step_count
from .constraint_coupling import NEWTON_TOLERANCE, ConstraintCoupling
from .coupling import PROBE_KINDS, Coupling, CosimStep
from .penalty_coupling import PenaltyCoupling
from .stepping import StepControl, adaptive_advance, advance
from .variables import MAX_SUBSTEPS

COUPLINGS = {"constraint": ConstraintCoupling, "penalty": PenaltyCoupling}
ENERGY_PROBES = ("kinetic_energy", "potential_energy")
# The constraint coupling's Newton tolerance per unit of an [accuracy] tolerance (docs/cosim.md): at the
# default 1e-4 where Newton stops moved the double pendulum's angles by up to 6.4e-4 rad with round-off
# alone, so pilots 1e-3 rad apart could not be told apart (the request refined its mesh 7 times and
# gave up); at 1e-6 the same request chose the mesh `run` chooses and measured 3.9e-4 rad
ACCURACY_NEWTON_SHARE = 1e-3


def accuracy_coupling_tolerance(scene: Scene) -> Choice:
    """The constraint coupling's Newton tolerance for a scene that asks for an accuracy: the
    default, or ACCURACY_NEWTON_SHARE of the accuracy tolerance (of the relative share for a relative
    one) where that is smaller."""
    acc = scene.accuracy
    share = acc.tolerance if acc.tolerance is not None else acc.relative
    tol = min(NEWTON_TOLERANCE, ACCURACY_NEWTON_SHARE * share)
    return Choice("coupling_tolerance", tol, f"{ACCURACY_NEWTON_SHARE:g} of the accuracy tolerance, at most the "
                                             f"default {NEWTON_TOLERANCE:g}: where Newton stops must not move the "
                                             "probes by more than the pilots need to resolve")


@dataclass
class CosimRecord:
    t: float
    steps: list[CosimStep]     # the macro steps taken since the last record (more than one after a retry)
    values: dict[str, float]


def _check_positive(name: str, value, integer: bool = False) -> None:
    ok = isinstance(value, (int, np.integer)) if integer else isinstance(value, (int, float))
    if not ok or not (0 < value < np.inf):
        raise SceneError(f"{name} must be {'an integer >= 1' if integer else 'a finite number > 0'}, got {value}")


# A rigid body lighter than this fraction of a flexible body it is jointed to follows that body's
# vibration, which one integration step per macro step does not resolve: the double pendulum's
# plate at density x 1e-3 ended 0.54 rad off `run` (h = 1e-4) over 1 s at H = 1 ms with one
# substep, 0.0058 rad with 4 and 0.0053 with 10 (docs/limits.md)
LIGHT_BODY_RATIO, LIGHT_BODY_SUBSTEPS = 1e-2, 4


def light_body_substeps(scene: Scene, substeps: int | None) -> int:
    """``substeps``, or by default 1, or LIGHT_BODY_SUBSTEPS where a rigid body is light against a
    flexible body it is jointed to (said in a warning); a light body with 1 substep asked is warned."""
    flexible = {name: b.mass for name, b in scene.bodies.items()}
    light = [(r, f, scene.rigid_bodies[r].mass / flexible[f]) for j in scene.joints
             for r, f in ((j.body_a, j.body_b), (j.body_b, j.body_a))
             if r in scene.rigid_bodies and f in flexible and scene.rigid_bodies[r].mass < LIGHT_BODY_RATIO * flexible[f]]
    if not light or (substeps is not None and substeps > 1):
        return 1 if substeps is None else substeps
    r, f, ratio = light[0]
    if substeps is None:
        warnings.warn(f"rigid body '{r}' weighs {ratio:.1e} of the flexible body '{f}' it is jointed to: using "
                      f"{LIGHT_BODY_SUBSTEPS} substeps per macro step, which a light body needs to follow the "
                      "flexible body's vibration (--substeps sets another number)", ShellbodyWarning, stacklevel=3)
        return LIGHT_BODY_SUBSTEPS
    warnings.warn(f"rigid body '{r}' weighs {ratio:.1e} of the flexible body '{f}' it is jointed to: with one substep "
                  "per macro step it does not follow the flexible body's vibration and the result is degraded "
                  f"(use --substeps {LIGHT_BODY_SUBSTEPS} or more)", ShellbodyWarning, stacklevel=3)
    return substeps


class CosimRun:
    """The co-simulation of ``scene`` from t = 0 to ``end`` with macro steps of ``macro_step``
    (the largest step when ``adaptive``), by the coupling scheme ``coupling`` of :data:`COUPLINGS`;
    ``coupling_tolerance``: the constraint coupling's Newton tolerance (its default where None)."""

    def __init__(self, scene: Scene, end: float | None = None, macro_step: float | None = None,
                 coupling: str = "constraint", substeps: int | None = None, adaptive: bool | None = None,
                 tolerance: float | None = None, coupling_tolerance: float | None = None, **options):
        sim = scene.simulation
        self.scene, self.name = scene, f"{scene.name} (cosim)"
        self.end = sim.end if end is None else end
        self.H = sim.step if macro_step is None else macro_step
        if self.end is None or self.H is None:
            raise SceneError(f"{scene.path}: cosim needs an end time and a macro step: give [simulation] end and "
                             "step, or --end and --macro-step")
        _check_positive("the end time", self.end)
        _check_positive("the macro step", self.H)
        substeps = light_body_substeps(scene, substeps)
        _check_positive("substeps", substeps, integer=True)
        if substeps > MAX_SUBSTEPS:
            raise SceneError(f"substeps must be at most {MAX_SUBSTEPS} (the FMUs' limit), got {substeps}")
        if self.H > self.end:
            raise SceneError(f"the macro step {self.H} must not exceed the end time {self.end}")
        check_step_count(self.end, self.H, "macro step")
        if coupling not in COUPLINGS:
            raise SceneError(f"unknown coupling '{coupling}' (couplings: {sorted(COUPLINGS)})")
        if coupling_tolerance is not None:
            if coupling != "constraint":
                raise SceneError(f"the coupling tolerance (--coupling-tolerance) is the constraint coupling's Newton "
                                 f"tolerance: the {coupling} coupling has no iteration")
            options["tol"] = coupling_tolerance
        adaptive = sim.adaptive if adaptive is None else adaptive
        tolerance = sim.tolerance if tolerance is None else tolerance
        if adaptive:
            _check_positive("the adaptive tolerance", tolerance)
        unsupported = [p for p in scene.probes if p.kind not in PROBE_KINDS]
        if unsupported:
            raise SceneError(f"{scene.path}: probe '{unsupported[0].name}' of type '{unsupported[0].kind}' cannot be "
                             f"evaluated in a co-simulation (types: {list(PROBE_KINDS)})")
        self.control = StepControl(tolerance, self.H, sim.min_step) if adaptive else None
        self.coupling: Coupling = COUPLINGS[coupling](scene, substeps=substeps, **options)
        try:
            if adaptive:
                self.coupling.signals.require(rollback=True, variable_steps=True, why="adaptive macro steps")
                fixed = [n for n, f in self.coupling.fmus.items() if not f.variable_steps]
                if fixed:
                    raise SceneError(f"{scene.path}: FMU '{fixed[0]}' cannot handle a variable communication step, "
                                     "which adaptive macro steps need")
            self.e0 = self.coupling.energies()
            if self.e0 is None and any(p.kind in ENERGY_PROBES for p in scene.probes):
                raise SceneError(f"{scene.path}: an energy probe needs energy outputs from every shell FMU, and a "
                                 "ready FMU of this scene has none (build it with --energies)")
            warn_if_step_misses_loads(scene, self.end, self.H, "macro step", self.coupling.scheme.nodes)
        except BaseException:
            self.coupling.close()
            raise
        self.probes = list(scene.probes)
        self.probe_names = [p.name for p in self.probes]
        energy = ["kinetic_energy", "strain_energy", "potential_energy", "energy_error"] if self.e0 is not None else []
        self.columns = ["t"] + self.probe_names + energy + ["macro_step", "constraint_residual", "velocity_residual",
                                                            "iterations", "fmu_calls"] + self.coupling.signals.columns()
        self.units = column_units(self.probes, self.scene.si_units)
        self.plotted = self.probe_names + ["constraint_residual"]
        self.snapshot_times, self.output_every = list(scene.simulation.snapshots), 1
        self._reduced = {}
        self.macro_steps = 0
        self.split_steps = 0   # fixed macro steps that discards split into smaller ones

    def steps(self):
        """Records at t = 0 and after every accepted macro step; the FMUs are closed at the end."""
        co = self.coupling
        unwrap = AngleUnwrap()
        work, power, drive_work = 0.0, co.applied_power(), 0.0
        try:
            yield CosimRecord(0.0, [], self._values(None, 0.0, work, unwrap))
            H_next = self.H
            while co.t < self.end - 1e-12 * self.end:
                t_before = co.t
                if self.control is not None:   # steps end on the snapshots and the end, off the dyadic sizes
                    H = step_toward(co.t, next_stop(co.t, self.snapshot_times, self.end), H_next)
                    steps, H_next = adaptive_advance(co, H, self.control, exact=H != H_next)
                else:
                    steps = advance(co, step_toward(co.t, self.end, self.H))
                    self.split_steps += len(steps) > 1
                self.macro_steps += len(steps)
                new_power = co.applied_power()
                work += 0.5 * (co.t - t_before) * (power + new_power) + co.drive_work - drive_work
                drive_work = co.drive_work
                power = new_power
                yield CosimRecord(co.t, steps, self._values(steps, co.t - t_before, work, unwrap))
        finally:
            co.close()

    def _values(self, steps: list[CosimStep] | None, taken: float, work: float, unwrap: AngleUnwrap) -> dict:
        co = self.coupling
        v = {"t": co.t, "macro_step": taken, "fmu_calls": float(co.fmu_calls()),
             "constraint_residual": max((s.position_residual for s in steps), default=0.0) if steps else 0.0,
             "velocity_residual": steps[-1].residual if steps else 0.0,
             "iterations": float(sum(s.iterations for s in steps)) if steps else 0.0}
        if self.e0 is not None:
            e = co.energies()
            v.update(kinetic_energy=e[0], strain_energy=e[1], potential_energy=e[2],
                     energy_error=float(e.sum() - self.e0.sum() - work))
        for p in self.probes:
            x = co.probe(p, v)
            v[p.name] = unwrap(p.name, x) if p.kind == "joint_angle" else x
        v.update(co.signals.values())
        return v

    def deformed_bodies(self):
        """(name, reduced body, R, A, q, interface loads) of every shell FMU that outputs its floating
        frame and modes."""
        for name, fmu in self.coupling.fmus.items():
            state = fmu.frame_state()   # None for a ready FMU without these outputs
            if state is not None:
                if name not in self._reduced:   # from the cache, once per body
                    self._reduced[name] = reduce_scene_body(self.scene, name)
                yield (name, self._reduced[name], *state, fmu.end_loads(state[1]))

    def summary(self) -> dict:
        if self.split_steps:
            warnings.warn(f"{self.split_steps} macro steps of {self.H:g} s were split into smaller ones after an FMU "
                          f"discarded them (the first: {self.coupling.first_retry}); a smaller --macro-step avoids the "
                          "retries", ShellbodyWarning, stacklevel=2)
        return {"macro_steps": self.macro_steps, SPLIT: self.split_steps,
                "fmu_calls": self.coupling.fmu_calls()}
