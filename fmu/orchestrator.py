"""Constraint-coupled co-simulation: shell FMUs (through fmpy) and master-side rigid bodies,
joined by the joint constraint equations of the scene.

Each macro step H solves for Lagrange multipliers lambda, linear over the
step with both end values unknown, such that the joints hold at the step's
end at position and velocity level, g(t+H) = 0 and gdot(t+H) = 0 (the
variant that FMI-NOTES.md measured stable and fourth order; holding lambda
constant with gdot + (2/H) g = 0 was measured here 1.5e-3 rad off after
0.2 s on the double pendulum).  The FMUs take the force rates as the inputs
<iface>.dFx ... dMz.  For a trial lambda every FMU is rolled back to the start of the
step (getFMUstate / setFMUstate), given the joint forces -C^T lambda on its
interface frames as inputs and stepped; the master steps the rigid bodies
with the same forces.  The Jacobian d r / d lambda is assembled every
iteration from each body's interface response (its interface kinematics
against its interface loads over the step, kept in the body's own axes so it
follows the body's rotation; :mod:`.interface_jacobian`).  The responses are
measured by finite differences with rollback of one body at a time, once per
macro-step size (the fixed H, the halves after a discarded step, the dyadic
sizes of adaptive steps; from the interface mobility instead where an FMU
provides directional derivatives), updated by Broyden's formula body by body
after every Newton iteration, and measured again (at most once per step)
when an iteration fails to halve the residual (docs/cosim.md).
The predictor extrapolates the pair (lambda_start, lambda_end) from the
last steps of the same size.  Newton stops when the residual
[g/H; gdot] is below ``tol`` (default 1e-4 m/s, or rad/s on rotation rows; 1e-6 cost 50% more
doSteps for the same joint-angle error, docs/cosim.md), so the
joints hold to about tol * H per step without accumulating.
"""
from __future__ import annotations

import hashlib
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from ..dynamics.build import _axes, _angle_function
from ..dynamics.flexible_body import FloatingBody
from ..dynamics.generalized_alpha import GeneralizedAlpha
from ..dynamics.joints import FramePose, Joint
from ..dynamics.system import BodyState, FrameLoad, MultibodySystem
from ..errors import SceneError, ShellbodyError, SolveError
from ..scene.model import Scene
from .builder import build_fmu
from .interface_jacobian import FD_STEP, InterfaceJacobian, response_from_mobility, step_geometry

AXES = "xyz"
I6 = np.eye(6)
PREDICTOR_ORDER = 2
REBUILD_RATIO = 0.5   # rebuild the Jacobian when a Newton iteration fails to halve the residual
PREDICTOR_WEIGHTS = {1: (1.0,), 2: (2.0, -1.0), 3: (3.0, -3.0, 1.0)}   # polynomial extrapolation by one step
COSIM_PROBE_KINDS = ("joint_angle", "joint_rate", "frame_position", "strain_energy", "displacement", "von_mises")


def fmu_cache() -> Path:
    return Path(os.environ.get("SHELLBODY_CACHE", Path.home() / ".cache" / "shellbody")) / "fmu"


def quaternion_matrix(q) -> np.ndarray:
    w, x, y, z = np.asarray(q) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


class SteppedFmu:
    """An FMU instance the master steps: doStep failures become CouplingErrors naming the FMU,
    the time and the status; ``close`` terminates and frees it, unless it failed fatally."""

    name: str
    fmu: FMU2Slave
    calls: int = 0
    fatal: bool = False

    def step(self, t: float, H: float) -> None:
        self.calls += 1
        try:
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=H)
        except FMICallException as exc:
            kind = {2: "discard", 3: "error"}.get(exc.status, "fatal")
            self.fatal = kind == "fatal"
            raise CouplingError(kind, f"FMU '{self.name}' returned fmi2{kind.capitalize()} at t = {t:.6g} "
                                      f"(H = {H:g})") from None

    def close(self) -> None:
        if self.fatal:
            # left alone: pythonfmu has already released the instance's Python object when it
            # reported fmi2Fatal, and freeing it again corrupted the host's heap (measured)
            return
        try:
            self.fmu.terminate()
        except FMICallException:   # an FMU in error may refuse to terminate; it is freed all the same
            pass
        self.fmu.freeInstance()


