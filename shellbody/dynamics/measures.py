"""What a run records of one state: energies, the joints' residual, the powers of the energy balance,
the joints' angles, the frames' positions and the bodies' interface loads.

:class:`Measures` computes them with NumPy, each on first use beyond what every record needs;
:class:`.native_kernel.NativeMeasures` (same attributes) takes them all from one C call, where the
system's step runs in C too (:func:`.native_kernel.native_system`).  A run's records cost some four
times its steps in Python once the step ran in C (docs/dynamics.md, "Speed").
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from .generalized_alpha import AlphaParameters, StepState
from .native_kernel import native_system
from .system import MultibodySystem


class Measures:
    """The measures of state ``s`` of ``system``; ``damping``: the modal damping on the velocities
    (:meth:`.MultibodySystem.stiffness_damping`)."""

    def __init__(self, system: MultibodySystem, s: StepState, damping: np.ndarray):
        self.system, self.state = system, s
        self.configs = system.configure(s.bodies)   # shared by the joints, powers, energies and probes
        self.rows = system.joint_frame_rows(s.bodies, s.t, self.configs)
        g, gt = system.constraint_values(self.rows)
        self.residual = float(np.abs(g).max(initial=0.0))
        self.kinetic, self.strain, self.potential = system.energies(s.bodies, self.configs)
        self.power = self._power(gt, damping)
        self._joints: dict[str, tuple[float, float]] = {}

    def _power(self, gt: np.ndarray, damping: np.ndarray) -> tuple[float, float, float, float]:
        """Power of the applied loads (and controllers), of the modal damping, of driven joints
        (lambda . g_t), and of the geometric stiffness forces -K_geo q of stiffened bodies on their
        modal velocities: the linear stiffening model adds those forces without their energy, so a
        balance without their work is off by it (13% of the peak energy on a free strip whose hub
        frame accelerates hard, docs/limits.md)."""
        system, s = self.system, self.state
        applied = 0.0
        for load in system.loads:
            pose = system.pose(s.bodies, load.body, load.frame, self.configs)
            v = s.bodies[system.index[load.body]].v
            applied += float(np.concatenate([load.force(s.t), load.torque(s.t)]) @ (pose.G @ v))
        for c in system.controllers:
            pose = system.pose(s.bodies, c.body, c.frame, self.configs)
            omega = pose.G[3:] @ s.bodies[system.index[c.body]].v
            applied += float(system.controller_torque(c, s.bodies, s.t, self.configs) @ omega)
        geometric = 0.0
        if any(b.stiffened for b in system.bodies):
            for b, Kg in zip(s.bodies, system.geometric_stiffness(s.bodies, s.lam, s.t, s.vdot, self.configs,
                                                                  self.rows)):
                if Kg is not None:
                    geometric -= float(b.v[6:] @ (Kg @ b.q))
        v_all = system.velocities(s.bodies)
        return applied, float(damping @ (v_all * v_all)), float(s.lam @ gt), geometric

    def joint(self, name: str) -> tuple[float, float]:
        """The joint's angle and rate (:meth:`.Joint.angle_and_rate`)."""
        if name not in self._joints:
            self._joints[name] = self.system.joint_angle_and_rate(self.state.bodies, name, self.configs)
        return self._joints[name]

    def frame_position(self, body: str, frame: str) -> np.ndarray:
        return self.system.pose(self.state.bodies, body, frame, self.configs).p

    def interface_loads(self, body: str) -> np.ndarray:
        """Force and torque on each of the body's frames, in its axes (:meth:`.MultibodySystem.interface_loads`)."""
        s = self.state
        return self.system.interface_loads(s.bodies, s.lam, s.t, body, self.configs, self.rows)


def state_measures(system: MultibodySystem) -> Callable[[StepState], Measures]:
    """The measures of a state of ``system``: in C where its step can run there (the integrator's
    parameters do not enter), else :class:`Measures`."""
    native = native_system(system, AlphaParameters.from_rho(1.0), 0.0, 0, 0.0)
    if native is not None:
        return native.measures
    damping = system.stiffness_damping()[1]
    return lambda s: Measures(system, s, damping)
