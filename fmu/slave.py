"""The FMI 2.0 Co-Simulation slave of one reduced flexible shell body (pythonfmu).

The builder copies this file into each FMU under a unique module name, beside
``body.npz`` (the reduced body).  The slave integrates the free body's
floating-frame equations over each communication step with the interface
forces and torques held constant (generalized-alpha, ``substeps`` steps per
communication step), and reports every interface frame's kinematics.

Variables (global frame, SI): inputs ``<iface>.Fx/Fy/Fz`` (N) and
``<iface>.Mx/My/Mz`` (N m), and their rates ``<iface>.dFx ... dMz`` (N/s,
N m/s; default 0), so that a load may vary linearly over a step,
F(t) = F + dF (t - t_set), t_set the FMU's time when a load was last set (a
master sets them before every step, so t_set is the step's start; the
accelerations read after the step are then those at its end); outputs ``<iface>.x/y/z`` (m), the orientation as
a unit quaternion ``<iface>.qw/qx/qy/qz``, ``<iface>.vx/vy/vz`` (m/s),
``<iface>.wx/wy/wz`` (rad/s), ``<iface>.ax/ay/az`` (m/s2) and
``<iface>.alphax/alphay/alphaz`` (rad/s2) at the end of the step; and only
as the build asked: ``strain_energy``, ``kinetic_energy`` and
``potential_energy`` (J), the modal coordinates ``q1..qM``, and
``probe.<name>`` for each displacement or von Mises probe of the scene on the
body (elastic, floating frame; see :mod:`shellbody.reduction.modal_probes`).
Parameters: the initial pose and velocity of the floating frame, gravity,
the modal damping ratio, ``substeps``, ``rho_inf`` and ``tolerance`` (0: fixed
substeps; > 0: adaptive steps of at most step/substeps to that local error).

Parameters are ``fixed`` (set before the end of initialisation), except the
integrator settings ``substeps``, ``tolerance`` and ``newton_tolerance``,
which may change between steps.  The accelerations depend directly on the
loads; the locals ``mobility.<acceleration>.<load>`` hold that dependence,
from which the status guard answers fmi2GetDirectionalDerivative.

Bad calls never raise into the host: NaN or Inf inputs, h <= 0, a
communication point that is not the FMU's time, and a step whose Newton
iteration fails make doStep return fmi2Discard with a logged reason.  A fixed
parameter set after initialisation and a state from another FMU get fmi2Error
from the C status guard in front of this slave (:mod:`.status_guard`); the
slave refuses them too (value or state unchanged, logged), for an FMU built
without the guard, where the next doStep then returns fmi2Discard.
"""
import os

if "numpy" not in __import__("sys").modules:
    # A C host that finalises Python with OpenBLAS threads alive aborts at exit (FMI-NOTES.md).
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pickle
from pathlib import Path

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

# The slave imports nothing that loads scipy.linalg: its bundled libgfortran then aborted C hosts at
# exit behind the status guard (docs/fmu.md).
from shellbody.analysis.probes import ModalProbe
from shellbody.dynamics.flexible_body import BodyFrame, FloatingBody, rotation_matrix
from shellbody.dynamics.generalized_alpha import GeneralizedAlpha, adaptive_step
from shellbody.dynamics.system import BodyState, FrameLoad, MultibodySystem
from shellbody.errors import ShellbodyError
from shellbody.reduction.invariants import InertiaInvariants
from shellbody.rigid_motion import cross3

AXES = "xyz"
# Newton stops at this relative residual: well below the time-discretisation error of a step,
# and one iteration fewer than 1e-10 on the double-pendulum shell (docs/fmu.md)
NEWTON_TOLERANCE = 1e-8
INPUTS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz", "dFx", "dFy", "dFz", "dMx", "dMy", "dMz")
TUNABLE = ("tolerance", "newton_tolerance")  # integrator settings may change between steps; the physical parameters are fixed