class FmuBody(SteppedFmu):
    """One shell FMU driven step by step through fmpy's FMU2Slave."""

    def __init__(self, name: str, path: Path, substeps: int, interfaces: list[str], gravity=(0.0, 0.0, 0.0)):
        self.name, self.interfaces = name, interfaces
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.inputs = [self.vr[f"{i}.{c}"] for i in interfaces
                       for c in ("Fx", "Fy", "Fz", "Mx", "My", "Mz", "dFx", "dFy", "dFz", "dMx", "dMy", "dMz")]
        self.kin = [self.vr[f"{i}.{k}"] for i in interfaces for k in
                    ("x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz")]
        self.directional = bool(md.coSimulation.providesDirectionalDerivative)
        names = ("kinetic_energy", "strain_energy", "potential_energy")
        self.energy_refs = [self.vr[n] for n in names] if all(n in self.vr for n in names) else None
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.setInteger([self.vr["substeps"]], [substeps])
        self.fmu.setReal([self.vr["gx"], self.vr["gy"], self.vr["gz"]], [float(v) for v in gravity])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def set_loads(self, loads: dict[str, np.ndarray]) -> None:
        self.fmu.setReal(self.inputs, [float(v) for i in self.interfaces for v in loads[i]])

    def poses(self) -> dict[str, tuple[FramePose, np.ndarray]]:
        vals = np.array(self.fmu.getReal(self.kin)).reshape(len(self.interfaces), 13)
        return {i: (FramePose(v[:3], quaternion_matrix(v[3:7]), I6), v[7:13]) for i, v in zip(self.interfaces, vals)}

    def mobility(self, frames: list[str]) -> np.ndarray:
        """d[a; alpha]/d[F; M] of the given interface frames (6n x 6n), by fmi2GetDirectionalDerivative."""
        acc = [self.vr[f"{i}.{k}{c}"] for i in frames for k in ("a", "alpha") for c in AXES]
        loads = [self.vr[f"{i}.{k}{c}"] for i in frames for k in ("F", "M") for c in AXES]
        return np.column_stack([self.fmu.getDirectionalDerivative(acc, [k], [1.0]) for k in loads])

    def frame_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The floating frame's origin and orientation and the modal coordinates, if the FMU outputs them."""
        modal = sorted((n for n in self.vr if re.fullmatch(r"q\d+", n)), key=lambda n: int(n[1:]))
        if not modal or "frame.x" not in self.vr:
            return None
        pose = self.fmu.getReal([self.vr[f"frame.{c}"] for c in ("x", "y", "z", "qw", "qx", "qy", "qz")])
        return np.array(pose[:3]), quaternion_matrix(pose[3:]), np.array(self.fmu.getReal([self.vr[n] for n in modal]))

    def output(self, name: str) -> float:
        if name not in self.vr:
            raise SceneError(f"FMU '{self.name}' has no output '{name}'")
        return float(self.fmu.getReal([self.vr[name]])[0])

    def energies(self) -> np.ndarray | None:
        """Kinetic, strain and gravity potential energy; None if the FMU does not expose them."""
        return None if self.energy_refs is None else np.array(self.fmu.getReal(self.energy_refs))


class SignalFmu(SteppedFmu):
    """An FMU that only exchanges signals (a controller, say), stepped by the master."""

    def __init__(self, name: str, path: Path, parameters: dict[str, float]):
        self.name = name
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.can_roll_back = bool(md.coSimulation.canGetAndSetFMUstate)
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        for key, value in parameters.items():
            self.fmu.setReal([self.ref(key, "parameter")], [value])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def ref(self, var: str, role: str) -> int:
        if var not in self.vr:
            raise SceneError(f"FMU '{self.name}' has no variable '{var}' (used as {role}; "
                             f"variables: {sorted(self.vr)})")
        return self.vr[var]

    def set(self, var: str, value: float) -> None:
        self.fmu.setReal([self.ref(var, "input")], [float(value)])

    def get(self, var: str) -> float:
        return float(self.fmu.getReal([self.ref(var, "output")])[0])


class CouplingError(ShellbodyError):
    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


