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

from dataclasses import dataclass, field

import numpy as np

from ..reduction.invariants import InertiaInvariants
from ..rigid_motion import skew, spin_weights

_I3 = np.eye(3)


@dataclass(frozen=True)
class BodyFrame:
    """A frame on a body: undeformed position in the floating frame and its modal motion (6, M)."""

    position: np.ndarray
    modal: np.ndarray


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

    def mass_matrix(self, A: np.ndarray, q: np.ndarray) -> np.ndarray:
        inv, m = self.invariants, self.n_modes
        M = np.zeros((6 + m, 6 + m))
        M[:3, :3] = inv.mass * _I3
        M[:3, 3:6] = A @ inv.S(q)
        M[:3, 6:] = A @ inv.Et
        M[3:6, 3:6] = inv.J(q)
        M[3:6, 6:] = inv.Ib(q)
        M[6:, 6:] = inv.Mqq
        lower = np.tril_indices(6 + m, -1)
        M[lower] = M.T[lower]
        return M

    def quadratic_forces(self, A: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """h(A, q, v), the velocity-dependent inertia forces, plus the elastic and damping forces."""
        inv, m = self.invariants, self.n_modes
        Rd, Om, qd = v[:3], v[3:6], v[6:]
        Vb = A.T @ Rd
        S, J, Ib = inv.S(q), inv.J(q), inv.Ib(q)
        Wo, Wv = skew(Om), skew(Vb)
        h = np.empty(self.n_vel)
        if m == 0:  # rigid: Newton-Euler about the frame origin
            h[:3] = A @ (Wo @ S @ Om)
            h[3:6] = -S.T @ (Wo @ Vb) + Wo @ (S.T @ Vb + J @ Om) + Wv @ (S @ Om)
            return h
        Sd = (qd @ inv.S1.reshape(m, 9)).reshape(3, 3)
        Ibd = (qd @ inv.Ib1.reshape(m, 3 * m)).reshape(3, m)
        J2 = inv.J2.reshape(m, m, 9)
        J_k = inv.J1.reshape(m, 9) + np.einsum("l,klc->kc", q, J2 + J2.transpose(1, 0, 2))  # dJ/dq_k
        Jd = (qd @ J_k).reshape(3, 3)
        h[:3] = A @ (Sd @ Om + Wo @ S @ Om + Wo @ inv.Et @ qd)
        h[3:6] = Sd.T @ Vb - S.T @ (Wo @ Vb) + Jd @ Om + Ibd @ qd + Wo @ (S.T @ Vb + J @ Om + Ib @ qd) \
            + Wv @ (S @ Om + inv.Et @ qd)
        dT_dq = inv.S1.reshape(m, 9) @ np.outer(Vb, Om).ravel() + 0.5 * J_k @ np.outer(Om, Om).ravel() \
            + inv.Ib1.reshape(m, 3 * m) @ np.outer(Om, qd).ravel()
        h[6:] = -inv.Et.T @ (Wo @ Vb) + Ibd.T @ Om - dT_dq + self.omega2 * q + self.damping * qd
        return h

    def frame_kinematics(self, name: str, R: np.ndarray, A: np.ndarray, q: np.ndarray):
        """Global position, orientation and the (6, n_vel) velocity Jacobian of a body frame.

        The frame's point moves with R + A (x_f + Phi_t q); its orientation is
        A exp(skew(Phi_r q)).  The Jacobian maps v to the
        frame's global (velocity, angular velocity), and its transpose maps a
        global (force, torque) on the frame to generalised forces.
        """
        f = self.frames[name]
        x = f.position + f.modal[:3] @ q
        theta = f.modal[3:] @ q
        p = R + A @ x
        Af = A @ rotation_matrix(theta)
        G = np.zeros((6, self.n_vel))
        G[:3, :3] = _I3
        G[:3, 3:6] = -A @ skew(x)
        G[:3, 6:] = A @ f.modal[:3]
        G[3:, 3:6] = A
        G[3:, 6:] = A @ f.modal[3:]
        return p, Af, G

    def gravity_forces(self, A: np.ndarray, q: np.ndarray, g: np.ndarray) -> np.ndarray:
        """Generalised gravity: the first block column of M(q) applied to g (a uniform acceleration field)."""
        inv = self.invariants
        ga = A.T @ g
        return np.concatenate([inv.mass * g, inv.S(q).T @ ga, inv.Et.T @ ga])

    def kinetic_energy(self, A: np.ndarray, q: np.ndarray, v: np.ndarray) -> float:
        return 0.5 * float(v @ self.mass_matrix(A, q) @ v)

    def strain_energy(self, q: np.ndarray) -> float:
        return 0.5 * float(np.sum(self.omega2 * q * q))

    def momenta(self, R: np.ndarray, A: np.ndarray, q: np.ndarray, v: np.ndarray):
        """Linear momentum and angular momentum about the global origin, both global."""
        inv = self.invariants
        Vb, Om, qd = A.T @ v[:3], v[3:6], v[6:]
        pV = inv.mass * Vb + inv.S(q) @ Om + inv.Et @ qd
        pO = inv.S(q).T @ Vb + inv.J(q) @ Om + inv.Ib(q) @ qd
        P = A @ pV
        return P, np.cross(R, P) + A @ pO


def rotation_matrix(theta: np.ndarray) -> np.ndarray:
    """exp(skew(theta)) by Rodrigues' formula."""
    angle = float(np.linalg.norm(theta))
    W = skew(theta)
    if angle < 1e-8:
        return _I3 + W + 0.5 * W @ W
    return _I3 + np.sin(angle) / angle * W + (1 - np.cos(angle)) / angle**2 * W @ W
