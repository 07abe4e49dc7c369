"""Time integration of a multibody scene: probes, energy balance and constraint residual per step.

``Transient.steps()`` yields one :class:`StepRecord` per step, so callers can
write results as the run goes.  The energy balance error is
E(t) - E(0) - W_applied + W_damping - W_driven - W_geometric, with E = kinetic +
strain + gravity potential, W_geometric the work of stiffened bodies' geometric
stiffness forces, and the works integrated by the trapezoidal rule; it is zero for
an exact solution, driven or not.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..dynamics.generalized_alpha import GeneralizedAlpha, StepState, adaptive_step, next_stop, step_toward
from ..dynamics.measures import Measures, state_measures
from ..errors import SceneError, ShellbodyWarning, SolveError
from ..dynamics.redundancy import null_space
from ..reduction.validity import (ELASTIC_ROTATION_LIMIT, INERTIA_LIMIT, STIFFENING_LIMIT, inertia_left,
                                  inertia_warning, mode_peak_rotations, nodal_rotations, peak_rotation,
                                  rotation_warning, spin_warning, stiffening_missed, with_inertia_hint)
from ..scene.model import Probe, Scene, check_step_count
from .build import BuiltSystem, build_system
from .load_sampling import warn_if_step_misses_loads
from .modal_probes import body_modal_probes
from .probes import AngleUnwrap, column_units


MODAL_BLOCK_ENTRIES = 4_000_000   # modal probe values computed at once: about 32 MB
MAX_BLOCK = 128                   # steps a record may wait for its modal probes


def net(power: tuple[float, float, float, float]) -> float:
    applied, damping, driven, geometric = power
    return applied - damping + driven + geometric


@dataclass
class StepRecord:
    t: float
    state: StepState
    iterations: int
    values: dict[str, float]


class Transient:
    def __init__(self, scene: Scene, end: float | None = None, step: float | None = None,
                 modes: int | None = None, basis: str | None = None, integrator: str | None = None,
                 tolerance: float | None = None):
        sim = scene.simulation
        self.end = end if end is not None else sim.end
        self.h = step if step is not None else sim.step
        if self.end is None or self.h is None:
            raise SceneError(f"{scene.path}: a run needs [simulation] end and step, or --end and --step")
        if not (0 < self.h <= self.end < np.inf):
            raise SceneError(f"step {self.h} and end {self.end} must satisfy 0 < step <= end < inf")
        check_step_count(self.end, self.h, "step")
        self.rho_inf, self.adaptive = sim.rho_inf, sim.adaptive
        if self.rho_inf >= 1.0 and scene.joints:
            raise SceneError(f"{scene.path}: rho_inf = 1 (no numerical dissipation) is unstable with joints in this "
                             "index-3 scheme over long runs: on the double pendulum with the torque off the energy "
                             "held for 11 s, then rose by 4% and Newton failed at 12 s (docs/limits.md); use "
                             "rho_inf <= 0.95")
        self.tolerance = tolerance if tolerance is not None else sim.tolerance
        self.min_step = sim.min_step
        self.integrator = integrator or sim.integrator
        if self.integrator == "radau" and self.adaptive:
            raise SceneError(f"{scene.path}: [simulation] adaptive applies to the generalized-alpha integrator; "
                             "radau always controls its error by tolerance")
        if self.integrator != "radau":   # Radau's stages sample the loads where its error control puts them
            warn_if_step_misses_loads(scene, self.end, self.h, "step")
        self.scene = scene
        self.built: BuiltSystem = build_system(scene, modes, basis)
        if self.integrator == "radau":
            from ..dynamics.radau import RadauIntegrator   # SciPy's integrators only where asked for

            self.solver = RadauIntegrator(self.built.system, tol=self.tolerance)
        else:
            self.solver = GeneralizedAlpha(self.built.system, rho_inf=self.rho_inf)
        self.measures = state_measures(self.built.system)   # in C where the step is
        self.probes = list(scene.probes)
        self.modal = {m.name: m for name, red in self.built.reduced.items()
                      for m in body_modal_probes(scene.probes, name, red)}
        self.columns = ["t"] + [p.name for p in self.probes] + \
            ["kinetic_energy", "strain_energy", "potential_energy", "energy_error", "constraint_residual",
             "newton_iterations"]
        # what the run writer needs (:mod:`shellbody.output.run_writer`)
        self.name, self.units = scene.name, column_units(self.probes, scene.si_units)
        self.probe_names = [p.name for p in self.probes]
        self.plotted = self.probe_names + ["energy_error", "constraint_residual"]
        self.snapshot_times, self.output_every = list(sim.snapshots), sim.output_every
        self.state: StepState | None = None
        self.n_steps = 0
        # the nodal rotation DOFs of each flexible body's modes, for the elastic-rotation check
        self.rotations = {name: nodal_rotations(red.phi) for name, red in self.built.reduced.items()}
        self.rotation_bounds = {name: mode_peak_rotations(rot) for name, rot in self.rotations.items()}
        self.warned_rotation: set[str] = set()
        self.warned_spin: set[str] = set()
        self.softest = {name: self._held_frequency(name) for name in self.built.reduced}
        # bodies whose frame, on an interface, stiffens them with its acceleration (reduction.validity)
        self.accelerated = [i for i, b in enumerate(self.built.system.bodies) if b.geometric_accel.size]
        self.warned_inertia = False
        self.trajectory: list[tuple[StepState, int, float]] | None = None

    def replaying(self, trajectory: list[tuple[StepState, int, float]]) -> "Transient":
        """This run with its steps taken from ``trajectory``, the (state, Newton iterations, step) of
        an earlier run of the same system (a pilot that recorded fewer probes): ``steps()`` then
        evaluates every probe, energy and check on those states without integrating again."""
        self.trajectory = trajectory
        return self

    def deformed_bodies(self):
        """(name, reduced body, R, A, q, interface loads) of every flexible body at the last step."""
        system = self.built.system
        for name, red in self.built.reduced.items():
            b = self.state.bodies[system.index[name]]
            yield name, red, b.R, b.A, b.q, system.interface_loads(self.state.bodies, self.state.lam, self.state.t, name)

    def summary(self) -> dict:
        replayed = {"replayed": True} if self.trajectory is not None else {}   # a replay says so
        return {"steps": self.n_steps, "reduction_seconds": self.built.reduction_seconds, **replayed}

    def _probe(self, p: Probe, s: StepState, state_values: dict[str, float], measures: Measures) -> float:
        """A probe that is not modal; ``measures``: the system's :class:`.Measures` at s."""
        system = self.built.system
        if p.kind in ("joint_angle", "joint_rate"):
            phi, rate = measures.joint(p.joint)
            return phi if p.kind == "joint_angle" else rate
        if p.kind == "frame_position":
            return float(measures.frame_position(p.body, p.frame)[p.component])
        if p.kind == "frame_deflection":  # the elastic part of the frame's displacement, global axes
            i = system.index[p.body]
            frame = system.bodies[i].frames[p.frame]
            return float((s.bodies[i].A @ (frame.modal[:3] @ s.bodies[i].q))[p.component])
        if p.kind == "strain_energy":
            i = system.index[p.body]
            return system.bodies[i].strain_energy(s.bodies[i].q)
        return state_values[p.kind]  # kinetic_energy, potential_energy or constraint_residual

    def _check_elastic_rotation(self, s: StepState) -> None:
        system = self.built.system
        for name, rot in self.rotations.items():
            if name in self.warned_rotation:
                continue
            q = s.bodies[system.index[name]].q
            if self.rotation_bounds[name] @ np.abs(q) <= ELASTIC_ROTATION_LIMIT:
                continue   # the bound is far below the limit in ordinary runs, and costs no node
            theta = peak_rotation(rot, q)
            if theta > ELASTIC_ROTATION_LIMIT:
                self.warned_rotation.add(name)
                warnings.warn(rotation_warning(name, theta, s.t), ShellbodyWarning, stacklevel=2)

    def _held_frequency(self, name: str) -> float:
        """The body's softest frequency with its joints held (their constraint rows at t = 0 applied to
        its frames, the other side fixed): the frequency that centrifugal stiffening competes with."""
        system, states = self.built.system, self.built.states
        i = system.index[name]
        body = system.bodies[i]
        rows = []
        for j in system.joints:
            for side, frame in ((j.body_a, j.frame_a), (j.body_b, j.frame_b)):
                if side == name:
                    pose = system.pose(states, side, frame)
                    other = system.pose(states, j.body_b if side == j.body_a else j.body_a,
                                        j.frame_b if side == j.body_a else j.frame_a)
                    a, b = (pose, other) if side == j.body_a else (other, pose)
                    _, ra, rb, _ = j.evaluate(a, b, 0.0)
                    rows.append(ra if side == j.body_a else rb)
        if not self.built.reduced[name].n_modes:
            return np.inf
        free = float(np.sqrt(self.built.reduced[name].omega2.min()))
        if not rows:
            return free
        C = np.vstack(rows)   # (k, n_vel of the body): the joints' constraint directions on its velocities
        null = null_space(C)
        if null.shape[1] == 0:
            return free
        M = body.mass_matrix(states[i].A, states[i].q)
        K = np.diag(np.concatenate([np.zeros(6), body.omega2]))
        Mh, Kh = null.T @ M @ null, null.T @ K @ null
        values = np.linalg.eigvals(np.linalg.solve(Mh, Kh)).real
        elastic = values[values > 1e-9 * max(values.max(initial=0.0), 1.0)]
        return float(np.sqrt(elastic.min())) if elastic.size else free

    def _check_spin(self, s: StepState) -> None:
        system = self.built.system
        for name, red in self.built.reduced.items():
            if name in self.warned_spin or not red.n_modes or red.geometric_spin.size:
                continue
            spin = s.bodies[system.index[name]].v[3:6]
            spin2 = float(spin @ spin)
            if stiffening_missed(spin2, self.softest[name]) > STIFFENING_LIMIT:
                self.warned_spin.add(name)
                warnings.warn(spin_warning(name, np.sqrt(spin2), self.softest[name], s.t, held=True),
                              ShellbodyWarning, stacklevel=2)

    def _inertia_left(self, s: StepState, m: Measures | None = None) -> float:
        """:func:`.validity.inertia_left` of the system over the velocities its joints allow (``m``: the
        state's measures, whose configurations and joint rows it reuses)."""
        configs, rows = (m.configs, m.rows) if m is not None else (None, None)
        system = self.built.system
        M = system.mass(s.bodies, configs)
        P = np.zeros_like(M)
        for i in self.accelerated:
            span = slice(system.offsets[i], system.offsets[i + 1])
            P[span, span] = system.bodies[i].acceleration_inertia(s.bodies[i].A, s.bodies[i].q)
        if not system.n_constraints:
            return inertia_left(M, P)
        return inertia_left(M, P, null_space(system.constraints(s.bodies, s.t, configs, rows)[1]))

    def _accelerated_names(self) -> str:
        return ", ".join(f"body '{self.built.system.bodies[i].name}'" for i in self.accelerated)

    def _check_inertia(self, s: StepState, m: Measures) -> None:
        if not self.accelerated or self.warned_inertia:
            return
        left = self._inertia_left(s, m)   # a body with an attached frame's stiffening is measured in Python
        if left < INERTIA_LIMIT:
            self.warned_inertia = True
            warnings.warn(inertia_warning(self._accelerated_names(), left, s.t), ShellbodyWarning, stacklevel=2)

    def _failure_reason(self, reason: str, s: StepState) -> str:
        """Why Newton failed from s where a smaller step cannot help: a spin the model without
        stiffening cannot carry, or inertia the frame-acceleration stiffening has cancelled."""
        reason += self._spin_hint(s)
        if self.accelerated:
            left = self._inertia_left(s)
            if left < INERTIA_LIMIT:
                return with_inertia_hint(reason, self._accelerated_names(), left)
        return reason

    def _spin_hint(self, s: StepState) -> str:
        """Why a spinning body without geometric stiffening can make Newton fail: above its softest
        held frequency the spin softening -Omega^2 M outweighs the modal stiffness."""
        system = self.built.system
        fast = [name for name in self.warned_spin
                if float(np.sum(s.bodies[system.index[name]].v[3:6] ** 2)) > self.softest[name] ** 2]
        return "".join(f"; body '{name}' spins faster than its softest held mode ({self.softest[name]:.3g} rad/s), "
                       "so without geometric stiffening its linear model is unstable: set geometric_stiffening = true"
                       for name in fast)

    def _advance(self):
        """(state, work, step, energy in) from t = 0 to the end: generalized-alpha steps (work: Newton
        iterations), or Radau's states at every ``step`` (work: its internal steps since the last
        one); or the trajectory being replayed.  Energy in: the net work since the last state, where
        it is integrated over finer steps than the states' (Radau's own), else None."""
        if self.trajectory is not None:
            yield from ((s, its, h, None) for s, its, h in self.trajectory)
            return
        s = self.solver.start(0.0, self.built.states)
        yield s, 0, 0.0, None
        if self.integrator == "radau":
            yield from self._radau_states(s)
            return
        h_next = self.h
        while self.end - s.t > 1e-12 * self.end:
            try:
                if self.adaptive:
                    stop = next_stop(s.t, self.snapshot_times, self.end)
                    s, its, h, h_next = adaptive_step(self.solver, s, step_toward(s.t, stop, h_next),
                                                      self.tolerance, self.min_step, self.h)
                else:
                    h = step_toward(s.t, self.end, self.h)
                    s, its = self.solver.step(s, h)
            except SolveError as exc:
                raise SolveError(self._failure_reason(str(exc), s)) from None
            yield s, its, h, None

    def _radau_states(self, s: StepState):
        """Radau's states at every ``step``, with the net work between them integrated along its
        internal steps (:meth:`.RadauIntegrator.run`).  At the output steps' resolution the works
        missed what happened between them, and the energy balance measured the output step, not the
        integration: on the double pendulum, whose run is the same at any output step, 7.0e-5,
        4.9e-3 and 1.00 of the peak energy at output steps of 1 ms, 10 ms and 0.25 s."""
        count = int(np.ceil(self.end / self.h - 1e-9))
        times = np.minimum(self.h * np.arange(1, count + 1), self.end)
        done = 0
        try:
            for new, work in self.solver.run(s, times, power=lambda state: net(self.measures(state).power)):
                yield new, self.solver.steps - done, new.t - s.t, work
                s, done = new, self.solver.steps
        except SolveError as exc:
            raise SolveError(self._failure_reason(str(exc), s)) from None

    def steps(self):
        """One record a step, in blocks of steps where the scene has modal probes (:meth:`_released`);
        the records computed before a failure or an interrupt are yielded before it is raised."""
        pending: list[tuple[StepRecord, dict[str, np.ndarray], int]] = []
        try:
            yield from self._records(pending, self._modal_block())
        except (Exception, KeyboardInterrupt):
            yield from self._released(pending)
            raise
        yield from self._released(pending)

    def _modal_block(self) -> int:
        """Steps whose modal probes are evaluated together: about MODAL_BLOCK_ENTRIES values at once,
        at most MAX_BLOCK steps (1 without modal probes)."""
        rows = sum(m.rows for m in self.modal.values())
        return int(np.clip(MODAL_BLOCK_ENTRIES // max(rows, 1), 1, MAX_BLOCK)) if rows else 1

    def _released(self, pending: list):
        """The pending records with their modal probes evaluated, one matrix product a probe."""
        for name, probe in self.modal.items():
            if pending:
                got = probe.values(np.array([inputs[name] for _, inputs, _ in pending]))
                for (rec, _, _), v in zip(pending, got):
                    rec.values[name] = float(v)
        for rec, _, n in pending:
            self.state, self.n_steps = rec.state, n
            yield rec
        pending.clear()

    def _records(self, pending: list, block: int):
        system = self.built.system
        e0 = work = 0.0
        power = None
        unwrap = AngleUnwrap()
        for n, (s, its, h, energy_in) in enumerate(self._advance()):
            m = self.measures(s)
            if n:
                work += 0.5 * h * (net(power) + net(m.power)) if energy_in is None else energy_in
            power = m.power
            energy = m.kinetic + m.strain + m.potential
            if not n:
                e0 = energy
            values = dict(kinetic_energy=m.kinetic, strain_energy=m.strain, potential_energy=m.potential,
                          energy_error=energy - e0 - work, constraint_residual=m.residual,
                          newton_iterations=float(its), t=s.t)
            inputs = {}
            for p in self.probes:
                if p.name in self.modal:   # displacement or von Mises, from q and the interface loads
                    inputs[p.name] = np.concatenate([s.bodies[system.index[p.body]].q, m.interface_loads(p.body)])
                    values[p.name] = np.nan   # evaluated with its block of steps
                    continue
                v = self._probe(p, s, values, m)
                values[p.name] = unwrap(p.name, v) if p.kind == "joint_angle" else v
            self._check_elastic_rotation(s)
            self._check_spin(s)
            self._check_inertia(s, m)
            pending.append((StepRecord(s.t, s, its, values), inputs, n))
            if len(pending) >= block:
                yield from self._released(pending)
