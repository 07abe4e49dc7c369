"""The validity of the linear elastic model of a floating-frame body: its strains and its
inertia coupling err by about theta^2 / 2 where the elastic rotation theta of the shell's
normals reaches it, so results degrade beyond ELASTIC_ROTATION_LIMIT (2% at 0.2 rad).  `run`
checks every node; an FMU checks the nodes where each mode rotates most (numpy only: the FMU
slave imports this module)."""
from __future__ import annotations

import numpy as np

ELASTIC_ROTATION_LIMIT = 0.2   # rad
CHECK_NODES_PER_MODE = 4


def nodal_rotations(phi: np.ndarray) -> np.ndarray:
    """(n, 3, M): the rotation DOFs of the modes at every node."""
    return phi.reshape(len(phi) // 6, 6, -1)[:, 3:]


def rotation_check_rows(phi: np.ndarray, per_mode: int = CHECK_NODES_PER_MODE) -> np.ndarray:
    """(k, 3, M): :func:`nodal_rotations` at the ``per_mode`` nodes where each mode rotates most."""
    rotations = nodal_rotations(phi)
    if rotations.shape[2] == 0:
        return rotations[:0]
    peaks = np.argsort(-np.linalg.norm(rotations, axis=1), axis=0)[:per_mode]   # (per_mode, M)
    return rotations[np.unique(peaks)]


def peak_rotation(rows: np.ndarray, q: np.ndarray) -> float:
    """The largest elastic rotation (rad) over the rows (k, 3, M) for modal coordinates q."""
    return float(np.linalg.norm(rows @ q, axis=1).max(initial=0.0))


def rotation_warning(body: str, theta: float, t: float) -> str:
    return (f"body '{body}': its elastic rotation reached {theta:.2f} rad ({np.degrees(theta):.0f} degrees) at "
            f"t = {t:.4g}; the floating frame's linear elastic model holds below about {ELASTIC_ROTATION_LIMIT} "
            "rad, so the results from here on are degraded (stiffen the body or split it into several bodies)")
