"""Joints as constraint equations g(x, t) = 0 between two body frames (paper Eq. 89-91).

Each joint connects frame ``a`` on one body to frame ``b`` on another body or
on the ground (``body_b = None``: a fixed global frame).  The joint's axes are
the local axes of frame a; at assembly both frames coincide, and frame b's
local axes are taken equal to frame a's in the reference configuration.

- ``spherical``: p_a = p_b (3 equations)
- ``revolute``: spherical, and the z axes stay parallel: x_a . z_b = y_a . z_b = 0 (5)
- ``fixed``: spherical, and x_a . y_b = y_a . z_b = z_a . x_b = 0 (6)
- ``prismatic``: the z axes parallel, no relative rotation about them, and
  the offset stays on z_a: x_a . d = y_a . d = 0 with d = p_b - p_a (5)
- ``driven``: a revolute joint whose angle is prescribed, phi = f(t):
  cos(f) x_a . y_b - sin(f) x_a . x_b = sin(phi - f) = 0 (6)

The joint angle phi is the rotation of frame a about z relative to frame b:
phi = atan2(x_a . y_b, x_a . x_b).  ``axes`` (columns x, y, z) orients the
joint in the frames' local coordinates, so z is the joint axis.

``jacobian`` gives dg/dv as rows over the two bodies' velocity vectors,
built from the frames' velocity Jacobians (velocity, angular velocity),
so every joint works for rigid and flexible bodies alike.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..errors import SceneError
from ..rigid_motion import cross3, skew

KINDS = {"spherical": 3, "revolute": 5, "fixed": 6, "prismatic": 5, "driven": 6}
_NEXT, _LAST = [1, 2, 0], [2, 0, 1]   # (u x w)_i = u_(i+1) w_(i+2) - u_(i+2) w_(i+1)
# The axis pairs (i, j) whose dot products (A_a e_i) . (A_b e_j) vanish, as index lists.
# (A slice and one index where every pair uses the same axis of b.)
DOT_PAIRS = {"spherical": ([], []), "revolute": (slice(0, 2), 2), "fixed": ([0, 1, 2], [1, 2, 0]),
             "prismatic": ([0, 1, 0], [2, 2, 1]), "driven": (slice(0, 2), 2)}


@dataclass
class FramePose:
    """A frame's global position p, orientation A (columns: axes) and (6, n) velocity Jacobian."""

    p: np.ndarray
    A: np.ndarray
    G: np.ndarray


@dataclass
class Joint:
    name: str
    kind: str
    body_a: str
    frame_a: str
    body_b: str | None
    frame_b: str
    angle: Callable[[float], tuple[float, float, float]] | None = None  # f, f', f'' for 'driven'
    axes: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self):
        if self.kind not in KINDS:
            raise SceneError(f"joint '{self.name}': unknown kind '{self.kind}', expected one of {sorted(KINDS)}")
        if self.kind == "driven" and self.angle is None:
            raise SceneError(f"joint '{self.name}': a driven joint needs an angle function of t")
        self.axes = np.asarray(self.axes, float)
        self._turned = not np.array_equal(self.axes, np.eye(3))   # frames need turning onto the joint axes
        self._position_rows = np.zeros((self.size, 6))   # p_a - p_b's rows over frame a's own velocity
        if self.kind != "prismatic":
            self._position_rows[:3, :3] = np.eye(3)

    @property
    def size(self) -> int:
        return KINDS[self.kind]

    @staticmethod
    def _dot_rows(a: FramePose, b: FramePose, pairs: tuple[list[int], list[int]]):
        """g = (A_a e_i) . (A_b e_j) for the index pairs and c = u x w, its derivative's row over the
        angular velocities: d/dt (u . w) = (omega_a - omega_b) . (u x w)."""
        u = a.A.T[pairs[0]]                               # (k, 3): the axes as rows
        if isinstance(pairs[1], int):                     # one axis of b for all: u x w = u skew(w)
            w = b.A[:, pairs[1]]
            return u @ w, u @ skew(w)
        w = b.A.T[pairs[1]]
        return (u * w).sum(axis=1), u[:, _NEXT] * w[:, _LAST] - u[:, _LAST] * w[:, _NEXT]

    def oriented(self, pose: FramePose) -> FramePose:
        return FramePose(pose.p, pose.A @ self.axes, pose.G) if self._turned else pose

    def angle_and_rate(self, a: FramePose, b: FramePose, va: np.ndarray, vb: np.ndarray) -> tuple[float, float]:
        """phi = atan2(x_a . y_b, x_a . x_b) and its rate (omega_a - omega_b) . z_b."""
        a, b = self.oriented(a), self.oriented(b)
        phi = float(np.arctan2(a.A[:, 0] @ b.A[:, 1], a.A[:, 0] @ b.A[:, 0]))
        rate = float((a.G[3:] @ va - (b.G[3:] @ vb if len(vb) else 0.0)) @ b.A[:, 2])
        return phi, rate

    def evaluate(self, a: FramePose, b: FramePose, t: float):
        """Residual g (k,), Jacobians (k, n_a), (k, n_b), and the part of g's time derivative not due to v."""
        g, own_a, own_b, gt = self.frame_rows(a, b, t)
        return g, own_a @ a.G, own_b @ b.G, gt

    def frame_rows(self, a: FramePose, b: FramePose, t: float):
        """Residual g (k,), its rows (k, 6) over each frame's own (velocity, angular velocity), and g_t;
        the frames' Jacobians G are not used."""
        a, b = self.oriented(a), self.oriented(b)
        k = self.size
        ra, rb = self._position_rows.copy(), -self._position_rows
        g = np.zeros(k)
        gt = np.zeros(k)
        row = 0
        if self.kind in ("spherical", "revolute", "fixed", "driven"):
            g[:3] = a.p - b.p
            row = 3
        if self.kind == "prismatic":
            d = b.p - a.p
            for i in (0, 1):
                u = a.A[:, i]
                g[i] = u @ d
                ra[i, :3], ra[i, 3:] = -u, cross3(u, d)
                rb[i, :3] = u
            row = 2
        if self.kind != "spherical":
            gd, c = self._dot_rows(a, b, DOT_PAIRS[self.kind])
            rows = slice(row, row + len(gd))
            g[rows], ra[rows, 3:], rb[rows, 3:] = gd, c, -c
        if self.kind == "driven":
            f, fd, _ = self.angle(t)
            cf, sf = np.cos(f), np.sin(f)
            (gy, gx), c = self._dot_rows(a, b, ([0, 0], [1, 0]))
            g[-1] = cf * gy - sf * gx
            ra[-1, 3:] = cf * c[0] - sf * c[1]
            rb[-1, 3:] = -ra[-1, 3:]
            gt[-1] = -fd * (sf * gy + cf * gx)
        return g, ra, rb, gt
