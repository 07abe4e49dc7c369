"""Equations of motion of a floating-frame body (paper Eq. 87), rigid or flexible.

Configuration: frame origin R (global), orientation A (body to global), modal
coordinates q (M).  Velocities v = (Rdot global, Omega in the body frame,
qdot).  With the kinetic energy T = v^T M(q) v / 2 from the inertia
invariants (:mod:`shellbody.reduction.invariants`), Lagrange's equations in
these quasi-velocities (Kirchhoff's form: d/dt dT/dOmega + Omega x dT/dOmega
+ V_b x dT/dV_b = torque, V_b = A^T Rdot) give

    M(q) vdot + h(A, q, v) + [0; 0; K q + C qdot] = Q

    M(q) = [[m I,    A S,   A Et ],
            [S^T A^T, J,    Ib   ],
            [Et^T A^T, Ib^T, Mqq ]]

and the quadratic velocity vector h (Q_v of Eq. 87) below, which includes the
gyroscopic terms of both the membrane (rho t) and the bending (rho t^3/12)
inertia.  Everything costs O(M^2) per evaluation.  The orientation is kept as a
rotation matrix and updated on SO(3) (no Euler angles, so no singularity).
A rigid body is the case M = 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from ..reduction.invariants import InertiaInvariants
from ..rigid_motion import cross3, skew, spin_weights

if TYPE_CHECKING:
    from .native_kernel import NativeStepper

_I3 = np.eye(3)


@dataclass(frozen=True)
class BodyFrame:
    """A frame on a body: undeformed position in the floating frame and its modal motion (6, M)."""

    position: np.ndarray
    modal: np.ndarray


@dataclass(frozen=True)
class BodyConfiguration:
    """What one configuration (R, A, q) of a body gives, each computed once per Newton iteration:
    the mass matrix in the velocity coordinates (Rdot global), S(q), every frame's pose (p, A_f, G),
    and either the body-axes mass M_b(q) (on V_b = A^T Rdot, Omega, qdot; NumPy path) or, from the C
    kernel, the quadratic forces h at the velocities it was made with."""

    mass: np.ndarray
    S: np.ndarray
    frames: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
    body_mass: np.ndarray | None = None
    quadratic: np.ndarray | None = None


@dataclass
class FloatingBody:
    name: str
    invariants: InertiaInvariants
    omega2: np.ndarray                       # (M,) modal stiffness K_qq = diag(omega2)
    damping: np.ndarray                      # (M,) modal damping C_qq = diag(damping)
    frames: dict[str, BodyFrame] = field(default_factory=dict)
    # geometric stiffening (empty: off): modal K_sigma per unit spin component, per unit frame load
    # and (a frame attached to an interface) per unit frame acceleration (Omega_dot, A^T (a - g))
    geometric_spin: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
    geometric_loads: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
    geometric_accel: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
    # the C kernel where one can be built (:mod:`.native_kernel`); False: always the NumPy code
    use_kernel: bool = True

    @property
    def stiffened(self) -> bool:
        return self.geometric_spin.size > 0

    def geometric_matrix(self, omega: np.ndarray, loads: np.ndarray | None,
                         accel: np.ndarray | None = None) -> np.ndarray:
        """(M, M) geometric stiffness of the modes for the body-axes angular velocity ``omega``, the
        frame loads (6 per frame, body axes; None: the spin alone) and the frame's acceleration
        ``accel`` = (Omega_dot, A^T (a - g)) (None: left out; used by attached frames only)."""
        Kg = np.tensordot(spin_weights(omega), self.geometric_spin, axes=1)
        if loads is not None and self.geometric_loads.size:
            Kg = Kg + np.tensordot(loads, self.geometric_loads, axes=1)
        if accel is not None and self.geometric_accel.size:
            Kg = Kg + np.tensordot(accel, self.geometric_accel, axes=1)
        return Kg

    def geometric_accel_jacobian(self, A: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(M, 6) d(K_geo q)/d(Rddot, Omega_dot): the frame-acceleration part of the geometric stiffness
        forces depends on the accelerations directly (a = (Omega_dot, A^T (Rddot - g)))."""
        P = np.tensordot(self.geometric_accel, q, axes=([2], [0]))   # (6, M): K_accel,k q
        return np.hstack([P[3:].T @ A.T, P[:3].T])

    def acceleration_inertia(self, A: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(n_vel, n_vel) what the frame-acceleration stiffening adds to the mass matrix: P with
        P[6:, :6] = :meth:`geometric_accel_jacobian` (``reduction.validity.inertia_left``)."""
        P = np.zeros((self.n_vel, self.n_vel))
        if self.geometric_accel.size:
            P[6:, :6] = self.geometric_accel_jacobian(A, q)
        return P

    @property
    def n_modes(self) -> int:
        return len(self.omega2)

    @property
    def n_vel(self) -> int:
        return 6 + self.n_modes

    @staticmethod
    def from_reduced(name: str, reduced, damping: np.ndarray | None = None) -> "FloatingBody":
        """The floating body of a :class:`~shellbody.reduction.reduced_body.ReducedBody`, frames = interfaces."""
        return FloatingBody(name, reduced.invariants, reduced.omega2,
                            np.zeros(reduced.n_modes) if damping is None else np.asarray(damping, float),
                            {k: BodyFrame(f.position, f.modal) for k, f in reduced.interfaces.items()},
                            reduced.geometric_spin, reduced.geometric_loads, reduced.geometric_accel)

    @staticmethod
    def rigid(name: str, mass: float, inertia: np.ndarray, frames: dict[str, np.ndarray]) -> "FloatingBody":
        """A rigid body with its frame origin at the centre of mass; ``inertia`` about it, body axes."""
        z3, e = np.zeros((0, 3, 3)), np.zeros((3, 0))
        inv = InertiaInvariants(mass=float(mass), S0=np.zeros((3, 3)), S1=z3, Et=e, J0=np.asarray(inertia, float),
                                J1=z3, J2=np.zeros((0, 0, 3, 3)), Ib0=e, Ib1=np.zeros((0, 3, 0)),
                                Mqq=np.zeros((0, 0)), J0_membrane=np.asarray(inertia, float),
                                J0_bending=np.zeros((3, 3)))
        return FloatingBody(name, inv, np.zeros(0), np.zeros(0),
                            {k: BodyFrame(np.asarray(p, float), np.zeros((6, 0))) for k, p in frames.items()})

    def configure(self, R: np.ndarray, A: np.ndarray, q: np.ndarray, v: np.ndarray | None = None
                  ) -> BodyConfiguration:
        """The mass matrices and all frame poses at (R, A, q), frames batched; given the velocities v,
        the C kernel (:mod:`.native_kernel`) computes them with the quadratic forces in one call."""
        if v is not None and self._native is not None:
            M, h, p, Af, G = self._native.evaluate(R, A, q, v, self.damping)
            return BodyConfiguration(M, self.invariants.S(q),
                                     {k: (p[i], Af[i], G[i]) for i, k in enumerate(self._frame_arrays[0])},
                                     quadratic=h)
        Mb = self._body_mass(q)
        return BodyConfiguration(self._rotated(Mb, A), Mb[:3, 3:6], self.frame_poses(R, A, q), body_mass=Mb)

    @cached_property
    def _native(self):
        if not self.use_kernel:
            return None
        from .native_kernel import NativeBody, library

        lib = library()
        if lib is None:
            return None
        _, position, modal = self._frame_arrays
        return NativeBody(lib, self.invariants, self.omega2, position, modal)

    @property
    def native(self):
        """This body's data laid out for the C kernel (:class:`.native_kernel.NativeBody`), or None
        without it."""
        return self._native

    def native_stepper(self, gravity: np.ndarray, rho_inf: float, newton_tolerance: float) -> NativeStepper | None:
        """This body alone, free, stepped in C (:class:`.native_kernel.NativeStepper`), its frames in
        the order of ``frames``; None without the C kernel."""
        if self._native is None:
            return None
        from .native_kernel import NativeStepper

        return NativeStepper(self._native, self.damping, gravity, rho_inf, newton_tolerance)

    @cached_property
    def _mass_polynomial(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """M_b(q) = B0 + sum_k q_k B1_k + (sum_kl q_k q_l J2_kl in the J block), and
        dM_b/dq_k = B1_k + (sum_l q_l (J2_kl + J2_lk) in the J block): B0 (n, n), B1 (M, n, n),
        J2 as (M, 9M) and J2 + J2^T as (l, k c) (M, 9M)."""
        inv, m, n = self.invariants, self.n_modes, self.n_vel
        B0 = np.zeros((n, n))
        B0[:3, :3] = inv.mass * _I3
        B0[:3, 3:6], B0[:3, 6:], B0[3:6, 3:6], B0[3:6, 6:], B0[6:, 6:] = inv.S0, inv.Et, inv.J0, inv.Ib0, inv.Mqq
        B1 = np.zeros((m, n, n))
        B1[:, :3, 3:6], B1[:, 3:6, 3:6], B1[:, 3:6, 6:] = inv.S1, inv.J1, inv.Ib1
        for B in (B0[None], B1):   # the lower triangle mirrors the upper one
            B[:, 3:, :3] = np.swapaxes(B[:, :3, 3:], 1, 2)
            B[:, 6:, 3:6] = np.swapaxes(B[:, 3:6, 6:], 1, 2)
        J2 = inv.J2.reshape(m, m, 9)
        return B0, B1, J2.reshape(m, 9 * m), (J2 + J2.transpose(1, 0, 2)).transpose(1, 0, 2).reshape(m, 9 * m)

    def _body_mass(self, q: np.ndarray) -> np.ndarray:
        B0, B1, J2, _ = self._mass_polynomial
        m, n = self.n_modes, self.n_vel
        if not m:
            return B0
        Mb = B0 + (q @ B1.reshape(m, n * n)).reshape(n, n)
        Mb[3:6, 3:6] += (q @ (q @ J2).reshape(m, 9)).reshape(3, 3)
        return Mb

    @staticmethod
    def _rotated(Mb: np.ndarray, A: np.ndarray) -> np.ndarray:
        """M on (Rdot global, Omega, qdot): the translation rows and columns of M_b turned by A."""
        M = Mb.copy()
        M[:3, 3:] = A @ Mb[:3, 3:]
        M[3:, :3] = M[:3, 3:].T
        return M

    @cached_property
    def _frame_arrays(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        names = list(self.frames)
        if not names:
            return names, np.zeros((0, 3)), np.zeros((0, 6, self.n_modes))
        return (names, np.array([self.frames[k].position for k in names]),
                np.array([self.frames[k].modal for k in names]))

    def frame_poses(self, R: np.ndarray, A: np.ndarray, q: np.ndarray) -> dict:
        """Every frame's (p, A_f, G) of :meth:`frame_kinematics`, the frames batched (a body has few)."""
        names, position, modal = self._frame_arrays
        G = np.zeros((len(names), 6, self.n_vel))
        G[:, :3, :3] = _I3
        G[:, 3:, 3:6] = A
        if self.n_modes:
            x = position + modal[:, :3] @ q
            G[:, :3, 6:] = A @ modal[:, :3]
            G[:, 3:, 6:] = A @ modal[:, 3:]
            orientations = [A @ rotation_matrix(theta) for theta in modal[:, 3:] @ q]
        else:
            x, orientations = position, [A] * len(names)
        p = R + x @ A.T
        G[:, :3, 3:6] = -A @ skew(x)
        return {k: (p[i], orientations[i], G[i]) for i, k in enumerate(names)}

    def mass_matrix(self, A: np.ndarray, q: np.ndarray) -> np.ndarray:
        return self._rotated(self._body_mass(q), A)

    def quadratic_forces(self, A: np.ndarray, q: np.ndarray, v: np.ndarray,
                         config: BodyConfiguration | None = None) -> np.ndarray:
        """h(A, q, v), the velocity-dependent inertia forces, plus the elastic and damping forces
        (``config``: :meth:`configure` at this A, q and v, whose mass or forces are reused).

        With w = (V_b, Omega, qdot) and p = M_b w: h_V = A (Mdot_b w + Omega x (p_V - m V_b)),
        h_Omega = (Mdot_b w)_Omega - S^T (Omega x V_b) + Omega x p_Omega + V_b x p_V,
        h_q = (Mdot_b w)_q - Et^T (Omega x V_b) - dT/dq + K q + C qdot, Mdot_b = sum_k qdot_k dM_b/dq_k
        (Kirchhoff's equations in quasi-velocities, module doc)."""
        if config is not None and config.quadratic is not None:
            return config.quadratic
        inv, m, n = self.invariants, self.n_modes, self.n_vel
        Mb = config.body_mass if config is not None else self._body_mass(q)
        Om, qd = v[3:6], v[6:]
        w = v.copy()
        w[:3] = Vb = A.T @ v[:3]
        p = Mb @ w
        om_vb = cross3(Om, Vb)
        h = np.empty(n)
        if m == 0:  # rigid: Newton-Euler about the frame origin
            h[:3] = A @ cross3(Om, p[:3] - inv.mass * Vb)
            h[3:6] = -Mb[:3, 3:6].T @ om_vb + cross3(Om, p[3:6]) + cross3(Vb, p[:3])
            return h
        # dM_b/dq_k w = B1_k w + (J_k Omega in the Omega rows), J_k = sum_l q_l (J2_kl + J2_lk): one
        # product with B1 serves Mdot_b w = sum_k qdot_k dM_b/dq_k w and dT/dq_k = (dM_b/dq_k w) . w / 2
        _, B1, _, J2 = self._mass_polynomial
        B1w = (B1.reshape(m * n, n) @ w).reshape(m, n)
        JOm = (q @ J2).reshape(m, 3, 3) @ Om
        Mdot_w = qd @ B1w
        Mdot_w[3:6] += qd @ JOm
        dT_dq = 0.5 * (B1w @ w + JOm @ Om)
        h[:3] = A @ (Mdot_w[:3] + cross3(Om, p[:3] - inv.mass * Vb))
        h[3:6] = Mdot_w[3:6] - Mb[:3, 3:6].T @ om_vb + cross3(Om, p[3:6]) + cross3(Vb, p[:3])
        h[6:] = Mdot_w[6:] - inv.Et.T @ om_vb - dT_dq + self.omega2 * q + self.damping * qd
        return h

    def frame_kinematics(self, name: str, R: np.ndarray, A: np.ndarray, q: np.ndarray):
        """Global position, orientation and the (6, n_vel) velocity Jacobian of a body frame.

        The frame's point moves with R + A (x_f + Phi_t q); its orientation is
        A exp(skew(Phi_r q)).  The Jacobian maps v to the
        frame's global (velocity, angular velocity), and its transpose maps a
        global (force, torque) on the frame to generalised forces.
        """
        return self.frame_poses(R, A, q)[name]

    def gravity_forces(self, A: np.ndarray, q: np.ndarray, g: np.ndarray,
                       config: BodyConfiguration | None = None) -> np.ndarray:
        """Generalised gravity: the first block column of M(q) applied to g (a uniform acceleration field)."""
        inv = self.invariants
        ga = A.T @ g
        S = config.S if config is not None else inv.S(q)
        return np.concatenate([inv.mass * g, S.T @ ga, inv.Et.T @ ga])

    def kinetic_energy(self, A: np.ndarray, q: np.ndarray, v: np.ndarray) -> float:
        return 0.5 * float(v @ self.mass_matrix(A, q) @ v)

    def strain_energy(self, q: np.ndarray) -> float:
        return 0.5 * float(self.omega2 @ (q * q))

    def momenta(self, R: np.ndarray, A: np.ndarray, q: np.ndarray, v: np.ndarray):
        """Linear momentum and angular momentum about the global origin, both global."""
        inv = self.invariants
        Vb, Om, qd = A.T @ v[:3], v[3:6], v[6:]
        pV = inv.mass * Vb + inv.S(q) @ Om + inv.Et @ qd
        pO = inv.S(q).T @ Vb + inv.J(q) @ Om + inv.Ib(q) @ qd
        P = A @ pV
        return P, np.cross(R, P) + A @ pO


def rotation_matrix(theta: np.ndarray) -> np.ndarray:
    """exp(skew(theta)) = I + sin(a)/a W + (1 - cos a)/a^2 W^2 (Rodrigues), W^2 = theta theta^T - a^2 I.

    Written on Python floats: the integrators call it a dozen times a step on 3-vectors, where
    NumPy's per-call overhead is most of the cost."""
    x, y, z = theta.tolist()
    a2 = x * x + y * y + z * z
    if a2 < 1e-16:
        s, c = 1.0, 0.5
    else:
        a = math.hypot(x, y, z)   # finite where a2 overflows: a diverging iterate gives NaN, not an exception
        s, c = math.sin(a) / a, (1.0 - math.cos(a)) / a2
    xy, xz, yz = c * x * y, c * x * z, c * y * z
    return np.array([[1.0 - c * (y * y + z * z), xy - s * z, xz + s * y],
                     [xy + s * z, 1.0 - c * (x * x + z * z), yz - s * x],
                     [xz - s * y, yz + s * x, 1.0 - c * (x * x + y * y)]])
