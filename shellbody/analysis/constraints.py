"""Supports as prescribed DOFs, and the check that they remove every rigid-body motion."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SolveError
from ..mesh.trimesh import TriMesh
from ..rigid_motion import rigid_body_modes
from ..scene.model import ShellBody, Support

RIGID_NAMES = ("translation x", "translation y", "translation z", "rotation about x",
               "rotation about y", "rotation about z")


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
    modes = rigid_body_modes(mesh.nodes)
    R, scale = modes[fixed], np.abs(modes).max()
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
