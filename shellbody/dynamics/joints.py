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

    @property
    def size(self) -> int:
        return KINDS[self.kind]

    @staticmethod
    def _dot_rows(a: FramePose, b: FramePose, pairs: tuple[list[int], list[int]]):
        """g = (A_a e_i) . (A_b e_j) for the index pairs and its derivative rows over (v_a, v_b):
        d/dt (u . w) = omega_a . (u x w) - omega_b . (u x w)."""
        u = a.A.T[pairs[0]]                               # (k, 3): the axes as rows
        if isinstance(pairs[1], int):                     # one axis of b for all: u x w = u skew(w)
            w = b.A[:, pairs[1]]
            c = u @ skew(w)
            return u @ w, c @ a.G[3:], -(c @ b.G[3:])
        w = b.A.T[pairs[1]]
        c = u[:, _NEXT] * w[:, _LAST] - u[:, _LAST] * w[:, _NEXT]
        return (u * w).sum(axis=1), c @ a.G[3:], -(c @ b.G[3:])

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
        a, b = self.oriented(a), self.oriented(b)
        g, ra, rb = [], [], []
        gt = np.zeros(self.size)
        if self.kind in ("spherical", "revolute", "fixed", "driven"):
            g.append(a.p - b.p)
            ra.append(a.G[:3])
            rb.append(-b.G[:3])
        if self.kind == "prismatic":
            d = b.p - a.p
            for i in (0, 1):
                u = a.A[:, i]
                g.append(np.array([u @ d]))
                ra.append((cross3(u, d) @ a.G[3:] - u @ a.G[:3])[None])
                rb.append((u @ b.G[:3])[None])
        pairs = DOT_PAIRS[self.kind]
        if self.kind != "spherical":
            for out, part in zip((g, ra, rb), self._dot_rows(a, b, pairs)):
                out.append(part)
        if self.kind == "driven":
            f, fd, _ = self.angle(t)
            c, s = np.cos(f), np.sin(f)
            (gy, gx), (ray, rax), (rby, rbx) = self._dot_rows(a, b, ([0, 0], [1, 0]))
            g.append(np.array([c * gy - s * gx]))
            ra.append((c * ray - s * rax)[None])
            rb.append((c * rby - s * rbx)[None])
            gt[-1] = -fd * (s * gy + c * gx)
        return np.concatenate(g), np.concatenate(ra), np.concatenate(rb), gt
