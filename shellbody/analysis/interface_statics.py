"""A flexible body held at one interface and loaded at the others, solved two ways: in full
finite elements, and with its reduced (modal) body.  The two give the same stresses when the
reduced body's probes carry the static correction of the interface loads
(:mod:`.modal_probes`); this is how docs/limits.md measures stress recovery.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..linalg import column_nodes, solve_symmetric
from ..reduction.interfaces import Interface, rigid_tie
from ..reduction.reduced_body import ReducedBody
from ..rigid_motion import rigid_link
from ..scene.model import ShellBody
from .discretize import body_operators


def full_static(body: ShellBody, held: str, loads: dict[str, np.ndarray]) -> np.ndarray:
    """Nodal DOFs (6n) of the body with its rigid interface ``held`` clamped and ``loads`` (force and
    torque, global axes) on its other rigid interfaces."""
    interfaces = [Interface(i.name, i.nodes, i.point, i.kind) for i in body.interfaces.values()]
    ops = body_operators(body)
    G, frame_dofs = rigid_tie(body.mesh.nodes, interfaces)
    dofs = {f.name: d for f, d in zip((f for f in interfaces if f.kind == "rigid"), frame_dofs)}
    root = (ops.energy_operator() @ G).tocsc()   # G^T K G = root^T root
    f = np.zeros(root.shape[1])
    for name, w in loads.items():
        f[dofs[name]] += w
    free = np.setdiff1d(np.arange(root.shape[1]), dofs[held])
    held_root = root[:, free].tocsr()
    u = np.zeros(root.shape[1])
    u[free] = solve_symmetric((held_root.T @ held_root).tocsr(), f[free], "the held body's static solve",
                              column_nodes(G)[free], root=held_root)
    return G @ u


def reduced_static(red: ReducedBody, held: str, loads: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Modal coordinates q and interface loads f (6 per interface, body axes = global at rest) of the
    reduced body held at ``held``: the loads and the held frame's reaction balance
    (rigid equilibrium), and Omega^2 q = sum_i Phi_i^T f_i."""
    names = list(red.interfaces)
    f = np.zeros((len(names), 6))
    for name, w in loads.items():
        f[names.index(name)] = w
    # the reaction at the held frame balances the loads' resultant about it
    rigid = {n: rigid_link(red.interfaces[n].position[None, :], np.zeros(3)) for n in names}   # (6, 6) frame motion
    resultant = sum(rigid[n].T @ f[k] for k, n in enumerate(names))
    f[names.index(held)] = -np.linalg.solve(rigid[held].T, resultant)
    q = sum(red.interfaces[n].modal.T @ f[k] for k, n in enumerate(names)) / red.omega2
    return q, f.ravel()