@dataclass
class Trial:
    x: np.ndarray       # (lambda_start, lambda_end)
    r: np.ndarray       # [g / H; gdot] at the step's end
    g: np.ndarray
    loads: dict         # (body, frame) -> F, M and their rates, as applied
    poses: dict         # (body, frame) -> (FramePose, twist) at the step's end


@dataclass
class CosimStep:
    t: float
    residual: float
    position_residual: float
    iterations: int
    jacobian_rebuilt: bool


class ConstraintCoupling:
    """The co-simulation of a multibody scene whose flexible bodies are FMUs."""

    def __init__(self, scene: Scene, substeps: int = 1, tol: float = 1e-4, max_iter: int = 12):
        self.scene = scene
        if not scene.joints:
            raise SceneError(f"{scene.path}: a co-simulation needs [[joints]] between its bodies")
        self.master_substeps = substeps
        self.t = 0.0
        gravity = scene.simulation.gravity if scene.simulation else [0.0, 0.0, 0.0]
        self.snapshot_times = sorted(scene.simulation.snapshots) if scene.simulation else []
        self.fmus = {name: FmuBody(name, self._fmu_path(name), substeps, list(b.interfaces), gravity)
                     for name, b in scene.bodies.items()}
        rigid = [FloatingBody.rigid(r.name, r.mass, r.inertia, {k: p - r.centre for k, p in r.frames.items()})
                 for r in scene.rigid_bodies.values()]
        self.forces: dict[tuple[str, str], np.ndarray] = {}   # (force, torque, their rates) per frame
        loads = []
        for r in rigid:
            for frame in r.frames:
                self.forces[(r.name, frame)] = np.zeros(12)
                loads.append(FrameLoad(r.name, frame, lambda t, k=(r.name, frame): self._master_load(k, t)[:3],
                                       lambda t, k=(r.name, frame): self._master_load(k, t)[3:]))
        self.applied = self._applied_loads()
        g = np.asarray(scene.simulation.gravity if scene.simulation else [0, 0, 0], float)
        self.master = MultibodySystem(rigid, [], {}, loads, g) if rigid else None
        # Newton to 1e-8 for the master's rigid bodies: far below the coupling's tolerance
        self.rigid_solver = GeneralizedAlpha(self.master, rho_inf=0.9, tol=1e-8) if rigid else None
        self.rigid_state = self.rigid_solver.start(0.0, [BodyState(r.centre.copy(), np.eye(3), np.zeros(0),
                                                                   np.zeros(6)) for r in scene.rigid_bodies.values()]) \
            if rigid else None
        self.joints, self.ground = [], {}
        poses = self.frame_poses()
        for j in scene.joints:
            frame_b = j.frame_b
            if j.body_b is None:
                frame_b = f"{j.name}@ground"
                self.ground[frame_b] = FramePose(poses[(j.body_a, j.frame_a)][0].p.copy(), np.eye(3), I6)
            self.joints.append(Joint(j.name, j.kind, j.body_a, j.frame_a, j.body_b, frame_b,
                                     angle=_angle_function(j.angle) if j.angle is not None else None,
                                     axes=_axes(j.axis)))
        self.m = sum(j.size for j in self.joints)
        self.signal_fmus = {n: SignalFmu(n, f.path, f.parameters) for n, f in scene.signal_fmus.items()}
        self.signal_loads: dict[tuple[str, str], np.ndarray] = {}
        for c in scene.connections:   # check every FMU variable named by a connection now, not mid-run
            for end, role in ((c.source, "output"), (c.target, "input")):
                head, _, var = end.partition(".")
                if head in self.signal_fmus:
                    self.signal_fmus[head].ref(var, role)
        self.signal_order = scene.simulation.signal_order if scene.simulation else "gauss-seidel"
        self.history: list[tuple[float, np.ndarray]] = []   # (H, [lambda_start, lambda_end]) of the last steps
        self.jacobians: dict[float, InterfaceJacobian] = {}   # per macro-step size
        # the frames through which the joints couple each body, in a fixed order
        self.coupled_frames: dict[str, list[str]] = {}
        for j in self.joints:
            for body, frame in ((j.body_a, j.frame_a), (j.body_b, j.frame_b)):
                if body is not None and frame not in self.coupled_frames.setdefault(body, []):
                    self.coupled_frames[body].append(frame)
        self.tol, self.max_iter = tol, max_iter

    def _master_load(self, key, t):
        f = self.forces[key]
        return f[:6] + (t - self.t) * f[6:]

    # --- set-up ------------------------------------------------------------------------------
    def _fmu_path(self, body: str) -> Path:
        if self.scene.bodies[body].fmu is not None:   # a ready FMU named by the scene
            return self.scene.bodies[body].fmu
        h = hashlib.sha256()
        for part in ("slave.py", "builder.py", "status_guard.py", "status_guard.c"):   # what goes into an FMU
            h.update(Path(__file__).with_name(part).read_bytes())
        h.update(self.scene.path.read_bytes())
        h.update(body.encode())
        path = fmu_cache() / f"{body}_{h.hexdigest()[:16]}.fmu"
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            # modal outputs (and the frame's pose) only where VTU snapshots need them
            build_fmu(self.scene.path, body, path, energies=True, modal_outputs=bool(self.snapshot_times))
        return path

    def _applied_loads(self):
        from ..dynamics.build import _time_function
        out = []
        for load in self.scene.frame_loads:
            fns = [_time_function(v) for v in load.value]
            out.append((load.body, load.frame, load.kind, fns))
        return out

    # --- kinematics and forces -----------------------------------------------------------------
    def frame_poses(self) -> dict[tuple[str, str], tuple[FramePose, np.ndarray]]:
        poses = {}
        for name, f in self.fmus.items():
            for iface, value in f.poses().items():
                poses[(name, iface)] = value
        poses.update(self._master_poses())
        return poses

    def _master_poses(self) -> dict[tuple[str, str], tuple[FramePose, np.ndarray]]:
        poses = {}
        if self.master is not None:
            for i, body in enumerate(self.master.bodies):
                s = self.rigid_state.bodies[i]
                for frame in body.frames:
                    p, A, G = body.frame_kinematics(frame, s.R, s.A, s.q)
                    poses[(body.name, frame)] = (FramePose(p, A, I6), G @ s.v)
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
            gj, ra, rb, gt = j.evaluate(a, b, t)
            g.append(gj)
            gd.append(ra @ va + rb @ vb + gt)
            rows.append((j, ra, rb))
        return np.concatenate(g), np.concatenate(gd), rows

    def _loads_for(self, lam0, lam1, rows, t, H):
        """Force and torque at the step start and their rates, per frame, for lambda linear from lam0 to lam1.

        Applied loads (functions of t) are linearised over the step the same way.
        """
        loads = {(n, i): np.zeros(12) for n, f in self.fmus.items() for i in f.interfaces}
        loads.update({k: np.zeros(12) for k in self.forces})
        start = 0
        for j, ra, rb in rows:
            l0, l1 = lam0[start:start + j.size], lam1[start:start + j.size]
            start += j.size
            for body, frame, r in ((j.body_a, j.frame_a, ra), (j.body_b, j.frame_b, rb)):
                if body is not None:
                    loads[(body, frame)][:6] -= r.T @ l0
                    loads[(body, frame)][6:] -= r.T @ (l1 - l0) / H
        for body, frame, kind, fns in self.applied:
            part = np.arange(3) if kind == "force" else np.arange(3, 6)
            v0, v1 = np.array([f(t) for f in fns]), np.array([f(t + H) for f in fns])
            loads[(body, frame)][part] += v0
            loads[(body, frame)][part + 6] += (v1 - v0) / H
        for key, value in self.signal_loads.items():   # held over the step
            loads[key][:6] += value
        return loads

    def _source(self, source: str) -> float:
        head, _, rest = source.partition(".")
        if head == "joint":
            name, _, what = rest.rpartition(".")
            j = next(j for j in self.joints if j.name == name)
            poses = self.frame_poses()
            (a, va), (b, vb) = self._pose(poses, j.body_a, j.frame_a), self._pose(poses, j.body_b, j.frame_b)
            phi, rate = j.angle_and_rate(a, b, va, vb)
            return phi if what == "angle" else rate
        return self.signal_fmus[head].get(rest)

    def exchange_signals(self, H: float) -> None:
        """Step the signal FMUs over this macro step; their outputs then load the bodies over it.

        Gauss-Seidel (the default): in scene order, each FMU reads its inputs just
        before its step, from the bodies at the step's start and from the signal FMUs
        stepped before it.  Jacobi (``[simulation] signal_order = "jacobi"``): every
        FMU reads its inputs first, all from the state at the step's start."""
        incoming = {name: [c for c in self.scene.connections if c.target.partition(".")[0] == name]
                    for name in self.signal_fmus}
        if self.signal_order == "jacobi":
            values = {name: [(c.target.partition(".")[2], self._source(c.source)) for c in cs]
                      for name, cs in incoming.items()}
            for name, f in self.signal_fmus.items():
                for var, value in values[name]:
                    f.set(var, value)
                f.step(self.t, H)
        else:
            for name, f in self.signal_fmus.items():
                for c in incoming[name]:
                    f.set(c.target.partition(".")[2], self._source(c.source))
                f.step(self.t, H)
        self.signal_loads = {}
        for c in self.scene.connections:
            head, _, rest = c.target.partition(".")
            if head == "load":
                body, frame, comp = rest.split(".")
                vec = self.signal_loads.setdefault((body, frame), np.zeros(6))
                vec["FxFyFzMxMyMz".index(comp) // 2] += self._source(c.source)

    # --- rollback of the whole co-simulation -------------------------------------------------
    def snapshot(self) -> dict:
        """Everything a macro step changes: time, multipliers, master state, and every FMU's state."""
        return {"t": self.t, "history": list(self.history),
                "signal_loads": {k: v.copy() for k, v in self.signal_loads.items()},
                "rigid": self.rigid_state.copy() if self.master is not None else None,
                "fmu": {n: f.fmu.getFMUstate() for n, f in self.fmus.items()},
                "signal": {n: f.fmu.getFMUstate() for n, f in self.signal_fmus.items() if f.can_roll_back}}

    def restore(self, snap: dict) -> None:
        fixed = [n for n, f in self.signal_fmus.items() if not f.can_roll_back]
        if fixed:
            raise CouplingError("error", f"FMU '{fixed[0]}' cannot be rolled back (canGetAndSetFMUstate is false), "
                                         f"so the macro step from t = {snap['t']:.6g} cannot be retried")
        self.t, self.history = snap["t"], list(snap["history"])
        self.signal_loads = {k: v.copy() for k, v in snap["signal_loads"].items()}
        if self.master is not None:
            self.rigid_state = snap["rigid"].copy()
        for group, fmus in (("fmu", self.fmus), ("signal", self.signal_fmus)):
            for n, state in snap[group].items():
                fmus[n].fmu.setFMUstate(state)

    def release(self, snap: dict) -> None:
        for group, fmus in (("fmu", self.fmus), ("signal", self.signal_fmus)):
            for n, state in snap[group].items():
                try:
                    fmus[n].fmu.freeFMUstate(state)
                except FMICallException:   # an FMU that failed fatally cannot free its state
                    pass

    def interface_kinematics(self) -> np.ndarray:
        """Positions and velocities of every frame, for step-size control."""
        return np.concatenate([np.concatenate([pose.p, vel]) for pose, vel in self.frame_poses().values()])

    # --- one macro step --------------------------------------------------------------------------
    def _trial(self, x, rows0, saved, H) -> Trial:
        """Every body stepped over H from the step's start for lambda linear over the step,
        x = (lambda_start, lambda_end); the residual is [g / H; gdot] at t + H."""
        loads = self._loads_for(x[:self.m], x[self.m:], rows0, self.t, H)
        self._step_all(loads, H, saved)
        poses = self.frame_poses()
        g, gd, _ = self.constraint_values(poses, self.t + H)
        return Trial(x, np.concatenate([g / H, gd]), g, loads, poses)

    def _step_all(self, loads, H, saved=None) -> None:
        """Step every body over H under ``loads``, from ``saved`` (rolled back) or from where it is."""
        for name in self.fmus:
            self._step_fmu(name, loads, H, saved)
        if self.master is not None:
            self._step_master(loads, H, saved)

    def _step_fmu(self, name, loads, H, saved=None) -> None:
        f = self.fmus[name]
        if saved is not None:
            f.fmu.setFMUstate(saved["fmu"][name])
        f.set_loads({i: loads[(name, i)] for i in f.interfaces})
        f.step(self.t, H)

    def _step_master(self, loads, H, saved=None) -> None:
        for key in self.forces:
            self.forces[key] = loads[key]
        s = self.rigid_solver.start(self.t, (saved["rigid"] if saved is not None else self.rigid_state).bodies)
        for _ in range(self.master_substeps):
            s = self.rigid_solver.step(s, H / self.master_substeps)[0]
        self.rigid_state = s

    def _measure_responses(self, jac: InterfaceJacobian, base: Trial, saved, H, geometry, exact: bool) -> None:
        """Each body's response: from its mobility where its FMU provides directional derivatives
        (unless ``exact``), else by finite differences, that body alone stepped from the step's
        start with one load component perturbed at a time (the others keep ``base``'s loads)."""
        for body, frames in jac.frames.items():
            if not exact and body in self.fmus and self.fmus[body].directional:
                self.fmus[body].fmu.setFMUstate(saved["fmu"][body])   # the mobility at the step's start
                jac.store(body, response_from_mobility(self.fmus[body].mobility(frames), H), geometry.rotation(body))
                continue
            u0 = jac.inputs(base.loads, body)
            scale = np.tile(np.r_[np.ones(6), np.full(6, 1.0 / H)], len(frames))
            S = np.empty((len(u0), len(u0)))
            for k in range(len(u0)):
                d = FD_STEP * max(scale[k], abs(u0[k]))
                loads = dict(base.loads)
                f, c = frames[k // 12], k % 12
                loads[(body, f)] = loads[(body, f)].copy()
                loads[(body, f)][c] += d
                if body in self.fmus:
                    self._step_fmu(body, loads, H, saved)
                    poses = {(body, i): v for i, v in self.fmus[body].poses().items()}
                else:
                    self._step_master(loads, H, saved)
                    poses = self._master_poses()
                S[:, k] = jac.outputs_change(poses, base.poses, body) / d
            jac.store(body, S, geometry.rotation(body))

    def step(self, H: float) -> CosimStep:
        if self.signal_fmus:
            self.exchange_signals(H)
        poses0 = self.frame_poses()
        _, _, rows0 = self.constraint_values(poses0, self.t)   # joint directions frozen over the step
        axes = {body: poses0[(body, frames[0])][0].A for body, frames in self.coupled_frames.items()}
        geometry = step_geometry(self.coupled_frames, rows0, self.m, axes, H)
        saved = {"fmu": {n: f.fmu.getFMUstate() for n, f in self.fmus.items()},
                 "rigid": self.rigid_state.copy() if self.master is not None else None}
        try:   # on failure the bodies are left mid-trial: advance() rolls the whole system back
            tr, iterations, rebuilt = self._solve(H, rows0, saved, geometry)
        finally:
            for name, f in self.fmus.items():
                try:
                    f.fmu.freeFMUstate(saved["fmu"][name])
                except FMICallException:
                    pass
        self.history = [(H, tr.x)] + self.history[:PREDICTOR_ORDER]
        self.t += H
        return CosimStep(self.t, float(np.abs(tr.r).max()), float(np.abs(tr.g).max(initial=0.0)), iterations, rebuilt)

    def _predictor(self, H: float) -> np.ndarray:
        """Extrapolate (lambda_start, lambda_end) from the last steps of the same size.

        Each of the two sequences is smooth, but lambda jumps between one step's end and
        the next step's start (both ends are solved for), so the pair is extrapolated as a
        vector: quadratically from three steps, linearly from two."""
        same = [x for h, x in self.history if h == H]
        if len(same) < len(self.history) or not same:
            return self.history[0][1].copy() if self.history else np.zeros(2 * self.m)
        weights = PREDICTOR_WEIGHTS[min(len(same), PREDICTOR_ORDER + 1)]
        return sum(w * x for w, x in zip(weights, same))

    def _solve(self, H, rows0, saved, geometry):
        """Newton on (lambda_start, lambda_end) with the Jacobian assembled from the bodies'
        interface responses (:mod:`.interface_jacobian`); the bodies end at the result."""
        tr = self._trial(self._predictor(H), rows0, saved, H)
        rebuilt = H not in self.jacobians
        if rebuilt:
            self.jacobians[H] = InterfaceJacobian(self.coupled_frames, H)
            self._measure_responses(self.jacobians[H], tr, saved, H, geometry, exact=False)
            tr = self._trial(tr.x, rows0, saved, H)   # the bodies end at x, not at the last perturbation
        jac, measured = self.jacobians[H], False   # measured: by finite differences in this step
        for it in range(self.max_iter + 1):
            if np.abs(tr.r).max(initial=0.0) <= self.tol:
                return tr, it, rebuilt
            dx = -np.linalg.solve(jac.assemble(geometry), tr.r)
            new = self._trial(tr.x + dx, rows0, saved, H)
            if np.abs(new.r).max() > REBUILD_RATIO * np.abs(tr.r).max() and not measured:
                self._measure_responses(jac, tr, saved, H, geometry, exact=True)
                rebuilt = measured = True
                continue
            for body in jac.frames:   # Broyden, body by body; the responses are kept for later steps
                jac.update(body, jac.inputs(new.loads, body) - jac.inputs(tr.loads, body),
                           jac.outputs_change(new.poses, tr.poses, body), geometry.rotation(body))
            tr = new
        raise SolveError(f"t = {self.t:.6g}: the coupling did not converge in {self.max_iter} iterations "
                         f"(residual {np.abs(tr.r).max():.1e}); take a smaller macro step")

    def probe(self, p) -> float:
        """A scene probe: joint angle or rate, frame position, or an output of an FMU body
        (its strain energy, or a displacement or von Mises probe, ``probe.<name>``)."""
        if p.kind in ("joint_angle", "joint_rate"):
            return self.joint_angle_and_rate(p.joint)[p.kind == "joint_rate"]
        if p.kind == "frame_position":
            return float(self.frame_poses()[(p.body, p.frame)][0].p[p.component])
        return self.fmus[p.body].output("strain_energy" if p.kind == "strain_energy" else f"probe.{p.name}")

    def energies(self) -> np.ndarray | None:
        """Kinetic, strain and gravity potential energy of all bodies; None if an FMU does not expose them."""
        parts = [f.energies() for f in self.fmus.values()]
        if any(e is None for e in parts):
            return None
        total = np.sum(parts, axis=0) if parts else np.zeros(3)
        if self.master is not None:
            total = total + np.array(self.master.energies(self.rigid_state.bodies))
        return total

    def applied_power(self) -> float:
        """Power of the applied and signal loads at the current state (joint forces do no work)."""
        poses = self.frame_poses()
        power = 0.0
        for body, frame, kind, fns in self.applied:
            vel = poses[(body, frame)][1]
            part = vel[:3] if kind == "force" else vel[3:]
            power += float(np.array([f(self.t) for f in fns]) @ part)
        for key, value in self.signal_loads.items():
            power += float(value @ poses[key][1])
        return power

    def close(self) -> None:
        """Terminate and free every FMU instance (fmpy then unloads each FMU's binary)."""
        for f in list(self.fmus.values()) + list(self.signal_fmus.values()):
            f.close()

    def fmu_calls(self) -> int:
        return sum(f.calls for f in self.fmus.values()) + sum(f.calls for f in self.signal_fmus.values())

    def joint_angle(self, name: str) -> float:
        return self.joint_angle_and_rate(name)[0]

    def joint_angle_and_rate(self, name: str) -> tuple[float, float]:
        j = next(j for j in self.joints if j.name == name)
        poses = self.frame_poses()
        (a, va), (b, vb) = self._pose(poses, j.body_a, j.frame_a), self._pose(poses, j.body_b, j.frame_b)
        return j.angle_and_rate(a, b, va, vb)


class PenaltyCoupling(ConstraintCoupling):
    """Joints as spring-dampers, forces exchanged explicitly once per macro step (the simple baseline).

    The joint 'multipliers' are lambda = k g + c gdot, evaluated at the start of
    the step and held over it, with k in N/m on position rows and k (0.1 m)^2 in
    N m/rad on rotation rows (their residuals are dimensionless), and c = k times
    a damping time.  No rollback and one doStep per FMU and macro step; the
    constraints hold only to about F / k, and the scheme is stable only while
    sqrt(k / m) H stays small (docs/cosim.md).
    """

    def __init__(self, scene: Scene, stiffness: float = 1e6, damping_time: float = 1e-3, substeps: int = 1):
        super().__init__(scene, substeps=substeps)
        self.k, self.c = stiffness, stiffness * damping_time

    ROTATION_ARM = 0.1  # m: rotation rows get the stiffness of k at this lever arm

    def step(self, H: float) -> CosimStep:
        if self.signal_fmus:
            self.exchange_signals(H)
        g, gd, rows = self.constraint_values(self.frame_poses(), self.t)
        # rows with no translational part constrain orientations
        rotational = np.concatenate([~np.any(np.abs(ra[:, :3]) > 0, axis=1) & ~np.any(np.abs(rb[:, :3]) > 0, axis=1)
                                     for _, ra, rb in rows])
        scale = np.where(rotational, self.ROTATION_ARM**2, 1.0)
        lam = scale * (self.k * g + self.c * gd)
        self._step_all(self._loads_for(lam, lam, rows, self.t, H), H)
        self.t += H
        g, gd, _ = self.constraint_values(self.frame_poses(), self.t)
        return CosimStep(self.t, float(np.abs(gd).max(initial=0.0)), float(np.abs(g).max(initial=0.0)), 0, False)


COUPLINGS = {"constraint": ConstraintCoupling, "penalty": PenaltyCoupling}


def advance(coupling: ConstraintCoupling, H: float, depth: int = 0, max_depth: int = 4) -> list[CosimStep]:
    """One macro step of H; when an FMU discards it (or Newton fails), roll everything back (bodies,
    multipliers and signal FMUs) and retry as two halves, down to H/16."""
    snap = coupling.snapshot()
    try:
        return [coupling.step(H)]
    except (CouplingError, SolveError) as exc:
        if isinstance(exc, CouplingError) and exc.kind != "discard" or depth >= max_depth:
            raise
        coupling.restore(snap)
        return advance(coupling, H / 2, depth + 1, max_depth) + advance(coupling, H / 2, depth + 1, max_depth)
    finally:
        coupling.release(snap)


@dataclass
class StepControl:
    """Adaptive macro steps by step doubling: one step of H and two of H/2 from the same state.

    The local error estimate is the largest difference, between the two, of the
    frames' positions (m) and of their velocities times H (m, rad), divided by
    2^p - 1 with p = 2 (the measured order is about 2, docs/cosim.md).  The
    two half steps are kept when it is at most ``tolerance``; otherwise the step
    is retried with H/2.  Step sizes are dyadic, max_step / 2^k, so each size
    keeps its own interface Jacobian: H doubles after an error below
    tolerance / 2^(p+1) and halves after a rejection, within [min_step, max_step].
    """

    tolerance: float
    max_step: float
    min_step: float
    order: int = 2

    def next_step(self, H: float, error: float) -> float:
        if error > self.tolerance:
            return max(H / 2, self.min_step)
        if error < self.tolerance / 2 ** (self.order + 1):
            return min(H * 2, self.max_step)
        return H

    def dyadic(self, H: float) -> float:
        """The largest max_step / 2^k not above H."""
        k = max(0, int(np.ceil(np.log2(self.max_step / H) - 1e-9)))
        return self.max_step / 2**k


def adaptive_advance(coupling: ConstraintCoupling, H: float, control: StepControl) -> tuple[list[CosimStep], float]:
    """Macro steps covering one accepted step of at most H; returns them and the next step size."""
    H = control.dyadic(H)
    while True:
        snap = coupling.snapshot()
        try:
            advance(coupling, H)
            single = coupling.interface_kinematics()
            coupling.restore(snap)
            steps = advance(coupling, H / 2) + advance(coupling, H / 2)
        except BaseException:
            coupling.restore(snap)
            coupling.release(snap)
            raise
        diff = np.abs(coupling.interface_kinematics() - single).reshape(-1, 9)
        error = float(np.maximum(diff[:, :3].max(axis=1), H * diff[:, 3:].max(axis=1)).max()) / (2**control.order - 1)
        H_next = control.next_step(H, error)
        if error <= control.tolerance or H / 2 < control.min_step:
            coupling.release(snap)
            return steps, H_next
        coupling.restore(snap)
        coupling.release(snap)
        H = H_next
