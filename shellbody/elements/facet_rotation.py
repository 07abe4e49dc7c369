"""In-plane maps between the frames of non-coplanar facets.

Strains of one facet are brought into another facet's frame in one of two ways
(``strain_transfer``):

- ``rotation``: by the rotation that carries one facet plane onto the other,
  about their shared edge for ECSS (the unfolding rotation, which is also the
  nearest rotation to the projection), or the smallest rotation between
  normals for NS-FEM node frames.  Q is orthogonal, so the strain tensor's
  invariants are kept.
- ``projection``: Q = the in-plane 2x2 block of lambda_to^T lambda_from, the
  projection of the one plane onto the other; it shrinks the strain across
  the fold by the cosine of the angle between the facets.
"""
from __future__ import annotations

import numpy as np

from .operators import rotate_about


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def in_plane_map(to_frame: np.ndarray, from_frame: np.ndarray, axis: np.ndarray,
                 cos: np.ndarray, sin: np.ndarray, transfer: str) -> np.ndarray:
    """Q = P_to^T R P_from with R the rotation (axis, angle), or P_to^T P_from; frames are (H, 3, 3)."""
    moved = from_frame[:, :, :2] if transfer == "projection" else rotate_about(from_frame[:, :, :2], axis, cos, sin)
    return np.einsum("hdi,hdj->hij", to_frame[:, :, :2], moved)


def rotation_between_normals(n_from: np.ndarray, n_to: np.ndarray, axis_hint: np.ndarray | None = None):
    """(axis, cos, sin) of the rotation carrying n_from to n_to.

    With ``axis_hint`` (a unit vector normal to both, such as a shared edge)
    the rotation is about it; otherwise about n_from x n_to.
    """
    cross = np.cross(n_from, n_to)
    cos = np.clip(np.sum(n_from * n_to, axis=-1), -1.0, 1.0)
    if axis_hint is not None:
        return axis_hint, cos, np.sum(cross * axis_hint, axis=-1)
    sin = np.linalg.norm(cross, axis=-1)
    safe = sin > 1e-14
    axis = np.where(safe[:, None], cross / np.where(safe, sin, 1.0)[:, None], np.array([1.0, 0.0, 0.0]))
    return axis, cos, sin
