"""The monolithic solver's kernel in C, loaded through ctypes (optional).

The native shell FMU's body model (``native/body_model.c``, the C mirror of
:mod:`.flexible_body`) exports ``body_evaluate``: the mass matrix, the
quadratic-velocity, elastic and damping forces and every frame's pose and
velocity Jacobian at one configuration, in one call (:class:`NativeBody`).
``native/system_step.c`` builds on it a whole generalized-alpha step of a
multibody system, the Newton iteration of :mod:`.generalized_alpha` with the
joints, loads and gravity (:class:`NativeSystem`), and ``system_measures`` what a
run records of a state (:class:`NativeMeasures`); ``body_advance`` steps one
free body (:class:`NativeStepper`, the co-simulation master's rigid bodies).

The library is compiled on first use with the machine's C compiler (``$CC`` or
``cc``) into the shellbody cache and reused while the sources are unchanged.
Without a compiler, where compiling fails, or with ``SHELLBODY_KERNEL=python``,
the NumPy code runs instead; both give the same results to rounding (tested).
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import warnings
from functools import cache
from pathlib import Path

import numpy as np

from ..errors import SolveError

BODY_MODEL = Path(__file__).with_name("native")
SOURCES, HEADERS = ("body_model.c", "system_step.c"), ("body_model.h", "dense.h", "system_step.h")
_P = ctypes.POINTER(ctypes.c_double)
_IP = ctypes.POINTER(ctypes.c_int)
# the integrator parameters in the order of body_model.h's P_* enumeration
PARAMETER_ORDER = ("x0", "y0", "z0", "rx0", "ry0", "rz0", "vx0", "vy0", "vz0", "wx0", "wy0", "wz0", "gx", "gy", "gz",
                   "damping_ratio", "rho_inf", "tolerance", "newton_tolerance")


class _BodyData(ctypes.Structure):
    """body_model.h's BodyData, field by field."""

    _fields_ = [("m", ctypes.c_int), ("ni", ctypes.c_int), ("np", ctypes.c_int), ("mass", ctypes.c_double),
                *((name, _P) for name in ("S0", "S1", "Et", "J0", "J1", "J2", "Ib0", "Ib1", "Mqq", "omega2",
                                          "if_pos", "if_modal")),
                ("probe_kind", _IP), ("probe_reduce", _IP), ("probe_rows", _IP), ("probe_width", _IP),
                ("probe_matrix", _P),
                ("stiffened", ctypes.c_int), ("kg_spin", _P), ("kg_loads", _P),
                ("accel_terms", ctypes.c_int), ("kg_accel", _P), ("nrot", ctypes.c_int), ("rot_rows", _P)]


class _BodyModel(ctypes.Structure):
    """body_model.h's BodyModel, field by field."""

    _fields_ = [("d", ctypes.POINTER(_BodyData)), ("n", ctypes.c_int),
                ("params", ctypes.c_double * len(PARAMETER_ORDER)), ("u", _P), ("t_input", ctypes.c_double),
                ("damping", _P), ("work", _P), ("error", ctypes.c_char * 256)]


class _BodyState(ctypes.Structure):
    """body_model.h's BodyState: pointers into one array x = (t, R, A, q, v, vdot, a)."""

    _fields_ = [("x", _P), ("t", ctypes.c_double), *((name, _P) for name in ("R", "A", "q", "v", "vdot", "a"))]


class _SystemModel(ctypes.Structure):
    """system_step.h's SystemModel, field by field (arrays by address)."""

    _fields_ = [*((name, ctypes.c_int) for name in ("nb", "nj", "nl", "n", "m")),
                *((name, ctypes.c_void_p) for name in ("data", "damping", "work", "offsets", "joint_kind", "joint_a",
                                                        "joint_fa", "joint_b", "joint_fb", "joint_axes", "joint_turned",
                                                        "ground_p", "ground_A", "load_body", "load_frame",
                                                        "load_values", "drive")),
                ("gravity", ctypes.c_double * 3), ("k", ctypes.c_void_p), ("c", ctypes.c_void_p),
                *((name, ctypes.c_double) for name in ("alpha_m", "alpha_f", "beta", "gamma", "tol", "reuse_rate")),
                ("max_iter", ctypes.c_int), ("scratch", ctypes.c_void_p), ("pivots", ctypes.c_void_p),
                ("evaluations", ctypes.c_int), ("factorizations", ctypes.c_int), ("error", ctypes.c_char * 256)]


