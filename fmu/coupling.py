"""The contract of a co-simulation coupling, and what every scheme shares.

A :class:`Coupling` joins the shell FMUs of a scene and the master's rigid
bodies through the scene's joints.  Its contract:

- ``step(H) -> CosimStep`` advances everything by one macro step H from ``t``,
  or raises :class:`.fmus.CouplingError` (an FMU refused the step) or
  SolveError (the scheme did not converge), leaving the bodies mid-step;
- ``snapshot()`` / ``restore(snap)`` / ``release(snap)`` save and roll back
  the whole system (time, master state, every FMU's state, the scheme's
  history), so a failed step can be retried (:mod:`.stepping`);
- ``probe(p)``, ``energies()``, ``applied_power()`` and ``frame_poses()`` read
  the state at ``t``; ``close()`` frees every FMU (after it, what calls an FMU raises
  :class:`.fmus.CouplingError`).

The schemes are the subclasses: :class:`.constraint_coupling.ConstraintCoupling`
(the multipliers solved by Newton every step) and
:class:`.penalty_coupling.PenaltyCoupling` (explicit spring-dampers).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis.build import scene_frame_loads, scene_joints
from ..dynamics.joints import FramePose
from ..errors import SceneError
from ..scene.model import Probe, Scene
from .builder import scene_fmu
from .fmus import I6, ShellFmu
from .master_bodies import MasterBodies
from .signals import SignalExchange
from .step_loads import LINEAR, MultiplierScheme, StepLoads, step_loads

# probes a co-simulation can evaluate; the others are refused when the run starts
PROBE_KINDS = ("joint_angle", "joint_rate", "frame_position", "frame_deflection", "strain_energy",
               "kinetic_energy", "potential_energy", "constraint_residual", "displacement", "von_mises")


VELOCITY_INDEX = {f"{k}{c}": 3 * i + j for i, k in enumerate("vw") for j, c in enumerate("xyz")}
ACCELERATION_INDEX = {f"{k}{c}": 3 * i + j for i, k in enumerate(("a", "alpha")) for j, c in enumerate("xyz")}


@dataclass
class CosimStep:
    t: float
    residual: float            # velocity-level residual of the joints at t (m/s, rad/s)
    position_residual: float   # position-level residual (m, rad)
    iterations: int
    jacobian_rebuilt: bool


def body_fmu_path(scene: Scene, body: str, modal_outputs: bool) -> Path:
    """A ready FMU named by the scene, or the body's FMU built into the cache."""
    return scene.bodies[body].fmu or scene_fmu(scene, body, modal_outputs)


