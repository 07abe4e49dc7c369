"""The frames' loads over one macro step, affine in the joint multipliers.

Over a step from t the joint multipliers are linear, from lambda_start to
lambda_end, x = (lambda_start, lambda_end), and the joint rows C are frozen at
the step's start, so every frame's inputs u = (F, M, dF, dM) are

    u = u0 + B x,    B: -C^T on the loads, -C^T (lambda_end - lambda_start) / H on their rates,

with u0 the applied loads (functions of t) linearised over the step the same
way and the signal loads held.  A coupling iteration is then one product
(the loop over joints and loads ran in every trial: 175 us of a 1.49 ms macro step, docs/cosim.md).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Key = tuple[str, str]   # (body, frame)


@dataclass(frozen=True)
class StepLoads:
    keys: list[Key]        # every loaded frame: the FMUs' interfaces, then the master's frames
    u0: np.ndarray         # (12 k,) the loads with no joint force
    B: np.ndarray          # (12 k, 2 m) d u / d x

    def at(self, x: np.ndarray) -> dict[Key, np.ndarray]:
        """Per frame, its 12 inputs for the multipliers x."""
        u = self.u0 + self.B @ x
        return {key: u[12 * k:12 * k + 12] for k, key in enumerate(self.keys)}

    def rows(self, body: str, frames: list[str]) -> np.ndarray:
        """(12 n, 2 m) the rows of B of one body's ``frames``, in that order."""
        index = {key: k for k, key in enumerate(self.keys)}
        return np.vstack([self.B[12 * index[(body, f)]:12 * index[(body, f)] + 12] for f in frames])


def step_loads(keys: list[Key], rows: list, m: int, applied: list, held: dict[Key, np.ndarray], t: float,
               H: float) -> StepLoads:
    """The loads of ``keys`` over [t, t + H]: joint rows ``rows`` [(joint, ra, rb)] of m equations in
    all, ``applied`` frame loads (force(t), torque(t)) and ``held`` signal loads (force, torque)."""
    index = {key: 12 * k for k, key in enumerate(keys)}
    B, u0 = np.zeros((12 * len(keys), 2 * m)), np.zeros(12 * len(keys))
    start = 0
    for joint, ra, rb in rows:
        sl0, sl1 = slice(start, start + joint.size), slice(m + start, m + start + joint.size)
        for body, frame, r in ((joint.body_a, joint.frame_a, ra), (joint.body_b, joint.frame_b, rb)):
            if body is not None:
                o = index[(body, frame)]
                B[o:o + 6, sl0] -= r.T
                B[o + 6:o + 12, sl0] += r.T / H
                B[o + 6:o + 12, sl1] -= r.T / H
        start += joint.size
    for load in applied:
        o = index[(load.body, load.frame)]
        w0, w1 = (np.concatenate([load.force(s), load.torque(s)]) for s in (t, t + H))
        u0[o:o + 6] += w0
        u0[o + 6:o + 12] += (w1 - w0) / H
    for key, value in held.items():
        u0[index[key]:index[key] + 6] += value
    return StepLoads(keys, u0, B)