# Linux link flag for a shared library loaded beside others of its kind: its references to its own
# functions and data bind to its own definitions, not to same-named ones that a library loaded earlier
# with RTLD_GLOBAL put in the process's global scope (macOS's two-level namespace does so already)
SELF_BOUND = "-Wl,-Bsymbolic"


def c_compiler() -> str | None:
    """The C compiler ``$CC`` or ``cc``, if this machine has one."""
    return shutil.which(os.environ.get("CC", "cc"))


def kernel_dir() -> Path:
    """Where the compiled kernel lives: ``$SHELLBODY_KERNEL_CACHE``, else ``kernel/`` in the shellbody
    cache.  A study points the cache of its reductions elsewhere (to time them as builds) and keeps
    this: the kernel is compiled once per machine, not per study and worker."""
    if "SHELLBODY_KERNEL_CACHE" in os.environ:
        return Path(os.environ["SHELLBODY_KERNEL_CACHE"])
    return Path(os.environ.get("SHELLBODY_CACHE", Path.home() / ".cache" / "shellbody")) / "kernel"


@cache
def library() -> ctypes.CDLL | None:
    """The compiled kernel, or None where it is switched off or cannot be built."""
    if os.environ.get("SHELLBODY_KERNEL", "native") == "python" or sys.platform not in ("linux", "darwin"):
        return None
    cc = c_compiler()
    if cc is None:
        return None
    sources = [BODY_MODEL / name for name in SOURCES]
    digest = hashlib.sha256(b"".join(f.read_bytes() for f in sources + [BODY_MODEL / h for h in HEADERS]))
    digest = digest.hexdigest()[:16]
    path = kernel_dir() / f"body_kernel_{digest}.so"
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
            built = Path(tmp) / path.name
            result = subprocess.run([cc, "-shared", "-fPIC", "-O2", "-std=c99", "-DSHELLBODY_KERNEL", f"-I{BODY_MODEL}", *map(str, sources),
                                     "-o", str(built), "-lm"], capture_output=True, text=True)
            if result.returncode != 0:
                warnings.warn(f"the C kernel did not compile ({result.stderr.strip().splitlines()[-1:]}); "
                              "the NumPy code runs instead", stacklevel=2)
                return None
            os.replace(built, path)   # atomic: concurrent processes see the whole file or none
    lib = ctypes.CDLL(str(path))
    lib.body_evaluate.restype = None
    lib.body_evaluate.argtypes = [ctypes.c_void_p] * 12   # addresses: building pointer objects costs more
    lib.body_model_work_size.restype = ctypes.c_int
    lib.body_model_work_size.argtypes = [ctypes.POINTER(_BodyData)]
    lib.body_state_size.restype = ctypes.c_int
    lib.body_state_size.argtypes = [ctypes.POINTER(_BodyData)]
    lib.body_model_init.restype = lib.body_state_bind.restype = None
    lib.body_model_init.argtypes = [ctypes.POINTER(_BodyModel), ctypes.POINTER(_BodyData), _P, _P, _P]
    lib.body_state_bind.argtypes = [ctypes.POINTER(_BodyState), _P, ctypes.c_int]
    lib.body_advance.restype = ctypes.c_int
    lib.body_advance.argtypes = [ctypes.POINTER(_BodyModel), ctypes.POINTER(_BodyState), ctypes.c_double,
                                 ctypes.c_int]
    lib.system_state_size.restype = lib.system_work_size.restype = lib.system_step.restype = ctypes.c_int
    lib.system_state_size.argtypes = lib.system_work_size.argtypes = [ctypes.POINTER(_SystemModel)]
    lib.system_step.argtypes = [ctypes.POINTER(_SystemModel), ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                                ctypes.c_void_p]
    lib.system_measures_size.restype = ctypes.c_int
    lib.system_measures_size.argtypes = [ctypes.POINTER(_SystemModel)]
    lib.system_measures.restype = None
    lib.system_measures.argtypes = [ctypes.POINTER(_SystemModel), ctypes.c_void_p, ctypes.c_void_p]
    return lib


