"""Per-element flat-facet geometry: local frames, local coordinates and shape-function gradients.

The local frame of element (i, j, k) follows the paper's Fig. 2: origin at
node i, x-hat along edge ij, z-hat the facet normal (right-hand rule on the
node order), y-hat = z-hat x x-hat.  ``frames[e]`` holds the three axes as
columns, so a local vector a maps to the global vector ``frames[e] @ a``
(lambda^e of Eq. 13).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..mesh.trimesh import TriMesh


@dataclass(frozen=True)
class ElementGeometry:
    frames: np.ndarray    # (E, 3, 3) columns x-hat, y-hat, z-hat
    local_xy: np.ndarray  # (E, 3, 2) node coordinates in the local frame
    area: np.ndarray      # (E,)
    b: np.ndarray         # (E, 3) b_l = y_m - y_n (cyclic), Eq. 32-33 corrected
    c: np.ndarray         # (E, 3) c_l = x_n - x_m (cyclic)

    @property
    def normals(self) -> np.ndarray:
        return self.frames[:, :, 2]

    @property
    def grad_n(self) -> np.ndarray:
        """(E, 3, 2) gradient of the linear shape functions: (b_l, c_l) / 2A."""
        return np.stack([self.b, self.c], axis=2) / (2.0 * self.area[:, None, None])

    @staticmethod
    def of(mesh: TriMesh) -> "ElementGeometry":
        p = mesh.nodes[mesh.triangles]
        e1 = p[:, 1] - p[:, 0]
        n = np.cross(e1, p[:, 2] - p[:, 0])
        twice_area = np.linalg.norm(n, axis=1)
        z = n / twice_area[:, None]
        x = e1 / np.linalg.norm(e1, axis=1)[:, None]
        y = np.cross(z, x)
        frames = np.stack([x, y, z], axis=2)
        rel = p - p[:, :1]
        local = np.einsum("eld,edk->elk", rel, frames[:, :, :2])
        xl, yl = local[..., 0], local[..., 1]
        # N_l = (a_l + b_l x + c_l y) / 2A with (l, m, n) cyclic over (i, j, k).
        b = np.roll(yl, -1, axis=1) - np.roll(yl, -2, axis=1)
        c = np.roll(xl, -2, axis=1) - np.roll(xl, -1, axis=1)
        return ElementGeometry(frames, local, 0.5 * twice_area, b, c)
