"""Radau IIA (order 5) with error control on the index-1 form of the constrained equations.

The index-3 equations M vdot + C^T lambda = Q - h, g(x, t) = 0 (paper Eq. 88-92)
become an ODE by differentiating the joints twice, with Baumgarte's velocity-
and position-level stabilisation (Baumgarte 1972) so that drift decays:

    [M  C^T] [vdot  ]   [Q - h                                      ]
    [C   0 ] [lambda] = [Q_c - 2 a (C v + g_t) - a^2 g              ]

with Q_c = -d/dt (C v + g_t) at fixed v.  Velocities and multipliers are those of
the index-1 system, so they converge with the positions (an index-3 scheme's
multipliers and velocities converge only at first order on its first steps).

Orientations are integrated as rotation vectors phi about a reference A_0 per
body, A = A_0 exp(skew(phi)), phidot = dexp^-1(phi) Omega (right trivialisation,
the Lie-group RKMK idea); the reference moves to the current orientation when
|phi| passes PHI_RECENTRE, and the integrator restarts there (Radau is a
one-step method, so a restart costs a new Jacobian and nothing else).

The Radau IIA method is SciPy's (Hairer & Wanner's RADAU5 algorithm: L-stable,
so the stiff Craig-Bampton modes are damped where they are not resolved, and
error-controlled with rtol = atol = ``tol``).  Output states at requested times
come from its dense output.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.integrate import Radau

from ..errors import SolveError
from ..rigid_motion import skew
from .flexible_body import rotation_matrix
from .generalized_alpha import StepState, _split, consistent_accelerations, project_velocities
from .system import BodyState, MultibodySystem

PHI_RECENTRE = 1.0   # rad


def dexp_inv(phi: np.ndarray) -> np.ndarray:
    """T^-1 with Omega = T(phi) phidot for A = A_0 exp(skew(phi)):
    I + W/2 + (1/a^2 - (1 + cos a) / (2 a sin a)) W^2, W = skew(phi)."""
    a = float(np.linalg.norm(phi))
    W = skew(phi)
    c = 1.0 / 12.0 if a < 1e-4 else 1.0 / a**2 - (1 + np.cos(a)) / (2 * a * np.sin(a))
    return np.eye(3) + 0.5 * W + c * (W @ W)


class RadauIntegrator:
    """Integrates a :class:`MultibodySystem` to requested output times (see module doc)."""

    def __init__(self, system: MultibodySystem, tol: float = 1e-6, baumgarte: float = 50.0,
                 max_step: float = np.inf):
        if not tol > 0:
            raise SolveError(f"the Radau tolerance must be positive, got {tol}")
        self.system, self.tol, self.alpha, self.max_step = system, tol, baumgarte, max_step
        self.evaluations = self.steps = self.jacobians = 0
        self._last: tuple = (None, None, None, None)   # (t, y, vdot, lambda) of the last right-hand side
        # the power of a state needs its multipliers for driven joints (lambda . g_t) and its
        # accelerations for stiffened bodies (K_geo), and neither else (dynamics.measures)
        self._power_uses_accelerations = any(j.kind == "driven" for j in system.joints) or \
            any(b.stiffened for b in system.bodies)

    def start(self, t0: float, bodies: list[BodyState]) -> StepState:
        bodies = project_velocities(self.system, t0, bodies)
        vdot, lam = consistent_accelerations(self.system, t0, bodies)
        return StepState(t0, bodies, vdot, vdot.copy(), lam)

    def _bodies(self, y: np.ndarray, refs: list[np.ndarray]) -> list[BodyState]:
        sys_ = self.system
        x, v = y[:sys_.n_vel], y[sys_.n_vel:]
        return [BodyState(xi[:3].copy(), A0 @ rotation_matrix(xi[3:6]), xi[6:].copy(), vi.copy())
                for xi, vi, A0 in zip(_split(sys_, x), _split(sys_, v), refs)]

    def accelerations(self, t: float, bodies: list[BodyState]) -> tuple[np.ndarray, np.ndarray]:
        """vdot and lambda of the stabilised index-1 system at t."""
        sys_ = self.system
        if sys_.n_constraints == 0:
            return consistent_accelerations(sys_, t, bodies)
        sol = np.linalg.solve(*self._index1(t, bodies)[:2])
        return sol[:sys_.n_vel], sol[sys_.n_vel:]

    def _index1(self, t: float, bodies: list[BodyState]):
        """The KKT matrix, its right-hand side, and C.  Q_c by a forward difference along the motion
        (relative error of order eps, far below any tolerance this integrator takes)."""
        sys_ = self.system
        configs = sys_.configure(bodies)
        M = sys_.mass(bodies, configs)
        g, C, gt = sys_.constraints(bodies, t, configs)
        v = sys_.velocities(bodies)
        eps = 1e-7
        moved = [b.moved(eps * vi) for b, vi in zip(bodies, _split(sys_, v))]
        _, Cm, gtm = sys_.constraints(moved, t + eps, sys_.configure(moved))
        cv = C @ v + gt
        qc = -(Cm @ v + gtm - cv) / eps
        a = self.alpha
        rhs = np.concatenate([sys_.forces(bodies, t, configs=configs), qc - 2 * a * cv - a * a * g])
        m = sys_.n_constraints
        return np.block([[M, C.T], [C, np.zeros((m, m))]]), rhs, C

    def _rhs(self, refs):
        sys_ = self.system

        def f(t: float, y: np.ndarray) -> np.ndarray:
            self.evaluations += 1
            bodies = self._bodies(y, refs)
            vdot, lam = self.accelerations(t, bodies)
            self._last = (t, y.copy(), vdot, lam)
            xdot = np.concatenate([np.concatenate([b.v[:3], dexp_inv(xi[3:6]) @ b.v[3:6], b.v[6:]])
                                   for b, xi in zip(bodies, _split(sys_, y[:sys_.n_vel]))])
            return np.concatenate([xdot, vdot])
        return f

    def _jacobian(self, refs):
        """df/dy with M and C frozen: the modal stiffness and damping and the Baumgarte terms through
        the KKT inverse, and the kinematic blocks dx/dt = (Rdot, dexp^-1(phi) Omega, qdot); the
        gyroscopic and geometric terms are left out (Radau's Newton iteration tolerates it)."""
        sys_ = self.system
        n, m = sys_.n_vel, sys_.n_constraints
        k, c = sys_.stiffness_damping()

        def jac(t: float, y: np.ndarray) -> np.ndarray:
            bodies = self._bodies(y, refs)
            J = np.zeros((2 * n, 2 * n))
            for i, xi in enumerate(_split(sys_, y[:n])):
                o = sys_.offsets[i]
                J[o:sys_.offsets[i + 1], n + o:n + sys_.offsets[i + 1]] = np.eye(sys_.offsets[i + 1] - o)
                J[o + 3:o + 6, n + o + 3:n + o + 6] = dexp_inv(xi[3:6])
            if m == 0:
                M = sys_.mass(bodies)
                J[n:, :n] = -np.linalg.solve(M, np.diag(k))
                J[n:, n:] = -np.linalg.solve(M, np.diag(c))
                return J
            K, _, C = self._index1(t, bodies)
            a = self.alpha
            rhs = np.block([[-np.diag(k), -np.diag(c)], [-a * a * C, -2 * a * C]])
            J[n:] = np.linalg.solve(K, rhs)[:n]
            return J
        return jac

    def _state(self, t: float, y: np.ndarray, refs: list[np.ndarray]) -> StepState:
        """The state at (t, y); the accelerations and multipliers of the last right-hand side where it
        was evaluated there (Radau's last evaluation in a step is at the step's end)."""
        bodies = self._bodies(y, refs)
        last_t, last_y, vdot, lam = self._last
        if not (last_t == t and np.array_equal(last_y, y)):
            vdot, lam = self.accelerations(t, bodies)
        return StepState(t, bodies, vdot, vdot.copy(), lam)

    def _power_integral(self, power: Callable[[StepState], float], dense, a: float, b: float, y_b: np.ndarray,
                        p_a: float, refs) -> tuple[Callable[[float, float], float], float]:
        """The integral of ``power`` along the internal step [a, b] between any two of its times, and
        the power at b: the quadratic through the power at a (``p_a``), at the step's middle (on the
        dense output) and at b (the state y_b), integrated; over the whole step, Simpson's rule."""
        mid, half = 0.5 * (a + b), 0.5 * (b - a)
        if self._power_uses_accelerations:
            middle = self._state(mid, dense(mid), refs)
        else:   # no multiplier or acceleration enters the power: spare the middle its KKT solve
            zeros = np.zeros(self.system.n_vel)
            middle = StepState(mid, self._bodies(dense(mid), refs), zeros, zeros, np.zeros(self.system.n_constraints))
        values = [p_a, power(middle), power(self._state(b, y_b, refs))]
        c0, c1, c2 = values[1], (values[2] - values[0]) / 2, (values[0] - 2 * values[1] + values[2]) / 2

        def antiderivative(t: float) -> float:   # of c0 + c1 x + c2 x^2, x = (t - mid) / half in [-1, 1]
            x = (t - mid) / half
            return half * x * (c0 + x * (c1 / 2 + x * c2 / 3))

        def integral(t0: float, t1: float) -> float:
            return antiderivative(t1) - antiderivative(t0)
        return integral, values[-1]

    def run(self, s: StepState, times: np.ndarray, power: Callable[[StepState], float] | None = None):
        """Yield the state at each of ``times`` (increasing, after s.t); with ``power`` (of a
        state), (state, the integral of the power since the last state): along every internal step
        (:meth:`_power_integral`), split at the output times, so that it does not depend on how far
        apart they are."""
        sys_ = self.system
        times = np.asarray(times, float)
        k, h, work = 0, None, 0.0
        p_end = power(s) if power is not None else None   # at the end of the last internal step
        while k < len(times):
            refs = [b.A.copy() for b in s.bodies]
            y0 = np.concatenate([np.concatenate([np.concatenate([b.R, np.zeros(3), b.q]) for b in s.bodies]),
                                 sys_.velocities(s.bodies)])
            first = None if h is None else min(h, times[-1] - s.t)
            self._last = (None, None, None, None)   # its y was about the last references
            solver = Radau(self._rhs(refs), s.t, y0, times[-1], rtol=self.tol, atol=self.tol,
                           max_step=self.max_step, first_step=first, jac=self._jacobian(refs))
            while k < len(times):
                message = solver.step()
                if solver.status == "failed":
                    raise SolveError(f"t = {solver.t:.6g}: the Radau integrator failed: {message}")
                self.steps += 1
                dense, start = solver.dense_output(), solver.t_old
                if power is not None:
                    integral, p_end = self._power_integral(power, dense, solver.t_old, solver.t, solver.y, p_end,
                                                           refs)
                while k < len(times) and times[k] <= solver.t + 1e-12 * max(1.0, abs(solver.t)):
                    out = self._state(float(times[k]), dense(times[k]), refs)
                    if power is None:
                        yield out
                    else:
                        yield out, work + integral(start, out.t)
                        work, start = 0.0, out.t
                    k += 1
                if power is not None and k < len(times):
                    work += integral(start, solver.t)
                phi = solver.y[:sys_.n_vel]
                if max(np.linalg.norm(xi[3:6]) for xi in _split(sys_, phi)) > PHI_RECENTRE:
                    s, h = self._state(solver.t, solver.y, refs), solver.step_size
                    break
            self.jacobians += solver.njev