def quaternion(A: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix, w >= 0."""
    w = np.sqrt(max(0.0, 1.0 + np.trace(A))) / 2
    if w > 1e-6:
        q = np.array([w, (A[2, 1] - A[1, 2]) / (4 * w), (A[0, 2] - A[2, 0]) / (4 * w), (A[1, 0] - A[0, 1]) / (4 * w)])
    else:
        i = int(np.argmax(np.diag(A)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = np.sqrt(max(0.0, 1.0 + A[i, i] - A[j, j] - A[k, k])) * 2
        q = np.zeros(4)
        q[0] = (A[k, j] - A[j, k]) / s
        q[1 + i], q[1 + j], q[1 + k] = s / 4, (A[j, i] + A[i, j]) / s, (A[k, i] + A[i, k]) / s
    return q / np.linalg.norm(q) * (1 if q[0] >= 0 else -1)


class ShellBodySlave(Fmi2Slave):
    author = "shellbody"
    description = "A flexible Reissner-Mindlin shell in the floating frame of reference"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        data = np.load(Path(self.resources) / "body.npz", allow_pickle=False)
        self.key = str(data["key"])
        self.modelName = str(data["model_name"])
        inv = InertiaInvariants(**{k[4:]: (float(data[k]) if k == "inv_mass" else data[k])
                                   for k in data.files if k.startswith("inv_")})
        self.iface = [str(n) for n in data["interfaces"]]
        frames = {n: BodyFrame(data[f"ifpos_{n}"], data[f"ifmod_{n}"]) for n in self.iface}
        self.omega2 = data["omega2"]
        self.body = FloatingBody("shell", inv, self.omega2, np.zeros(len(self.omega2)), frames)
        self.origin = data["origin"]
        self.modal_outputs = bool(data["modal_outputs"])
        self.energy_outputs, self.strain_output = bool(data["energy_outputs"]), bool(data["strain_output"])
        self.probes = [ModalProbe(str(data[f"probe{i}_name"]), str(data[f"probe{i}_kind"]),
                                  str(data[f"probe{i}_reduce"]), str(data[f"probe{i}_unit"]),
                                  data[f"probe{i}_matrix"])
                       for i in range(int(data["probes"]))]
        # inputs as one vector: per interface F, M, dF, dM (12 values), in the order of INPUTS
        self.input_names = [f"{n}.{c}" for n in self.iface for c in INPUTS]
        self.input_index = {name: k for k, name in enumerate(self.input_names)}
        self.u = np.zeros(len(self.input_names))
        self.params = {"x0": float(self.origin[0]), "y0": float(self.origin[1]), "z0": float(self.origin[2]),
                       "rx0": 0.0, "ry0": 0.0, "rz0": 0.0, "vx0": 0.0, "vy0": 0.0, "vz0": 0.0,
                       "wx0": 0.0, "wy0": 0.0, "wz0": 0.0, "gx": 0.0, "gy": 0.0, "gz": 0.0,
                       "damping_ratio": 0.0, "rho_inf": 0.9, "tolerance": 0.0,
                       "newton_tolerance": NEWTON_TOLERANCE}
        self.substeps = 10
        self.initialized = False
        self.pending_error = ""
        self.t = self.t_input = 0.0
        self._register()
        self._reset()

    # --- variables -----------------------------------------------------------------------------
    def _register(self):
        for name in self.input_names:
            local = name.split(".")[-1]
            slope = local.startswith("d")
            force = local.lstrip("d").startswith("F")
            unit = ("N" if force else "N.m") + ("/s" if slope else "")
            what = ("rate of change over the step of the " if slope else "") + ("joint force" if force else "joint torque")
            self.register_variable(Real(
                name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous, start=0.0,
                description=f"{what} on the body, global frame ({unit})",
                getter=lambda k=self.input_index[name]: float(self.u[k]),
                setter=lambda v, k=self.input_index[name]: self._set_input(k, v)),
                nested=False)
        descriptions = {"x0": "initial frame origin x (m)", "y0": "initial frame origin y (m)",
                        "z0": "initial frame origin z (m)", "rx0": "initial rotation vector x (rad)",
                        "ry0": "initial rotation vector y (rad)", "rz0": "initial rotation vector z (rad)",
                        "vx0": "initial origin velocity x (m/s)", "vy0": "initial origin velocity y (m/s)",
                        "vz0": "initial origin velocity z (m/s)", "wx0": "initial angular velocity x, global (rad/s)",
                        "wy0": "initial angular velocity y, global (rad/s)",
                        "wz0": "initial angular velocity z, global (rad/s)", "gx": "gravity x (m/s2)",
                        "gy": "gravity y (m/s2)", "gz": "gravity z (m/s2)",
                        "damping_ratio": "modal damping ratio of every mode (1)",
                        "rho_inf": "generalized-alpha spectral radius at infinity (1)",
                        "tolerance": "local error tolerance per integration step; 0 = fixed substeps (1)",
                        "newton_tolerance": "relative residual at which each step's Newton iteration stops (1)"}
        for name, text in descriptions.items():
            variability = Fmi2Variability.tunable if name in TUNABLE else Fmi2Variability.fixed
            self.register_variable(Real(
                name, causality=Fmi2Causality.parameter, variability=variability, start=self.params[name],
                description=text, getter=lambda n=name: self.params[n],
                setter=lambda v, n=name: self._set_param(n, v)), nested=False)
        self.register_variable(Integer(
            "substeps", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable, start=10,
            description="integration steps per communication step (1)", getter=lambda: self.substeps,
            setter=self._set_substeps), nested=False)
        self.out = {}
        units = {"x": "m", "v": "m/s", "w": "rad/s", "a": "m/s2", "alpha": "rad/s2"}
        for n in self.iface:
            for kind, comps in (("x", AXES), ("q", "wxyz"), ("v", AXES), ("w", AXES), ("a", AXES),
                                ("alpha", AXES)):
                for c in comps:
                    name = f"{n}.{c}" if kind == "x" else f"{n}.{kind}{c}"
                    self.out[name] = 0.0
                    unit = units.get(kind, "1")
                    what = {"x": "position", "q": "orientation quaternion", "v": "velocity", "w": "angular velocity",
                            "a": "acceleration", "alpha": "angular acceleration"}[kind]
                    self._output(name, f"interface '{n}' {what} ({c}), global frame ({unit})",
                                 extra=kind in ("a", "alpha"))
        if self.strain_output or self.energy_outputs:
            self._output("strain_energy", "elastic strain energy (J)", extra=True)
        if self.energy_outputs:
            self._output("kinetic_energy", "kinetic energy of the body (J)", extra=True)
            self._output("potential_energy", "gravity potential energy of the body, -m g . x_cm (J)", extra=True)
        if self.modal_outputs:   # with the floating frame's pose, they give the deformed shell
            for k in range(len(self.omega2)):
                self._output(f"q{k + 1}", f"modal coordinate {k + 1} (kg^0.5 m)", extra=True)
            for c in AXES:
                self._output(f"frame.{c}", f"floating frame origin ({c}), global frame (m)", extra=True)
            for c in "wxyz":
                self._output(f"frame.q{c}", f"floating frame orientation quaternion ({c}) (1)", extra=True)
        for probe in self.probes:
            what = ("elastic displacement of the probe nodes in the floating frame" if probe.kind == "displacement"
                    else "von Mises stress of the elastic deformation")
            self._output(f"probe.{probe.name}", f"probe '{probe.name}', {probe.reduce} {what} ({probe.unit})",
                         extra=True)
        # the interface mobility d(accelerations)/d(loads), read by the status guard's fmi2GetDirectionalDerivative
        self.mobility_names = [[f"mobility.{o}.{i}" for i in self._load_names()] for o in self._acceleration_names()]
        units = {(True, True): "kg-1", (True, False): "kg-1.m-1", (False, True): "kg-1.m-1", (False, False): "kg-1.m-2"}
        for row, o in zip(self.mobility_names, self._acceleration_names()):
            for name, i in zip(row, self._load_names()):
                unit = units[(".a" in o and ".alpha" not in o, ".F" in i)]
                self.out[name] = 0.0
                self.register_variable(Real(
                    name, causality=Fmi2Causality.local, variability=Fmi2Variability.continuous,
                    description=f"d({o})/d({i}): direct feedthrough of the load to the acceleration ({unit})",
                    getter=lambda n=name: self._extra(n)), nested=False)

    def _acceleration_names(self):
        return [f"{n}.{k}{c}" for n in self.iface for k in ("a", "alpha") for c in AXES]

    def _load_names(self):
        return [f"{n}.{k}{c}" for n in self.iface for k in ("F", "M") for c in AXES]

    def _output(self, name, description, extra=False):
        """An output; an ``extra`` one (energies, modal coordinates, probes) is computed when first read."""
        self.out[name] = 0.0
        getter = (lambda n=name: self._extra(n)) if extra else (lambda n=name: self.out[n])
        self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.exact, start=0.0, description=description,
                                    getter=getter), nested=False)

    def _extra(self, name):
        if not self.extras_fresh:
            self._extras()
            self.extras_fresh = True
        return self.out[name]

    def _set_input(self, index, value):
        self.u[index] = value
        self.t_input = self.t       # a load ramps from the time it was set
        self.extras_fresh = False   # the accelerations feel the loads directly

    def _set_param(self, name, value):
        if name in TUNABLE:
            if not (value >= 0 if name == "tolerance" else value > 0):
                self.pending_error = f"parameter '{name}' must be {'>= 0' if name == 'tolerance' else '> 0'}, got {value}"
                self.log(self.pending_error, Fmi2Status.error)
                return
            self.params[name] = float(value)
            self.solver.tol = self.params["newton_tolerance"]
            return
        if self.initialized:
            self.pending_error = f"parameter '{name}' cannot be set after initialization; the value is ignored"
            self.log(self.pending_error, Fmi2Status.error)
            return
        self.params[name] = float(value)
        self._reset()

    def _set_substeps(self, value):
        if int(value) < 1:
            self.pending_error = f"substeps must be >= 1, got {value}"
            self.log(self.pending_error, Fmi2Status.error)
            return
        self.substeps = int(value)

    # --- dynamics ------------------------------------------------------------------------------
    def _system(self):
        p = self.params
        omega = np.sqrt(self.omega2)
        self.body.damping = 2 * p["damping_ratio"] * omega
        # a load is F + dF (t - t_set): constant, or linear in time from when it was set
        loads = [FrameLoad("shell", n, lambda t, n=n: self._load(n, "F", t), lambda t, n=n: self._load(n, "M", t))
                 for n in self.iface]
        system = MultibodySystem([self.body], [], {}, loads, np.array([p["gx"], p["gy"], p["gz"]]))
        return system, GeneralizedAlpha(system, rho_inf=min(max(p["rho_inf"], 0.0), 1.0), tol=p["newton_tolerance"])

    def _load(self, iface, kind, t):
        k = 12 * self.iface.index(iface) + (0 if kind == "F" else 3)
        return self.u[k:k + 3] + (t - self.t_input) * self.u[k + 6:k + 9]

    def _reset(self):
        p = self.params
        A = rotation_matrix(np.array([p["rx0"], p["ry0"], p["rz0"]]))
        m = len(self.omega2)
        v = np.zeros(6 + m)
        v[:3] = [p["vx0"], p["vy0"], p["vz0"]]
        v[3:6] = A.T @ np.array([p["wx0"], p["wy0"], p["wz0"]])   # body-frame angular velocity
        self.system, self.solver = self._system()
        self.state = self.solver.start(0.0, [BodyState(np.array([p["x0"], p["y0"], p["z0"]]), A, np.zeros(m), v)])
        self.t = self.t_input = 0.0
        self._outputs()

    def _outputs(self):
        """The interface poses and velocities, which every coupling reads after every step."""
        b = self.state.bodies[0]
        for n in self.iface:
            p, Af, G = self.body.frame_kinematics(n, b.R, b.A, b.q)
            vel = G @ b.v
            quat = quaternion(Af)
            for i, c in enumerate(AXES):
                self.out[f"{n}.{c}"] = float(p[i])
                self.out[f"{n}.v{c}"] = float(vel[i])
                self.out[f"{n}.w{c}"] = float(vel[3 + i])
            for i, c in enumerate("wxyz"):
                self.out[f"{n}.q{c}"] = float(quat[i])
        self.extras_fresh = False

    def _extras(self):
        """Accelerations, their mobility, energies, modal coordinates and probes: computed when first read.

        The accelerations are those at the FMU's time for the inputs currently set (direct
        feedthrough), M vdot = Q + sum_i G_i^T [F_i; M_i]; so d[a_i; alpha_i]/d[F_j; M_j] = G_i M^-1 G_j^T.
        """
        b = self.state.bodies[0]
        vdot = self.solver.start(self.t, self.state.bodies).vdot
        Om, qd = b.v[3:6], b.v[6:]
        Gs = np.vstack([self.body.frame_kinematics(n, b.R, b.A, b.q)[2] for n in self.iface])
        mobility = Gs @ np.linalg.solve(self.system.mass(self.state.bodies), Gs.T)
        for row, values in zip(self.mobility_names, mobility):
            self.out.update(zip(row, values.tolist()))
        for n in self.iface:
            f = self.body.frames[n]
            x = f.position + f.modal[:3] @ b.q
            acc = vdot[:3] + b.A @ (cross3(vdot[3:6], x) + cross3(Om, cross3(Om, x))
                                    + 2 * cross3(Om, f.modal[:3] @ qd) + f.modal[:3] @ vdot[6:])
            alpha = b.A @ (vdot[3:6] + cross3(Om, f.modal[3:] @ qd) + f.modal[3:] @ vdot[6:])
            for i, c in enumerate(AXES):
                self.out[f"{n}.a{c}"] = float(acc[i])
                self.out[f"{n}.alpha{c}"] = float(alpha[i])
        if self.energy_outputs:
            kinetic, strain, potential = self.system.energies(self.state.bodies)
            self.out.update(kinetic_energy=kinetic, strain_energy=strain, potential_energy=potential)
        elif self.strain_output:
            self.out["strain_energy"] = self.body.strain_energy(b.q)
        if self.modal_outputs:
            for k in range(len(self.omega2)):
                self.out[f"q{k + 1}"] = float(b.q[k])
            self.out.update({f"frame.{c}": float(v) for c, v in zip(AXES, b.R)})
            self.out.update({f"frame.q{c}": float(v) for c, v in zip("wxyz", quaternion(b.A))})
        for probe in self.probes:
            self.out[f"probe.{probe.name}"] = probe.value(b.q)

    # --- FMI calls -----------------------------------------------------------------------------
    def exit_initialization_mode(self):
        self._reset()
        self.initialized = True

    def do_step(self, current_time, step_size):
        problem = self.pending_error
        if not problem and not (np.isfinite(step_size) and step_size > 0):
            problem = f"step size must be > 0, got {step_size}"
        if not problem and abs(current_time - self.t) > 1e-9 * max(1.0, abs(self.t)):
            problem = f"currentCommunicationPoint {current_time!r} is not the FMU's time {self.t!r}"
        bad = [self.input_names[k] for k in np.flatnonzero(~np.isfinite(self.u))]
        if not problem and bad:
            problem = f"input '{bad[0]}' is {self.u[self.input_index[bad[0]]]}"
        if problem:
            self.pending_error = ""
            self.log(f"doStep refused: {problem}", Fmi2Status.discard)
            return False
        h = step_size / self.substeps
        # Restart from accelerations consistent with the new inputs: an input that jumps at the
        # communication point would otherwise cost the step its second order.
        s = self.solver.start(self.t, self.state.bodies)
        end = self.t + step_size
        try:
            with np.errstate(all="ignore"):  # a diverging step ends in a SolveError, not in warnings
                if self.params["tolerance"] > 0:   # adaptive, with steps of at most step_size / substeps
                    h_next = h
                    while end - s.t > 1e-12 * max(1.0, abs(end)):
                        s, _, _, h_next = adaptive_step(self.solver, s, min(h_next, end - s.t),
                                                        self.params["tolerance"], 1e-12 * max(1.0, step_size), h)
                else:
                    for _ in range(self.substeps):
                        s, _ = self.solver.step(s, h)
                if not all(np.all(np.isfinite(b.v)) for b in s.bodies):
                    raise FloatingPointError("non-finite velocities")
        except (ShellbodyError, np.linalg.LinAlgError, FloatingPointError) as exc:
            self.log(f"doStep from t = {self.t} with h = {step_size} failed: {exc}", Fmi2Status.discard)
            return False
        self.state, self.t = s, self.t + step_size
        self._outputs()
        return True

    # --- FMU state: the whole internal state, not only the registered variables ----------------
    def _get_fmu_state(self):
        return {"key": self.key, "t": self.t, "t_input": self.t_input, "state": self.state.copy(), "inputs": self.u.copy(),
                "params": dict(self.params), "substeps": self.substeps, "initialized": self.initialized,
                "out": dict(self.out)}

    def _set_fmu_state(self, state):
        if not isinstance(state, dict) or state.get("key") != self.key:
            self.pending_error = "setFMUstate: the state belongs to another FMU; it is ignored"
            self.log(self.pending_error, Fmi2Status.error)
            return
        if state["params"] != self.params:   # only then do the equations change
            self.params = dict(state["params"])
            self.system, self.solver = self._system()
        self.t, self.t_input, self.state = state["t"], state["t_input"], state["state"].copy()
        self.u, self.substeps = state["inputs"].copy(), state["substeps"]
        self.initialized, self.out = state["initialized"], dict(state["out"])
        self.extras_fresh = False

    @staticmethod
    def _fmu_state_to_bytes(state):
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(data):
        return pickle.loads(data)
