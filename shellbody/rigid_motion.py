"""Rigid motions of a set of points, as fields of the 6 DOFs per node (u, theta)."""
from __future__ import annotations

import numpy as np


def skew(v: np.ndarray) -> np.ndarray:
    """(..., 3, 3) cross-product matrices: skew(a) @ b = a x b."""
    if v.ndim == 1:  # the hot path of the time integrators: Python floats beat NumPy scalars
        x, y, w = v.tolist()
        return np.array([[0.0, -w, y], [w, 0.0, -x], [-y, x, 0.0]])
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return out


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for two 3-vectors, without np.cross's broadcasting overhead."""
    (a0, a1, a2), (b0, b1, b2) = a.tolist(), b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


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


# The six components w of Omega Omega^T = sum_k w_k W_k: (xx, yy, zz, xy, xz, yz)
SPIN_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def spin_weights(omega: np.ndarray) -> np.ndarray:
    """w of the body-axes angular velocity: Omega_i Omega_j for the pairs of SPIN_PAIRS."""
    return np.array([omega[i] * omega[j] for i, j in SPIN_PAIRS])
