"""Point masses a shell carries: equipment, fittings, ballast (what a Nastran CONM2 on an RBE3 or
an Abaqus *Mass on a distributing coupling models).

A mass m with inertia J (about its point p, global axes) moves as the least-squares rigid fit of
the translations of the nodes that carry it (RBE3-like, :func:`~shellbody.rigid_fit.rigid_fit`):
its kinetic energy is v^T W^T diag(m I, J) W v / 2 with W (6, 6n) the fit.  The shell's stiffness
is unchanged, and a rigid motion of the shell moves the mass rigidly, so the body's mass, centre of
mass and inertia tensor include it exactly.  One node, or nodes on one line, carry a mass on
them only, with no inertia about them (the scene then spreads it over their neighbours too).
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .rigid_fit import rigid_fit


@dataclass(frozen=True, eq=False)
class PointMass:
    name: str
    nodes: np.ndarray     # (k,) the nodes that carry it
    point: np.ndarray     # (3,) its centre of mass
    mass: float
    inertia: np.ndarray   # (3, 3) about ``point``, global axes

    def _local(self) -> np.ndarray:
        """(6, 6) its mass in its own (u, theta): diag(m I, J)."""
        return np.block([[self.mass * np.eye(3), np.zeros((3, 3))], [np.zeros((3, 3)), self.inertia]])

    def carried(self, nodes_xyz: np.ndarray) -> bool:
        """Whether its nodes can carry it: a motion they cannot tell from rest (:func:`rigid_fit`) must
        move none of its mass, so one node or nodes on one line carry a mass on them only, with no
        inertia about them."""
        _, undefined = rigid_fit(nodes_xyz[self.nodes], self.point, self.nodes, len(nodes_xyz))
        return not undefined.size or \
            np.abs(self._local() @ undefined).max() <= 1e-9 * max(self.mass, np.abs(self.inertia).max())

    def matrix(self, nodes_xyz: np.ndarray) -> sp.csr_matrix:
        """(6n, 6n) W^T diag(m I, J) W, W the rigid fit of the carrying nodes' translations."""
        W, _ = rigid_fit(nodes_xyz[self.nodes], self.point, self.nodes, len(nodes_xyz))
        return (W.T @ sp.csr_matrix(self._local()) @ W).tocsr()

    def key(self) -> bytes:
        """What the mass matrix depends on, for cache keys."""
        return hashlib.sha256(repr((self.mass, self.point.tolist(), self.inertia.tolist())).encode()
                              + np.ascontiguousarray(self.nodes, dtype=np.int64).tobytes()).digest()


def point_mass_matrix(masses: tuple[PointMass, ...], nodes_xyz: np.ndarray) -> sp.csr_matrix:
    """(6n, 6n) the sum of the masses' matrices."""
    total = sp.csr_matrix((6 * len(nodes_xyz), 6 * len(nodes_xyz)))
    for m in masses:
        total = total + m.matrix(nodes_xyz)
    return total.tocsr()
