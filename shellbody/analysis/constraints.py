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


def free_rigid_motions(mesh: TriMesh, fixed: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """(part, coefficients (6, k) on the part's rigid motions) of every connected part of the mesh
    (:attr:`.TriMesh.parts`) that the fixed DOFs leave k > 0 rigid motions."""
    count, labels = mesh.parts
    modes = rigid_body_modes(mesh.nodes)
    scale = np.abs(modes).max()
    part_of_fixed = labels[fixed // 6]
    free = []
    for p in range(count):
        R = modes[fixed[part_of_fixed == p]]
        if not len(R):
            free.append((p, np.eye(6)))
            continue
        _, s, vt = np.linalg.svd(R, full_matrices=True)
        rank = int((s > 1e-10 * scale * max(1.0, np.sqrt(len(R)))).sum())
        if rank < 6:
            free.append((p, vt[rank:].T))
    return free


def unrestrained_rigid_modes(mesh: TriMesh, fixed: np.ndarray) -> np.ndarray:
    """Basis (6n, k) of the rigid motions the fixed DOFs leave free, each part's on its own
    (k = 0 when every part is supported)."""
    modes, labels = rigid_body_modes(mesh.nodes), np.repeat(mesh.parts[1], 6)
    columns = [(modes * (labels == p)[:, None]) @ c for p, c in free_rigid_motions(mesh, fixed)]
    return np.hstack(columns) if columns else np.zeros((6 * mesh.n_nodes, 0))


def check_supported(body: ShellBody, prescribed: Prescribed) -> None:
    free = free_rigid_motions(body.mesh, prescribed.dofs)
    if not free:
        return
    k = sum(c.shape[1] for _, c in free)
    names = sorted({RIGID_NAMES[int(np.argmax(np.abs(v)))] for _, c in free for v in c.T})
    count = body.mesh.parts[0]
    which = "" if count == 1 else (
        f" of {len(free)} of its {count} disconnected parts ({'; '.join(body.mesh.part_names()[p] for p, _ in free)})")
    raise SolveError(
        f"body '{body.name}': the supports leave {k} rigid-body motion(s){which} free "
        f"({', '.join(names)}), so the static problem is singular; add supports"
    )