class Coupling:
    """The co-simulation of a multibody scene whose flexible bodies are FMUs (the shared part)."""

    needs_rollback = True   # whether a step rolls the FMUs back (signal FMUs must then support it)

    def __init__(self, scene: Scene, substeps: int = 1):
        if not scene.joints:
            raise SceneError(f"{scene.path}: a co-simulation needs [[joints]] between its bodies")
        if scene.controllers:
            raise SceneError(f"{scene.path}: [[controllers]] are done by `shellbody run` only; in a co-simulation "
                             "give the controller as a signal FMU ([[fmus]] and [[connections]])")
        self.scene, self.t, self.substeps = scene, 0.0, substeps
        self._frames: tuple[list[int], object, dict] | None = None   # (FMU versions, master state, frame poses)
        self._angles: tuple[dict | None, dict] = (None, {})   # (frame poses, joint -> angle and rate there)
        self.first_retry: str | None = None   # why the first macro step that was retried as halves failed
        sim = scene.simulation
        self.snapshot_times = list(sim.snapshots)
        self.signals = SignalExchange(scene, self)   # refuses bad FMUs and connections before the bodies start
        # the scene's integrator settings, as `run` takes them: before, the FMUs kept their default rho_inf
        start = {"substeps": substeps, "rho_inf": float(sim.rho_inf),
                 **{f"g{c}": float(v) for c, v in zip("xyz", sim.gravity)}}
        self.fmus: dict[str, ShellFmu] = {}
        deflected = {p.body for p in scene.probes if p.kind == "frame_deflection"}
        try:
            for name, b in scene.bodies.items():
                # modal outputs (and the frame's pose) only where snapshots or deflection probes need them
                path = body_fmu_path(scene, name, bool(self.snapshot_times) or name in deflected)
                self.fmus[name] = ShellFmu(name, path, list(b.interfaces), start)
            self._rest = {name: self._rest_positions(name) for name in deflected if name in self.fmus}
        except BaseException:
            self.close()
            raise
        self.applied = scene_frame_loads(scene)
        self.master = MasterBodies(scene, substeps) if scene.rigid_bodies else None
        self.load_keys = [(n, i) for n, f in self.fmus.items() for i in f.interfaces] + \
            list(self.master.forces if self.master is not None else ())
        positions = {key: pose.p for key, (pose, _) in self.frame_poses().items()}
        self.joints, ground = scene_joints(scene, positions, self.signals.set_points)
        self.ground = {k: FramePose(p, A, I6) for k, (p, A) in ground.items()}
        self.m = sum(j.size for j in self.joints)
        self.reactions = np.zeros(self.m)   # the joint multipliers: their mean over the last step
        self.drive_work = 0.0   # work of the driven joints' drives since t = 0
        self.signals.start()

    def _rest_positions(self, body: str) -> dict[str, np.ndarray]:
        """The body's interface points in its floating frame, read at t = 0 (undeformed)."""
        state = self.fmus[body].frame_state()
        if state is None:
            raise SceneError(f"FMU '{body}' has no modal outputs and floating-frame pose, which a frame_deflection "
                             "probe needs (build it with --modal-outputs)")
        R, A, _ = state
        return {frame: A.T @ (pose.p - R) for frame, (pose, _) in self.fmus[body].poses().items()}

    # --- the scheme ----------------------------------------------------------------------------
    def step(self, H: float) -> CosimStep:
        raise NotImplementedError

    def _scheme_state(self) -> dict:
        """What the scheme keeps between steps (restored with the bodies)."""
        return {}

    def _set_scheme_state(self, state: dict) -> None:
        pass

    # --- kinematics and forces -----------------------------------------------------------------
    def frame_poses(self) -> dict[tuple[str, str], tuple[FramePose, np.ndarray]]:
        """Every frame's pose and velocity, gathered again only after a call that may change them
        (a record's probes ask for them one by one); not to be changed by the caller."""
        key = ([f.version for f in self.fmus.values()], self.master.state if self.master is not None else None)
        if self._frames is not None and self._frames[0] == key[0] and self._frames[1] is key[1]:
            return self._frames[2]
        poses = {(name, iface): value for name, f in self.fmus.items() for iface, value in f.poses().items()}
        if self.master is not None:
            poses.update(self.master.poses())
        self._frames = (*key, poses)
        return poses

    def _pose(self, poses, body, frame):
        if body is None:
            return self.ground[frame], np.zeros(6)
        return poses[(body, frame)]

    def constraint_values(self, poses, t):
        """g, gdot and the frame-level rows of every joint."""
        g, gd, rows = [], [], []
        for j in self.joints:
            (a, va), (b, vb) = self._pose(poses, j.body_a, j.frame_a), self._pose(poses, j.body_b, j.frame_b)
            gj, ra, rb, gt = j.frame_rows(a, b, t)   # every pose here has G = I6
            g.append(gj)
            gd.append(ra @ va + rb @ vb + gt)
            rows.append((j, ra, rb))
        return np.concatenate(g), np.concatenate(gd), rows

    @property
    def scheme(self) -> MultiplierScheme:
        """How the applied loads and the multipliers run over a macro step (:mod:`.step_loads`)."""
        return LINEAR

    def step_loads(self, rows, t: float, H: float, scheme: MultiplierScheme = LINEAR,
                   lam_start: np.ndarray | None = None) -> StepLoads:
        """Every frame's loads over [t, t + H] for the joint rows ``rows``, affine in the multipliers
        (:mod:`.step_loads`)."""
        return step_loads(self.load_keys, rows, self.m, self.applied, self.signals.loads, t, H, scheme, lam_start)

    def _add_drive_work(self, quadrature: tuple[np.ndarray, np.ndarray], nodal: np.ndarray, poses0, poses1,
                        H) -> None:
        """Work of the drives over the step from t: the integral of lambda . g_t (the constraint force
        -G^T lambda on the motion G v = -g_t) by ``quadrature`` (:meth:`.MultiplierScheme.quadrature`)
        of the multipliers' nodal values ``nodal`` (nodes, m), with g_t linear between the step's ends."""
        taus, weights = quadrature
        start = 0
        for j in self.joints:
            if j.kind == "driven":
                rows = slice(start, start + j.size)
                gt = [j.evaluate(*(self._pose(poses, body, frame)[0] for body, frame in
                                   ((j.body_a, j.frame_a), (j.body_b, j.frame_b))), time)[3]
                      for poses, time in ((poses0, self.t), (poses1, self.t + H))]
                lam = weights @ nodal[:, rows]   # (points, rows): each point's weighted multipliers
                self.drive_work += H * sum(float(l @ ((1 - tau) * gt[0] + tau * gt[1])) for tau, l in zip(taus, lam))
            start += j.size

    def _step_all(self, loads, H, saved=None) -> None:
        """Step every body over H under ``loads``, from ``saved`` (rolled back) or from where it is."""
        for name in self.fmus:
            self._step_fmu(name, loads, H, saved)
        if self.master is not None:
            self.master.step(self.t, H, loads, saved["rigid"] if saved is not None else None)

    def _step_fmu(self, name, loads, H, saved=None) -> None:
        f = self.fmus[name]
        if saved is not None:
            f.restore(saved["fmu"][name])
        f.set_loads({i: loads[(name, i)] for i in f.interfaces})
        f.step(self.t, H)

    def _save_bodies(self) -> dict:
        return {"fmu": {n: f.save() for n, f in self.fmus.items()},
                "rigid": self.master.state.copy() if self.master is not None else None}

    # --- rollback of the whole co-simulation -------------------------------------------------
    def snapshot(self) -> dict:
        """Everything a macro step changes: time, scheme history, signals, master state, every FMU's state."""
        return {"t": self.t, "scheme": self._scheme_state(), "reactions": self.reactions.copy(),
                "drive_work": self.drive_work,
                "signals": self.signals.save(), **self._save_bodies()}

    def restore(self, snap: dict) -> None:
        self.t, self.reactions, self.drive_work = snap["t"], snap["reactions"].copy(), snap["drive_work"]
        self._set_scheme_state(snap["scheme"])
        self.signals.restore(snap["signals"])
        if self.master is not None:
            self.master.state = snap["rigid"].copy()
        for n, state in snap["fmu"].items():
            self.fmus[n].restore(state)

    def release(self, snap: dict) -> None:
        for n, state in snap["fmu"].items():
            self.fmus[n].free(state)
        self.signals.release(snap["signals"])

    # --- what a run reads ------------------------------------------------------------------------
    def interface_kinematics(self) -> tuple[np.ndarray, np.ndarray]:
        """For step-size control: (k, 9) positions, velocities and angular velocities of every frame
        and of the master's rigid bodies (:meth:`.master_bodies.MasterBodies.marker_states`), and the
        signal outputs."""
        frames = [np.concatenate([pose.p, vel]) for pose, vel in self.frame_poses().values()]
        points = np.array(frames).reshape(-1, 9)
        if self.master is not None:
            points = np.vstack([points, self.master.marker_states()])
        return points, self.signals.output_values()

    def joint_angle_and_rate(self, name: str) -> tuple[float, float]:
        """A joint's angle and rate, once per state (a record's angle and rate probes ask for both)."""
        poses = self.frame_poses()
        if self._angles[0] is not poses:
            self._angles = (poses, {})
        known = self._angles[1]
        if name not in known:
            j = next(j for j in self.joints if j.name == name)
            (a, va), (b, vb) = self._pose(poses, j.body_a, j.frame_a), self._pose(poses, j.body_b, j.frame_b)
            known[name] = j.angle_and_rate(a, b, va, vb)
        return known[name]

    def joint_angle(self, name: str) -> float:
        return self.joint_angle_and_rate(name)[0]

    def joint_reaction(self, name: str) -> np.ndarray:
        """Force and torque (global) of the joint on its body a: its mean over the last macro step (the
        step's impulse over H), in the joint's directions at the step's end."""
        start = 0
        for j in self.joints:
            if j.name == name:
                _, _, rows = self.constraint_values(self.frame_poses(), self.t)
                ra = next(r for jj, r, _ in rows if jj is j)
                return -ra.T @ self.reactions[start:start + j.size]
            start += j.size
        raise KeyError(name)

    def frame_quantity(self, body: str, frame: str, what: str) -> float:
        """A frame's position (x, y, z), velocity (vx ... wz) or acceleration (ax ... alphaz), global axes."""
        if what.startswith("a") and body in self.fmus:
            return self.fmus[body].output(f"{frame}.{what}")
        if what.startswith("a"):
            return float(self.master.acceleration(body, frame)[ACCELERATION_INDEX[what]])
        pose, vel = self.frame_poses()[(body, frame)]
        return float(pose.p["xyz".index(what)] if len(what) == 1 else vel[VELOCITY_INDEX[what]])

    def probe(self, p: Probe, values: dict[str, float] | None = None) -> float:
        """A scene probe: joint angle or rate, frame position or deflection, energies, or an output of an
        FMU body (its strain energy, or a displacement or von Mises probe, ``probe.<name>``)."""
        if p.kind in ("joint_angle", "joint_rate"):
            return self.joint_angle_and_rate(p.joint)[p.kind == "joint_rate"]
        if p.kind == "frame_position":
            return float(self.frame_poses()[(p.body, p.frame)][0].p[p.component])
        if p.kind == "frame_deflection":
            return self.frame_deflection(p.body, p.frame)[p.component]
        if p.kind in ("kinetic_energy", "potential_energy", "constraint_residual"):
            return values[p.kind]
        return self.fmus[p.body].output("strain_energy" if p.kind == "strain_energy" else f"probe.{p.name}")

    def frame_deflection(self, body: str, frame: str) -> np.ndarray:
        """The elastic part of a frame's displacement, global axes: its position less that of the same
        point carried rigidly by the floating frame (zero on rigid bodies)."""
        if body not in self.fmus:
            return np.zeros(3)
        R, A, _ = self.fmus[body].frame_state()
        return self.fmus[body].poses()[frame][0].p - (R + A @ self._rest[body][frame])

    def energies(self) -> np.ndarray | None:
        """Kinetic, strain and gravity potential energy of all bodies; None if an FMU does not expose them."""
        parts = [f.energies() for f in self.fmus.values()]
        if any(e is None for e in parts):
            return None
        total = np.sum(parts, axis=0) if parts else np.zeros(3)
        if self.master is not None:
            total = total + self.master.energies()
        return total

    def applied_power(self) -> float:
        """Power of the applied and signal loads at the current state (the drives' work is
        :attr:`drive_work`; the other joint forces do no work)."""
        poses = self.frame_poses()
        power = sum(float(np.concatenate([load.force(self.t), load.torque(self.t)]) @ poses[(load.body, load.frame)][1])
                    for load in self.applied)
        return power + sum(float(value @ poses[key][1]) for key, value in self.signals.loads.items())

    def fmu_calls(self) -> int:
        return sum(f.calls for f in self.fmus.values()) + self.signals.calls()

    def close(self) -> None:
        """Terminate and free every FMU instance and remove its extracted files."""
        for f in self.fmus.values():
            f.close()
        self.signals.close()