def _ptr(a: np.ndarray) -> ctypes.POINTER(ctypes.c_double):
    return a.ctypes.data_as(_P)   # for the struct's fields, filled once per body


class NativeBody:
    """One body's data laid out for ``body_evaluate``; keeps every array it points to alive."""

    def __init__(self, lib: ctypes.CDLL, invariants, omega2: np.ndarray, positions: np.ndarray, modal: np.ndarray):
        self.lib = lib
        m, ni = len(omega2), len(positions)
        arrays = {k: np.ascontiguousarray(getattr(invariants, k), float) for k in
                  ("S0", "S1", "Et", "J0", "J1", "J2", "Ib0", "Ib1", "Mqq")}
        arrays |= {"omega2": np.ascontiguousarray(omega2, float),
                   "if_pos": np.ascontiguousarray(positions, float).reshape(ni, 3),
                   "if_modal": np.ascontiguousarray(modal, float).reshape(ni, 6, m)}
        self._arrays = {k: (v if v.size else np.zeros(1)) for k, v in arrays.items()}   # no NULL pointers
        self.data = _BodyData(m=m, ni=ni, np=0, mass=float(invariants.mass),
                              **{k: _ptr(v) for k, v in self._arrays.items()})
        self.work = np.zeros(lib.body_model_work_size(ctypes.byref(self.data)))
        n = 6 + m
        self.n, self.ni = n, ni
        # one input buffer (R, A, q, v, damping, one spare so none is empty) and one output buffer
        # (M, h, p, A_f, G), kept for the body's life: their addresses, and so the call's arguments,
        # are fixed once, and a call copies its inputs in and its outputs out
        bounds = np.cumsum([0, 3, 9, m, n, m, 1]).tolist()
        self._out_bounds = np.cumsum([0, n * n, n, 3 * ni, 9 * ni, 6 * n * ni]).tolist()
        self._in, self._out = np.zeros(bounds[-1]), np.zeros(self._out_bounds[-1])
        i, o = self._in.ctypes.data, self._out.ctypes.data
        self._args = (ctypes.addressof(self.data), i + 8 * bounds[4], self.work.ctypes.data,
                      *(i + 8 * k for k in bounds[:4]), *(o + 8 * k for k in self._out_bounds[:5]))
        self._q, self._v, self._damping = (slice(a, b) for a, b in zip(bounds[2:5], bounds[3:6]))

    def evaluate(self, R: np.ndarray, A: np.ndarray, q: np.ndarray, v: np.ndarray, damping: np.ndarray):
        """(M, h, p, A_f, G) at (R, A, q, v) with the modal damping coefficients, in fresh arrays."""
        n, ni, buf = self.n, self.ni, self._in
        buf[:3], buf[3:12], buf[self._q], buf[self._v], buf[self._damping] = R, A.ravel(), q, v, damping
        self.lib.body_evaluate(*self._args)
        out, b = self._out.copy(), self._out_bounds
        return (out[:b[1]].reshape(n, n), out[b[1]:b[2]], out[b[2]:b[3]].reshape(ni, 3),
                out[b[3]:b[4]].reshape(ni, 3, 3), out[b[4]:].reshape(ni, 6, n))


LOAD_INPUTS = 18   # body_model.h's: F, M, dF, dM, ddF, ddM per frame

