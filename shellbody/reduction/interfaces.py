"""Interface frames of a flexible body: where joints and loads act.

An interface is a node selection tied to a frame at a point p:

- ``rigid`` (RBE2-like): the selected nodes move with the frame,
  u_n = u_f + theta_f x (x_n - p), theta_n = theta_f.  The tie is built into
  the FE model before the reduction (it stiffens the selection).
- ``average`` (RBE3-like): the frame moves with the weighted least-squares
  average of the nodes' translations; forces on it are spread over the nodes.
  The FE model is unchanged.

Both give a (6, 6n) operator ``W`` from nodal DOFs to the frame's
(translation, rotation), which the reduction uses to express the frame's
modal motion.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import SceneError
from ..linalg import column_nodes
from ..rigid_fit import rigid_fit
from ..rigid_motion import rigid_link


@dataclass(frozen=True)
class Interface:
    name: str
    nodes: np.ndarray
    point: np.ndarray
    kind: str  # "rigid" or "average"


def average_operator(nodes_xyz: np.ndarray, point: np.ndarray, index: np.ndarray, n_nodes: int,
                     name: str) -> sp.csr_matrix:
    """(6, 6n) frame motion as the least-squares rigid fit to the nodes' translations
    (:func:`rigid_fit`); a selection on one line cannot define the rotation about that line, so that
    case is an error naming the interface."""
    fit, undefined = rigid_fit(nodes_xyz, point, index, n_nodes)
    if undefined.size:
        raise SceneError(f"interface '{name}': an 'average' interface needs nodes that are not all on one "
                         "line; use kind = 'rigid' or select more nodes")
    return fit


def rigid_tie(nodes: np.ndarray, interfaces: list[Interface],
              untied: sp.csr_matrix | None = None) -> tuple[sp.csr_matrix, list[np.ndarray]]:
    """Transformation u = G u_red eliminating the DOFs of nodes tied to rigid interfaces.

    u_red holds the DOFs of the untied nodes (the columns of ``untied``, (6n, r) node by node, that
    belong to untied nodes: by default all six of each node), then 6 DOFs per rigid interface.
    Returns G and, per rigid interface, the indices of its 6 DOFs in u_red.
    """
    n = len(nodes)
    tied = np.zeros(n, bool)
    for f in interfaces:
        if f.kind == "rigid":
            if tied[f.nodes].any():
                raise SceneError(f"interface '{f.name}': a node is tied to two rigid interfaces")
            tied[f.nodes] = True
    columns = sp.csc_matrix(untied if untied is not None else sp.identity(6 * n))
    kept = columns[:, ~tied[column_nodes(columns)]]
    rows, cols, vals = [], [], []
    frame_dofs = []
    for f in interfaces:
        if f.kind != "rigid":
            continue
        link = rigid_link(nodes[f.nodes], f.point)                            # (6k, 6)
        rows.append(np.repeat((6 * f.nodes[:, None] + np.arange(6)).ravel(), 6))
        cols.append(np.tile(6 * len(frame_dofs) + np.arange(6), 6 * len(f.nodes)))
        vals.append(link.ravel())
        frame_dofs.append(kept.shape[1] + 6 * len(frame_dofs) + np.arange(6))
    frames = sp.csr_matrix((np.concatenate(vals or [np.zeros(0)]),
                            (np.concatenate(rows or [np.zeros(0, int)]), np.concatenate(cols or [np.zeros(0, int)]))),
                           shape=(6 * n, 6 * len(frame_dofs)))
    G = sp.hstack([kept, frames], format="csr")
    G.eliminate_zeros()
    return G, frame_dofs
