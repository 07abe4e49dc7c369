"""Rigid motions of a set of points, as fields of the 6 DOFs per node (u, theta)."""
from __future__ import annotations

import numpy as np


def skew(v: np.ndarray) -> np.ndarray:
    """(..., 3, 3) cross-product matrices: skew(a) @ b = a x b."""
    z = np.zeros(v.shape[:-1])
    return np.stack([np.stack([z, -v[..., 2], v[..., 1]], -1),
                     np.stack([v[..., 2], z, -v[..., 0]], -1),
                     np.stack([-v[..., 1], v[..., 0], z], -1)], -2)


def rigid_link(points: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """(6k, 6) nodal DOFs of k points moving rigidly with a frame at ``origin``.

    u_n = u_f + theta_f x (x_n - origin) = u_f - skew(x_n - origin) theta_f, theta_n = theta_f.
    """
    k = len(points)
    out = np.zeros((k, 6, 6))
    out[:, :3, :3] = np.eye(3)
    out[:, :3, 3:] = -skew(points - origin)
    out[:, 3:, 3:] = np.eye(3)
    return out.reshape(6 * k, 6)


def rigid_body_modes(points: np.ndarray, origin: np.ndarray | None = None) -> np.ndarray:
    """(6n, 6) unit translations, then unit rotations about ``origin`` (default: the centroid)."""
    origin = points.mean(axis=0) if origin is None else origin
    return rigid_link(points, origin)