class NativeStepper:
    """A free body (no joints) stepped in C by ``body_advance``: generalized-alpha with the
    Python solver's Newton iteration and tests (:class:`.generalized_alpha.GeneralizedAlpha`), under
    its frames' loads F + dF s + ddF s^2 / 2 (s = t - t_start), global, and gravity; what the native FMU does in a
    doStep.  The co-simulation master's rigid bodies spent most of a coupling iteration in that
    solver's Python (docs/cosim.md)."""

    def __init__(self, body: NativeBody, damping: np.ndarray, gravity: np.ndarray, rho_inf: float,
                 newton_tolerance: float):
        lib, data = body.lib, body.data
        self.body, self.lib, self.m = body, lib, data.m
        self.u = np.zeros(max(LOAD_INPUTS * data.ni, 1))
        self.damping = np.ascontiguousarray(damping, float) if data.m else np.zeros(1)
        self.work = np.zeros_like(body.work)
        self.x = np.zeros(lib.body_state_size(ctypes.byref(data)))
        self.model, self.state = _BodyModel(), _BodyState()
        lib.body_model_init(ctypes.byref(self.model), ctypes.byref(data), _ptr(self.u), _ptr(self.damping),
                            _ptr(self.work))
        params = dict.fromkeys(PARAMETER_ORDER, 0.0) | dict(zip(("gx", "gy", "gz"), map(float, gravity)))
        params |= {"rho_inf": rho_inf, "newton_tolerance": newton_tolerance}   # tolerance 0: fixed substeps
        self.model.params[:] = [params[k] for k in PARAMETER_ORDER]
        m, n = data.m, 6 + data.m
        self._bounds = np.cumsum([1, 3, 9, m, n, n, n]).tolist()   # after t: R, A, q, v, vdot, a

    def advance(self, t: float, R: np.ndarray, A: np.ndarray, q: np.ndarray, v: np.ndarray, loads: np.ndarray,
                H: float, substeps: int) -> tuple[np.ndarray, ...]:
        """From (R, A, q, v) at t over H in ``substeps`` steps, the frames' loads (F, M, dF, dM, ddF, ddM
        per frame, in its frame order) from t on: (R, A, q, v, vdot, a) at t + H; accelerations consistent with
        the loads at t first, as :meth:`.GeneralizedAlpha.start` makes them."""
        x, b = self.x, self._bounds
        x[0], x[b[0]:b[1]], x[b[1]:b[2]], x[b[2]:b[3]], x[b[3]:b[4]] = t, R, A.ravel(), q, v
        self.u[:loads.size] = loads
        self.model.t_input = t
        self.lib.body_state_bind(ctypes.byref(self.state), _ptr(x), self.m)
        if not self.lib.body_advance(ctypes.byref(self.model), ctypes.byref(self.state), H, substeps):
            raise SolveError(self.model.error.decode(errors="replace"))
        return (x[b[0]:b[1]].copy(), x[b[1]:b[2]].reshape(3, 3).copy(), *(x[b[k]:b[k + 1]].copy() for k in range(2, 6)))


JOINT_KINDS = ("spherical", "revolute", "fixed", "prismatic", "driven")   # system_step.h's JOINT_* order


def _ints(values) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=np.intc) if len(values) else np.zeros(1, dtype=np.intc)


def _doubles(values) -> np.ndarray:
    a = np.ascontiguousarray(values, dtype=float)
    return a if a.size else np.zeros(1)


