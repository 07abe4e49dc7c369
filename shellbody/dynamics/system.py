"""A multibody system: floating bodies, ground frames, joints and loads (paper Eq. 88-92).

The state holds, per body, the frame origin R, the orientation A, the modal
coordinates q and the velocities v = (Rdot, Omega_body, qdot).  The system
supplies the block-diagonal mass M, the force vector Q - h (applied,
gravity, quadratic-velocity, elastic and damping forces), and the stacked
constraint residual g with its Jacobian C_v = dg/dv.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..errors import SceneError
from .flexible_body import BodyConfiguration, FloatingBody, rotation_matrix
from .joints import FramePose, Joint


@dataclass
class BodyState:
    R: np.ndarray
    A: np.ndarray
    q: np.ndarray
    v: np.ndarray

    def copy(self) -> "BodyState":
        return BodyState(self.R.copy(), self.A.copy(), self.q.copy(), self.v.copy())

    def moved(self, dx: np.ndarray) -> "BodyState":
        """x o exp(dx): R + dR, A exp(skew(dtheta_body)), q + dq; velocities unchanged."""
        return BodyState(self.R + dx[:3], self.A @ rotation_matrix(dx[3:6]), self.q + dx[6:], self.v.copy())


@dataclass
class FrameLoad:
    """A global force and torque, functions of t, on a body frame."""

    body: str
    frame: str
    force: Callable[[float], np.ndarray]
    torque: Callable[[float], np.ndarray]


@dataclass
class JointController:
    """A PD controller on a joint angle: torque = kp (target(t) - phi) - kd phidot about the
    global ``axis``, applied to a body frame (and, through the joint, reacted by the other side)."""

    name: str
    joint: str
    body: str
    frame: str
    axis: np.ndarray
    kp: float
    kd: float
    target: Callable[[float], float]


@dataclass
class MultibodySystem:
    bodies: list[FloatingBody]
    joints: list[Joint]
    ground: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)   # name -> (p, A)
    loads: list[FrameLoad] = field(default_factory=list)
    gravity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    controllers: list[JointController] = field(default_factory=list)

    def __post_init__(self):
        self.index = {b.name: i for i, b in enumerate(self.bodies)}
        sizes = [b.n_vel for b in self.bodies]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self.n_vel = int(self.offsets[-1])
        self.n_constraints = sum(j.size for j in self.joints)
        for j in self.joints:
            self._check_frame(j.name, j.body_a, j.frame_a)
            if j.body_b is None:
                if j.frame_b not in self.ground:
                    raise SceneError(f"joint '{j.name}': no ground frame named '{j.frame_b}'")
            else:
                self._check_frame(j.name, j.body_b, j.frame_b)
        for load in self.loads:
            self._check_frame("load", load.body, load.frame)
        for c in self.controllers:
            self._check_frame(f"controller '{c.name}'", c.body, c.frame)
            if not any(j.name == c.joint for j in self.joints):
                raise SceneError(f"controller '{c.name}': no joint named '{c.joint}'")

    def _check_frame(self, where: str, body: str, frame: str) -> None:
        if body not in self.index:
            raise SceneError(f"{where}: no body named '{body}' (bodies: {sorted(self.index)})")
        if frame not in self.bodies[self.index[body]].frames:
            raise SceneError(f"{where}: body '{body}' has no frame '{frame}' "
                             f"(frames: {sorted(self.bodies[self.index[body]].frames)})")

    def block(self, name: str) -> slice:
        i = self.index[name]
        return slice(self.offsets[i], self.offsets[i + 1])

    def velocities(self, states: list[BodyState]) -> np.ndarray:
        return np.concatenate([s.v for s in states])

    def configure(self, states: list[BodyState]) -> list[BodyConfiguration]:
        """Each body's inertia blocks, mass matrix and frame poses at these states: what one Newton
        iteration evaluates once and shares between the mass, the forces and the joints."""
        return [b.configure(s.R, s.A, s.q, s.v) for b, s in zip(self.bodies, states)]

    def pose(self, states: list[BodyState], body: str | None, frame: str,
             configs: list[BodyConfiguration] | None = None) -> FramePose:
        if body is None:
            p, A = self.ground[frame]
            return FramePose(p, A, np.zeros((6, 0)))
        i = self.index[body]
        if configs is not None:
            return FramePose(*configs[i].frames[frame])
        s = states[i]
        return FramePose(*self.bodies[i].frame_kinematics(frame, s.R, s.A, s.q))

    def mass(self, states: list[BodyState], configs: list[BodyConfiguration] | None = None) -> np.ndarray:
        M = np.zeros((self.n_vel, self.n_vel))
        for i, (b, s) in enumerate(zip(self.bodies, states)):
            sl = slice(self.offsets[i], self.offsets[i + 1])
            M[sl, sl] = configs[i].mass if configs is not None else b.mass_matrix(s.A, s.q)
        return M

    def geometric_stiffness(self, states: list[BodyState], lam: np.ndarray | None, t: float,
                            vdot: np.ndarray | None = None, configs: list[BodyConfiguration] | None = None,
                            frame_rows: list[tuple] | None = None) -> list[np.ndarray | None]:
        """Per body, the modes' geometric stiffness under its spin and, given the multipliers, its
        frame loads and, given the accelerations ``vdot``, its frame's acceleration (None for a body
        without geometric stiffening; ``frame_rows``: as in :meth:`interface_loads`)."""
        out = []
        for i, (b, s) in enumerate(zip(self.bodies, states)):
            if not b.stiffened:
                out.append(None)
                continue
            loads = self.interface_loads(states, lam, t, b.name, configs, frame_rows) if lam is not None else None
            accel = None
            if vdot is not None:
                a = vdot[self.offsets[i]:self.offsets[i] + 6]
                accel = np.concatenate([a[3:], s.A.T @ (a[:3] - self.gravity)])
            out.append(b.geometric_matrix(s.v[3:6], loads, accel))
        return out

    def forces(self, states: list[BodyState], t: float, lam: np.ndarray | None = None,
               geometric: list[np.ndarray | None] | None = None,
               configs: list[BodyConfiguration] | None = None) -> np.ndarray:
        """Q - h: applied and gravity forces minus quadratic-velocity, elastic and damping forces, and
        minus the geometric stiffness forces of stiffened bodies (their frame loads from ``lam``;
        ``geometric``: :meth:`geometric_stiffness` already evaluated for these states; ``configs``:
        :meth:`configure` of these states)."""
        f = np.zeros(self.n_vel)
        if geometric is None:
            geometric = self.geometric_stiffness(states, lam, t, configs=configs)
        for i, (b, s) in enumerate(zip(self.bodies, states)):
            sl = slice(self.offsets[i], self.offsets[i + 1])
            config = configs[i] if configs is not None else None
            f[sl] = -b.quadratic_forces(s.A, s.q, s.v, config)
            if self.gravity.any():
                f[sl] += b.gravity_forces(s.A, s.q, self.gravity, config)
            if geometric[i] is not None:
                f[sl][6:] -= geometric[i] @ s.q
        for load in self.loads:
            pose = self.pose(states, load.body, load.frame, configs)
            f[self.block(load.body)] += pose.G.T @ np.concatenate([load.force(t), load.torque(t)])
        for c in self.controllers:
            pose = self.pose(states, c.body, c.frame, configs)
            f[self.block(c.body)] += pose.G.T @ np.concatenate([np.zeros(3),
                                                                self.controller_torque(c, states, t, configs)])
        return f

    def joint_frame_rows(self, states: list[BodyState], t: float, configs: list[BodyConfiguration] | None = None
                         ) -> list[tuple]:
        """Per joint, its frames' poses and :meth:`Joint.frame_rows` (g, rows over each frame's own
        motion, g_t): what :meth:`constraints` and :meth:`interface_loads` both build on."""
        out = []
        for j in self.joints:
            a, b = self.pose(states, j.body_a, j.frame_a, configs), self.pose(states, j.body_b, j.frame_b, configs)
            out.append((a, b, j.frame_rows(a, b, t)))
        return out

    def interface_loads(self, states: list[BodyState], lam: np.ndarray, t: float, body: str,
                        configs: list[BodyConfiguration] | None = None, frame_rows: list[tuple] | None = None
                        ) -> np.ndarray:
        """Force and torque on each frame of ``body`` (6 per frame, in its frame order), in the body's
        floating-frame axes: the applied loads, the controllers' torques and the joint reactions
        -r^T lambda, r the joint's rows for the frame's own (velocity, angular velocity);
        ``frame_rows``: :meth:`joint_frame_rows` at these states, if already built."""
        i = self.index[body]
        frames = list(self.bodies[i].frames)
        total = np.zeros((len(frames), 6))
        for load in self.loads:
            if load.body == body:
                total[frames.index(load.frame)] += np.concatenate([load.force(t), load.torque(t)])
        for c in self.controllers:
            if c.body == body:
                total[frames.index(c.frame)][3:] += self.controller_torque(c, states, t, configs)
        row = 0
        for j, (_, _, (_, ra, rb, _)) in zip(self.joints, frame_rows or self.joint_frame_rows(states, t, configs)):
            for side, frame, r in ((j.body_a, j.frame_a, ra), (j.body_b, j.frame_b, rb)):
                if side == body:
                    total[frames.index(frame)] -= r.T @ lam[row:row + j.size]
            row += j.size
        A = states[i].A
        return np.concatenate([np.concatenate([A.T @ w[:3], A.T @ w[3:]]) for w in total]) if frames else np.zeros(0)

    def joint_angle_and_rate(self, states: list[BodyState], name: str,
                             configs: list[BodyConfiguration] | None = None) -> tuple[float, float]:
        j = next(j for j in self.joints if j.name == name)
        a, b = self.pose(states, j.body_a, j.frame_a, configs), self.pose(states, j.body_b, j.frame_b, configs)
        vb = states[self.index[j.body_b]].v if j.body_b is not None else np.zeros(0)
        return j.angle_and_rate(a, b, states[self.index[j.body_a]].v, vb)

    def controller_torque(self, c: JointController, states: list[BodyState], t: float,
                          configs: list[BodyConfiguration] | None = None) -> np.ndarray:
        phi, rate = self.joint_angle_and_rate(states, c.joint, configs)
        return (c.kp * (c.target(t) - phi) - c.kd * rate) * c.axis

    def constraint_values(self, frame_rows: list[tuple]) -> tuple[np.ndarray, np.ndarray]:
        """g (m,) and g_t (m,) from :meth:`joint_frame_rows`, without the Jacobian :meth:`constraints`
        assembles (a run's records need only these)."""
        if not frame_rows:
            return np.zeros(0), np.zeros(0)
        return (np.concatenate([rows[0] for _, _, rows in frame_rows]),
                np.concatenate([rows[3] for _, _, rows in frame_rows]))

    def constraints(self, states: list[BodyState], t: float, configs: list[BodyConfiguration] | None = None,
                    frame_rows: list[tuple] | None = None):
        """g (m,), C_v (m, n) and g_t (m,), the explicit time derivative of g (``frame_rows``: as in
        :meth:`interface_loads`)."""
        g = np.zeros(self.n_constraints)
        C = np.zeros((self.n_constraints, self.n_vel))
        gt = np.zeros(self.n_constraints)
        row = 0
        for j, (a, b, (gj, ra, rb, gtj)) in zip(self.joints, frame_rows or self.joint_frame_rows(states, t, configs)):
            rows = slice(row, row + j.size)
            g[rows], gt[rows] = gj, gtj
            C[rows, self.block(j.body_a)] += ra @ a.G
            if j.body_b is not None:
                C[rows, self.block(j.body_b)] += rb @ b.G
            row += j.size
        return g, C, gt

    def stiffness_damping(self) -> tuple[np.ndarray, np.ndarray]:
        """Diagonal modal stiffness and damping on the velocity vector (zeros on rigid DOFs)."""
        k, c = np.zeros(self.n_vel), np.zeros(self.n_vel)
        for i, b in enumerate(self.bodies):
            start = self.offsets[i] + 6
            k[start:start + b.n_modes] = b.omega2
            c[start:start + b.n_modes] = b.damping
        return k, c

    def energies(self, states: list[BodyState], configs: list[BodyConfiguration] | None = None
                 ) -> tuple[float, float, float]:
        """Kinetic, strain and gravitational potential energy."""
        if configs is not None:
            kin = sum(0.5 * float(s.v @ c.mass @ s.v) for s, c in zip(states, configs))
        else:
            kin = sum(b.kinetic_energy(s.A, s.q, s.v) for b, s in zip(self.bodies, states))
        strain = sum(b.strain_energy(s.q) for b, s in zip(self.bodies, states))
        pot = 0.0
        if self.gravity.any():
            for b, s in zip(self.bodies, states):
                com = s.R + s.A @ centre_of_mass_offset(b, s.q)
                pot -= b.invariants.mass * float(self.gravity @ com)
        return kin, strain, pot


def centre_of_mass_offset(body: FloatingBody, q: np.ndarray) -> np.ndarray:
    """Centre of mass in the floating frame: S(q) = -skew(sum m x) over the deformed nodes."""
    S = body.invariants.S(q)
    return -np.array([S[2, 1], S[0, 2], S[1, 0]]) / body.invariants.mass
