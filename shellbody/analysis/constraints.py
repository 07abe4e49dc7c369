"""Supports as prescribed DOFs, and the check that they remove every rigid-body motion."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SolveError
from ..mesh.trimesh import TriMesh
from ..scene.model import ShellBody, Support

RIGID_NAMES = ("translation x", "translation y", "translation z", "rotation about x",
               "rotation about y", "rotation about z")


def rigid_body_modes(mesh: TriMesh) -> np.ndarray:
    """(6n, 6) rigid motions: unit translations, then unit rotations about the centroid."""
    x = mesh.nodes - mesh.nodes.mean(axis=0)
    modes = np.zeros((mesh.n_nodes, 6, 6))
    for a in range(3):
        modes[:, a, a] = 1.0
        omega = np.eye(3)[a]
        modes[:, :3, 3 + a] = np.cross(omega, x)
        modes[:, 3 + a, 3 + a] = 1.0
    return modes.reshape(-1, 6)


@dataclass
class Prescribed:
    dofs: np.ndarray
    values: np.ndarray

    def free(self, n_dof: int) -> np.ndarray:
        mask = np.ones(n_dof, bool)
        mask[self.dofs] = False
        return np.flatnonzero(mask)


def prescribed_dofs(body: ShellBody, supports: list[Support]) -> Prescribed:
    """Fixed global DOFs and their values; a later support overrides an earlier one."""
    values = {}
    for s in supports:
        if s.body != body.name:
            continue
        for d, v in zip(s.dofs, s.values):
            for n in s.nodes:
                values[6 * int(n) + d] = v
    dofs = np.array(sorted(values), dtype=np.int64)
    return Prescribed(dofs, np.array([values[d] for d in dofs], float))


def unrestrained_rigid_modes(mesh: TriMesh, fixed: np.ndarray) -> np.ndarray:
    """Basis (6, k) of rigid motions the fixed DOFs leave free (k = 0 when fully supported)."""
    R = rigid_body_modes(mesh)[fixed]
    scale = np.abs(rigid_body_modes(mesh)).max()
    if len(fixed) == 0:
        return np.eye(6)
    _, s, vt = np.linalg.svd(R, full_matrices=True)
    rank = int((s > 1e-10 * scale * max(1.0, np.sqrt(len(fixed)))).sum())
    return vt[rank:].T


def check_supported(body: ShellBody, prescribed: Prescribed) -> None:
    free = unrestrained_rigid_modes(body.mesh, prescribed.dofs)
    if free.shape[1]:
        names = sorted({RIGID_NAMES[int(np.argmax(np.abs(v)))] for v in free.T})
        raise SolveError(
            f"body '{body.name}': the supports leave {free.shape[1]} rigid-body motion(s) free "
            f"({', '.join(names)}), so the static problem is singular; add supports"
        )