class NativeSystem:
    """A multibody system's generalized-alpha step in C (``system_step``): the Newton iteration of
    :class:`.generalized_alpha.GeneralizedAlpha` with its tests and constants, the bodies through
    ``body_evaluate``, the joints, frame loads and gravity.  A step of the double pendulum made some
    fifty NumPy calls per Newton iteration in Python (docs/dynamics.md).  :func:`native_system`
    says which systems it takes; a step it cannot take (no convergence, a singular matrix, a
    diverging motion) returns None, and the Python solver then takes that step and says why."""

    def __init__(self, lib: ctypes.CDLL, system, bodies: list[NativeBody], alpha, tol: float, max_iter: int,
                 reuse_rate: float):
        self.lib, self.system = lib, system
        k, c = system.stiffness_damping()
        frames = [list(b.frames) for b in system.bodies]
        ground = list(system.ground)
        joints = system.joints
        self._arrays = {
            "offsets": _ints(system.offsets),
            "joint_kind": _ints([JOINT_KINDS.index(j.kind) for j in joints]),
            "joint_a": _ints([system.index[j.body_a] for j in joints]),
            "joint_fa": _ints([frames[system.index[j.body_a]].index(j.frame_a) for j in joints]),
            "joint_b": _ints([system.index[j.body_b] if j.body_b is not None else -1 for j in joints]),
            "joint_fb": _ints([frames[system.index[j.body_b]].index(j.frame_b) if j.body_b is not None
                               else ground.index(j.frame_b) for j in joints]),
            "joint_axes": _doubles([j.axes.ravel() for j in joints]),
            "joint_turned": _ints([not np.array_equal(j.axes, np.eye(3)) for j in joints]),
            "ground_p": _doubles([system.ground[g][0] for g in ground]),
            "ground_A": _doubles([np.asarray(system.ground[g][1]).ravel() for g in ground]),
            "drive": np.zeros(max(2 * len(joints), 1)), "k": _doubles(k), "c": _doubles(c)}
        self._damping = [_doubles(b.damping) for b in system.bodies]
        self._work = [np.zeros_like(nb.work) for nb in bodies]
        self._pointers = {"data": (ctypes.c_void_p * len(bodies))(*(ctypes.addressof(nb.data) for nb in bodies)),
                          "damping": (ctypes.c_void_p * len(bodies))(*(a.ctypes.data for a in self._damping)),
                          "work": (ctypes.c_void_p * len(bodies))(*(a.ctypes.data for a in self._work))}
        self._bodies = bodies   # their data must outlive the model
        self.model = _SystemModel(nb=len(bodies), nj=len(joints), n=system.n_vel, m=system.n_constraints,
                                  alpha_m=alpha.alpha_m, alpha_f=alpha.alpha_f, beta=alpha.beta, gamma=alpha.gamma,
                                  tol=tol, reuse_rate=reuse_rate, max_iter=max_iter)
        self.model.gravity[:] = [float(x) for x in system.gravity]
        for name, a in self._arrays.items():
            setattr(self.model, name, a.ctypes.data)
        for name, a in self._pointers.items():
            setattr(self.model, name, ctypes.addressof(a))
        self._driven = [(i, j.angle) for i, j in enumerate(joints) if j.kind == "driven"]
        self._loads_key = None
        self._bind_loads()
        self.scratch = np.zeros(lib.system_work_size(ctypes.byref(self.model)))
        self.pivots = np.zeros(system.n_vel + system.n_constraints, dtype=np.intc)
        self.model.scratch, self.model.pivots = self.scratch.ctypes.data, self.pivots.ctypes.data
        size = lib.system_state_size(ctypes.byref(self.model))
        self.x, self.x1 = np.zeros(size), np.zeros(size)
        self._model_ref, self._x_address, self._x1_address = ctypes.byref(self.model), self.x.ctypes.data, \
            self.x1.ctypes.data   # fixed once: a step's call builds no ctypes objects
        nb, n = len(bodies), system.n_vel
        modes = [b.n_modes for b in system.bodies]
        self._q = np.concatenate([[0], np.cumsum(modes)]).astype(int) + 12 * nb
        self._v = int(self._q[-1])
        self._layout = (nb, n)
        self._measures_size = lib.system_measures_size(ctypes.byref(self.model))
        first, slots = MEASURE_JOINTS + 2 * len(joints), {}
        for b, names in zip(system.bodies, frames):
            slots[b.name] = (first, names)
            first += 18 * len(names)
        self._measure_layout = ({j.name: MEASURE_JOINTS + 2 * i for i, j in enumerate(joints)}, slots)

    def _bind_loads(self) -> None:
        """The frame loads' bodies and frames, again where the system's loads were replaced (an FMU
        slave sets new ones at every communication point)."""
        loads, system = self.system.loads, self.system
        key = tuple(map(id, loads))
        if key == self._loads_key:
            return
        self._loads_key = key
        index = system.index
        self._load_arrays = (_ints([index[ld.body] for ld in loads]),
                             _ints([list(system.bodies[index[ld.body]].frames).index(ld.frame) for ld in loads]),
                             np.zeros(max(6 * len(loads), 1)))
        self.model.nl = len(loads)
        self.model.load_body, self.model.load_frame, self.model.load_values = (a.ctypes.data
                                                                                for a in self._load_arrays)

    def _set_inputs(self, t: float, states, vdot: np.ndarray, a: np.ndarray, lam: np.ndarray) -> None:
        """The frame loads and drives at t, and the state in system_step's layout."""
        self._bind_loads()
        values = self._load_arrays[2]
        for i, load in enumerate(self.system.loads):
            values[6 * i:6 * i + 3], values[6 * i + 3:6 * i + 6] = load.force(t), load.torque(t)
        drive = self._arrays["drive"]
        for i, angle in self._driven:
            drive[2 * i:2 * i + 2] = angle(t)[:2]
        np.concatenate([*(b.R for b in states), *(b.A.ravel() for b in states), *(b.q for b in states),
                        *(b.v for b in states), vdot, a, lam], out=self.x)

    def step(self, t: float, states, vdot: np.ndarray, a: np.ndarray, lam: np.ndarray, h: float):
        """From the bodies' states (R, A, q, v) and vdot, a, lambda at t: ((R, A, q) per body, v, vdot, a,
        lambda, Newton iterations) at t + h, or None where C could not take the step; and the residual
        evaluations and inversions it spent."""
        self._set_inputs(t + h, states, vdot, a, lam)
        nb, n = self._layout
        q, v = self._q, self._v
        self.model.evaluations = self.model.factorizations = 0
        its = self.lib.system_step(self._model_ref, self._x_address, t + h, h, self._x1_address)
        spent = (self.model.evaluations, self.model.factorizations)
        if its < 0:
            return None, spent
        y = self.x1.copy()
        bodies = [(y[3 * i:3 * i + 3], y[3 * nb + 9 * i:3 * nb + 9 * i + 9].reshape(3, 3), y[q[i]:q[i + 1]])
                  for i in range(nb)]
        return (bodies, y[v:v + n], y[v + n:v + 2 * n], y[v + 2 * n:v + 3 * n], y[v + 3 * n:], its), spent

    @property
    def error(self) -> str:
        return self.model.error.decode(errors="replace")

    def measures(self, s) -> "NativeMeasures":
        """What a run records of the state ``s`` (a StepState), in one call (``system_measures``)."""
        self._set_inputs(s.t, s.bodies, s.vdot, s.a, s.lam)
        out = np.empty(self._measures_size)
        self.lib.system_measures(self._model_ref, self._x_address, out.ctypes.data)
        return NativeMeasures(out, self._measure_layout, s)


