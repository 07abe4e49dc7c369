"""The coupling Jacobian assembled from per-body interface responses (interface Jacobians in the
sense of Sicklinger et al. 2014).

For a body b with interface frames f_1..f_n, its response S_b = d y_b / d u_b
is the change of its interface kinematics at the end of a macro step, y =
(p, theta, v, omega) per frame, with the change of its interface loads
u = (F, M, dF, dM) per frame, all in global axes (theta: the small global
rotation of the frame).  It is stored in the body's own axes (those of its
first frame at the start of the step), S_b = T S_body T^T, so it stays valid
while the body turns.  The residual of the coupling, r = [g / H; gdot], then
has the Jacobian with respect to x = (lambda_start, lambda_end)

    J = sum_b D_b S_b B_b,

where B_b = d u_b / d x holds the joint rows (the loads are -C^T lambda and
their rate over the step) and D_b = d r / d y_b the same rows (g varies with
the frames' positions and rotations, gdot with their velocities; the
variation of the rows themselves is left out).  S_b is measured by finite
differences, stepping that body alone from the start of the step, and is
corrected after every Newton iteration by Broyden's update on the body's own
input and output changes.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .step_loads import StepLoads

FD_STEP = 1e-4   # relative load perturbation for the measured responses


def frame_change(new: tuple, old: tuple) -> np.ndarray:
    """(12,) change [dp, dtheta, dv, domega] between two (FramePose, twist) values of one frame."""
    (pa, va), (pb, vb) = new, old
    dR = pa.A @ pb.A.T
    dtheta = 0.5 * np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]])
    return np.concatenate([pa.p - pb.p, dtheta, va - vb])


def response_from_mobility(mobility: np.ndarray, H: float) -> np.ndarray:
    """A body's response over a step of H from its interface mobility (d[a; alpha]/d[F; M], 6n x 6n,
    e.g. from fmi2GetDirectionalDerivative): the short-step response of a body whose mobility
    stays constant over the step, dp = A (H^2/2 dF0 + H^3/6 dF'), dv = A (H dF0 + H^2/2 dF').
    It leaves out the elastic modes' own dynamics within the step, which Broyden's updates and,
    failing them, a measured response supply."""
    n = mobility.shape[0] // 6
    S = np.zeros((12 * n, 12 * n))
    for i in range(n):
        for j in range(n):
            A = mobility[6 * i:6 * i + 6, 6 * j:6 * j + 6]
            o, k = 12 * i, 12 * j
            S[o:o + 6, k:k + 6], S[o:o + 6, k + 6:k + 12] = H * H / 2 * A, H ** 3 / 6 * A
            S[o + 6:o + 12, k:k + 6], S[o + 6:o + 12, k + 6:k + 12] = H * A, H * H / 2 * A
    return S


def block_rotation(T: np.ndarray, blocks: int) -> np.ndarray:
    """diag(T, ..., T), ``blocks`` times (np.kron with the identity, a fifth of its cost, 5 us against 24: a macro step
    builds one per body)."""
    n = T.shape[0]
    out = np.zeros((n * blocks, n * blocks))
    for k in range(0, n * blocks, n):
        out[k:k + n, k:k + n] = T
    return out


@dataclass(frozen=True)
class StepGeometry:
    """What a macro step's Jacobian needs besides the responses, fixed over the step: per body
    D_b = d r / d y_b, the block rotation R_b to the body's axes, and B_b = d u_b / d x."""

    blocks: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]   # body -> (D, R, B)

    def rotation(self, body: str) -> np.ndarray:
        return self.blocks[body][1]


def step_geometry(frames: dict[str, list[str]], loads: StepLoads, m: int, axes: dict[str, np.ndarray],
                  H: float) -> StepGeometry:
    """B_b and D_b of every body from the step's loads (joint rows frozen at the step's start).

    D_b is B_b's transpose, scaled: a joint's row R both gives the loads -R^T lambda and moves g by
    R dy, so over the residual [g / H; gdot] and y = (p, theta, v, omega) per frame,
    D[:m, (p, theta)] = -B[(F, M), :m]^T / H and D[m:, (v, omega)] = -H B[(dF, dM), m:]^T (zero
    elsewhere)."""
    blocks = {}
    for body, body_frames in frames.items():
        B = loads.rows(body, body_frames)
        by_frame = B.reshape(len(body_frames), 2, 6, 2 * m)   # frame, (load | rate), component, x
        D = np.zeros((2 * m, len(body_frames), 2, 6))
        D[:m, :, 0] = -by_frame[:, 0, :, :m].transpose(2, 0, 1) / H
        D[m:, :, 1] = -H * by_frame[:, 1, :, m:].transpose(2, 0, 1)
        blocks[body] = (D.reshape(2 * m, -1), block_rotation(axes[body], 4 * len(body_frames)), B)
    return StepGeometry(blocks)


@dataclass
class InterfaceJacobian:
    """The measured responses of every body for one macro-step size H."""

    frames: dict[str, list[str]]                 # body -> its interface frames
    H: float
    responses: dict[str, np.ndarray] = field(default_factory=dict)   # body -> S_body (12n, 12n)

    def inputs(self, loads: dict, body: str) -> np.ndarray:
        return np.concatenate([loads[(body, f)] for f in self.frames[body]])

    def outputs_change(self, new: dict, old: dict, body: str) -> np.ndarray:
        return np.concatenate([frame_change(new[(body, f)], old[(body, f)]) for f in self.frames[body]])

    def store(self, body: str, S_global: np.ndarray, R: np.ndarray) -> None:
        """Keep a response measured in global axes, in the body's axes (R: the block rotation)."""
        self.responses[body] = R.T @ S_global @ R

    def update(self, body: str, du: np.ndarray, dy: np.ndarray, R: np.ndarray) -> None:
        """Broyden's rank-one correction from one input change and the output change it caused."""
        if not du @ du > 0:
            return
        du_b, dy_b = R.T @ du, R.T @ dy
        S = self.responses[body]
        S += np.outer(dy_b - S @ du_b, du_b) / (du_b @ du_b)

    def assemble(self, geometry: StepGeometry) -> np.ndarray:
        """J = sum_b D_b S_b B_b."""
        return sum(D @ (R @ self.responses[body] @ R.T) @ B for body, (D, R, B) in geometry.blocks.items())
