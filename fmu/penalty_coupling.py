"""Penalty coupling: joints as spring-dampers, forces exchanged explicitly once per macro step
(the simple baseline of docs/cosim.md)."""
from __future__ import annotations

import numpy as np

from ..errors import SceneError, SolveError
from ..scene.model import Scene
from .coupling import Coupling, CosimStep


class PenaltyCoupling(Coupling):
    """The joint 'multipliers' are lambda = k g + c gdot, evaluated at the start of the step and
    held over it, with k in N/m on position rows and k (0.1 m)^2 in N m/rad on rotation rows
    (their residuals are dimensionless), and c = k times a damping time.  No rollback and one
    doStep per FMU and macro step; the constraints hold only to about F / k, and the scheme is
    stable only while sqrt(k / m) H stays small."""

    needs_rollback = False
    ROTATION_ARM = 0.1  # m: rotation rows get the stiffness of k at this lever arm
    # a joint opened by more than this fraction of the model's size (or rotated by this many
    # radians) is the explicit exchange diverging, not a penalty gap (about F / k: 3.5e-4 m on the
    # double pendulum, whose frames lie 0.7 m apart)
    OPEN_FRACTION = 1e-2

    def __init__(self, scene: Scene, stiffness: float = 1e6, damping_time: float = 1e-3, substeps: int = 1):
        if not (stiffness > 0 and np.isfinite(stiffness)) or not (damping_time >= 0 and np.isfinite(damping_time)):
            raise SceneError(f"penalty coupling: stiffness must be > 0 and damping time >= 0, finite; got "
                             f"{stiffness} and {damping_time}")
        super().__init__(scene, substeps)
        self.k, self.c = stiffness, stiffness * damping_time
        points = np.array([pose.p for pose, _ in self.frame_poses().values()])
        self.size = float(np.ptp(points, axis=0).max()) if len(points) > 1 else 1.0

    def step(self, H: float) -> CosimStep:
        self.signals.exchange(H)
        poses0 = self.frame_poses()
        g, gd, rows = self.constraint_values(poses0, self.t)
        # rows with no translational part constrain orientations
        rotational = np.concatenate([~np.any(np.abs(ra[:, :3]) > 0, axis=1) & ~np.any(np.abs(rb[:, :3]) > 0, axis=1)
                                     for _, ra, rb in rows])
        scale = np.where(rotational, self.ROTATION_ARM**2, 1.0)
        lam = scale * (self.k * g + self.c * gd)
        self._step_all(self.step_loads(rows, self.t, H, self.scheme).at(np.concatenate([lam, lam])), H)
        self.reactions = lam
        poses1 = self.frame_poses()
        self._add_drive_work(self.scheme.quadrature(self.substeps, self.scene.simulation.rho_inf),
                             np.vstack([lam, lam]), poses0, poses1, H)
        self.t += H
        g, gd, _ = self.constraint_values(poses1, self.t)
        self._check_open(g, rotational)
        return CosimStep(self.t, float(np.abs(gd).max(initial=0.0)), float(np.abs(g).max(initial=0.0)), 0, False)

    def _check_open(self, g: np.ndarray, rotational: np.ndarray) -> None:
        """A diverging explicit exchange is an error, not a result: before, the double pendulum with 4
        substeps ran to its end with the joints 1.34 m open and a shell spinning at 2670 rad/s."""
        limit = np.where(rotational, self.OPEN_FRACTION, self.OPEN_FRACTION * self.size)
        worst = int(np.argmax(np.abs(g) / limit)) if len(g) else 0
        if len(g) and abs(g[worst]) > limit[worst]:
            owner = [j.name for j in self.joints for _ in range(j.size)][worst]
            raise SolveError(f"t = {self.t:.6g}: penalty coupling: joint '{owner}' is open by {abs(g[worst]):.3g} "
                             f"{'rad' if rotational[worst] else 'm'} (more than {limit[worst]:.3g}): the explicit "
                             f"exchange diverged; take a smaller macro step{' or one substep' if self.substeps > 1 else ''}, "
                             "or --coupling constraint")