MEASURE_JOINTS = 7   # system_step.h: the scalars before the joints' angles and rates


class NativeMeasures:
    """:class:`.measures.Measures` of one state from ``system_measures``'s output (same attributes)."""

    def __init__(self, out: np.ndarray, layout: tuple[dict, dict], state):
        self._out, (self._joints, self._frames), self.state = out, layout, state
        self.kinetic, self.strain, self.potential, self.residual = (float(x) for x in out[:4])
        self.power = (*(float(x) for x in out[4:7]), 0.0)   # no stiffened body steps in C

    def joint(self, name: str) -> tuple[float, float]:
        i = self._joints[name]
        return float(self._out[i]), float(self._out[i + 1])

    def _slot(self, body: str, frame: str) -> int:
        first, names = self._frames[body]
        return first + 18 * names.index(frame)

    def frame_position(self, body: str, frame: str) -> np.ndarray:
        i = self._slot(body, frame)
        return self._out[i:i + 3]

    def interface_loads(self, body: str) -> np.ndarray:
        first, names = self._frames[body]
        return self._out[first:first + 18 * len(names)].reshape(len(names), 18)[:, 12:].ravel()


def native_system(system, alpha, tol: float, max_iter: int, reuse_rate: float) -> NativeSystem | None:
    """The C step of ``system``, or None where it stays in Python: no C kernel, a body without it
    (``use_kernel`` off) or with geometric stiffening, or controllers (their torques depend on the
    joint angles; the step checks again, as a scene may add them later)."""
    lib = library()
    if lib is None or system.controllers or any(b.stiffened or b.native is None for b in system.bodies):
        return None
    return NativeSystem(lib, system, [b.native for b in system.bodies], alpha, tol, max_iter, reuse_rate)
