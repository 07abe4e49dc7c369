"""Strain-displacement operators of a flat triangle, vectorised over elements.

An operator is an array (E, R, 3, 6): for each element, R strain rows acting
on the 6 DOFs (u, v, w, theta_x, theta_y, theta_z) of its 3 nodes.  Local
operators act on local-frame DOFs; :func:`to_global` turns them into
operators on global DOFs (Eq. 34-37, q_hat = T^T q_bar), and
:func:`operator_matrix` scatters them into a sparse (E*R, 6n) matrix.
Strains are Voigt vectors (eps_x, eps_y, gamma_xy); curvatures follow
Eq. 42: kappa_x = dtheta_y/dx, kappa_y = -dtheta_x/dy,
kappa_xy = dtheta_y/dy - dtheta_x/dx; transverse shear
gamma_xz = dw/dx + theta_y, gamma_yz = dw/dy - theta_x.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .geometry import ElementGeometry

U, V, W, TX, TY, TZ = range(6)

# Natural coordinates (r, s) of the edge centres E1 (ij), E2 (jk), E3 (ki).
EDGE_CENTRES = np.array([[0.5, 0.0], [0.5, 0.5], [0.0, 0.5]])


def shape_values(rs: np.ndarray) -> np.ndarray:
    """(P, 3) linear shape functions N_i, N_j, N_k at natural points (r, s)."""
    r, s = rs[:, 0], rs[:, 1]
    return np.column_stack([1 - r - s, r, s])


def to_global(local: np.ndarray, geom: ElementGeometry) -> np.ndarray:
    """Map an operator on local DOFs to global DOFs: coefficient c_loc -> lambda^e c_loc."""
    frames_t = np.swapaxes(geom.frames, 1, 2)  # (E, 3, 3): row d holds axis d
    # every translation and rotation triple of an element as one row: one (rows, 3) x (3, 3) product
    # per element, 4-6 times faster at 1e5 elements than one per operator row
    return (local.reshape(len(local), -1, 3) @ frames_t).reshape(local.shape)


def operator_matrix(ops: np.ndarray, triangles: np.ndarray, n_nodes: int) -> sp.csr_matrix:
    """Scatter an (E, R, 3, 6) global operator into a sparse (E*R, 6 n_nodes) matrix.

    Built in CSR directly: every row holds its element's 18 DOFs once (a triangle's three nodes
    are distinct), 7 times faster at 1e5 elements than through coordinates."""
    n_el, n_rows = ops.shape[:2]
    cols = np.broadcast_to((6 * triangles)[:, None, :, None] + np.arange(6), ops.shape)
    matrix = sp.csr_matrix((ops.ravel(), cols.ravel(), np.arange(0, ops.size + 1, 18)),
                           shape=(n_el * n_rows, 6 * n_nodes))
    matrix.sort_indices()
    return matrix


def membrane_local(geom: ElementGeometry) -> np.ndarray:
    """Constant membrane strain of the CST (Eq. 47)."""
    g = geom.grad_n
    op = np.zeros((len(g), 3, 3, 6))
    op[:, 0, :, U] = g[..., 0]
    op[:, 1, :, V] = g[..., 1]
    op[:, 2, :, U] = g[..., 1]
    op[:, 2, :, V] = g[..., 0]
    return op


def bending_local(geom: ElementGeometry) -> np.ndarray:
    """Constant curvature of linear rotations (Eq. 48)."""
    g = geom.grad_n
    op = np.zeros((len(g), 3, 3, 6))
    op[:, 0, :, TY] = g[..., 0]
    op[:, 1, :, TX] = -g[..., 1]
    op[:, 2, :, TY] = g[..., 1]
    op[:, 2, :, TX] = -g[..., 0]
    return op


def edge_shear_gap(geom: ElementGeometry, a: int, b: int) -> np.ndarray:
    """(E, 3, 6) tangential shear strain along edge a->b, times its length.

    Integrating gamma . dx along the straight edge with linear w and theta
    gives (w_b - w_a) + t . phi_mid with t = x_b - x_a and
    phi = (theta_y, -theta_x) at the edge centre, exactly.
    """
    t = geom.local_xy[:, b] - geom.local_xy[:, a]
    op = np.zeros((len(t), 3, 6))
    op[:, a, W], op[:, b, W] = -1.0, 1.0
    for n in (a, b):
        op[:, n, TY] = 0.5 * t[:, 0]
        op[:, n, TX] = -0.5 * t[:, 1]
    return op


def covariant_to_cartesian(geom: ElementGeometry, e_rt: np.ndarray, e_st: np.ndarray) -> np.ndarray:
    """gamma = J^-1 (e_rt, e_st) with the rows of J the covariant base vectors g_r, g_s."""
    xy = geom.local_xy
    jac = np.stack([xy[:, 1] - xy[:, 0], xy[:, 2] - xy[:, 0]], axis=1)
    jinv = np.linalg.inv(jac)
    return np.einsum("eab,eb...->ea...", jinv, np.stack([e_rt, e_st], axis=1))


def mitc3_shear_local(geom: ElementGeometry, rs: np.ndarray) -> np.ndarray:
    """MITC3 transverse shear (Lee & Bathe 2004) at natural points rs: (E, 2P, 3, 6).

    Tying: e_rt(r, s) = e1 + c s, e_st(r, s) = e2 - c r with
    c = (e_rt - e_st)|_(1/2,1/2) - e1 + e2; e1, e2 and the edge-3 value are the
    shear gaps of edges ij, ik and kj.  Replaces the garbled Eq. 51-53.
    """
    e1 = edge_shear_gap(geom, 0, 1)
    e2 = edge_shear_gap(geom, 0, 2)
    c = edge_shear_gap(geom, 2, 1) - e1 + e2
    parts = []
    for r, s in rs:
        parts.append(covariant_to_cartesian(geom, e1 + s * c, e2 - r * c))
    return np.concatenate(parts, axis=1)


def dsg3_shear_local(geom: ElementGeometry) -> np.ndarray:
    """DSG3 transverse shear (Bletzinger, Bischoff & Ramm 2000): (E, 2, 3, 6).

    The shear gaps at nodes j and k, measured from node i, are interpolated
    linearly; their gradient gives a constant shear strain J^-1 (gap_j, gap_k).
    It depends on which node is i, as the original DSG3 does.
    """
    return covariant_to_cartesian(geom, edge_shear_gap(geom, 0, 1), edge_shear_gap(geom, 0, 2))


def drilling_local(geom: ElementGeometry, rs: np.ndarray) -> np.ndarray:
    """theta_z - (dv/dx - du/dy) / 2 at natural points rs: (E, P, 3, 6).

    The Hughes-Brezzi drilling strain: zero for every rigid motion, so the
    penalty on it adds no zero-energy mode and removes none.
    """
    g = geom.grad_n
    n = shape_values(rs)
    op = np.zeros((len(g), len(rs), 3, 6))
    op[..., TZ] = n[None]
    op[..., V] = -0.5 * g[:, None, :, 0]
    op[..., U] = 0.5 * g[:, None, :, 1]
    return op


def voigt_rotation(q: np.ndarray) -> np.ndarray:
    """(..., 3, 3) map of Voigt strains (eps_x, eps_y, gamma_xy) under eps' = Q eps Q^T."""
    a, b, c, d = q[..., 0, 0], q[..., 0, 1], q[..., 1, 0], q[..., 1, 1]
    return np.stack([
        np.stack([a * a, b * b, a * b], -1),
        np.stack([c * c, d * d, c * d], -1),
        np.stack([2 * a * c, 2 * b * d, a * d + b * c], -1),
    ], -2)


def rotate_about(v: np.ndarray, axis: np.ndarray, cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    """Rodrigues' rotation of vectors v (..., 3, k) about unit axes (..., 3)."""
    ax = axis[..., :, None]
    cross = np.cross(axis[..., None, :], np.swapaxes(v, -1, -2))
    return v * cos[..., None, None] + np.swapaxes(cross, -1, -2) * sin[..., None, None] + \
        ax * np.sum(ax * v, axis=-2, keepdims=True) * (1 - cos[..., None, None])
