"""Geometric (stress) stiffness of a prestressed shell: the first step of geometric stiffening.

Under membrane stress resultants N (per element, 2x2 in the element frame;
:func:`membrane_resultants` recovers them from a displacement), the second-order
work of the translations is (1/2) sum_e A_e sum_c (grad u_c)^T N (grad u_c), c = x, y, z, with
the in-plane gradients of the linear shape functions of each flat facet (the sum over the three
global components is the same in any frame).  Its matrix K_sigma adds to K: a tension stiffens
bending, as centrifugal loads stiffen a spinning blade (Southwell: omega^2 = omega_0^2 + 1.193
Omega^2 for the first flapwise mode of a uniform cantilever, checked in
``tests/test_geometric_stiffness.py``).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .assembly import ShellOperators
from .elements.geometry import ElementGeometry
from .mesh.trimesh import TriMesh


def membrane_resultants(ops: ShellOperators, u: np.ndarray) -> np.ndarray:
    """(E, 2, 2) membrane stress resultants N = t D0 eps of the displacement u, element frames
    (the mean of the element's corner strains)."""
    eps = ops.corner_membrane_strains(u).mean(axis=1)                  # (E, 3): eps_x, eps_y, gamma_xy
    n = ops.section.material.stress(ops.thickness[:, None] * eps)
    return np.stack([np.stack([n[:, 0], n[:, 2]], -1), np.stack([n[:, 2], n[:, 1]], -1)], -2)


def geometric_stiffness(mesh: TriMesh, resultants: np.ndarray) -> sp.csr_matrix:
    """K_sigma (6n x 6n) of the membrane resultants (E, 2, 2), on the translational DOFs."""
    geo = ElementGeometry.of(mesh)
    grad = geo.grad_n                                                  # (E, 3, 2)
    block = geo.area[:, None, None] * np.einsum("eid,edf,ejf->eij", grad, resultants, grad)   # (E, 3, 3)
    tri = mesh.triangles
    rows = 6 * tri[:, :, None, None] + np.arange(3)[None, None, None, :]          # (E, 3, 1, 3)
    cols = 6 * tri[:, None, :, None] + np.arange(3)[None, None, None, :]          # (E, 1, 3, 3)
    rows, cols = np.broadcast_arrays(rows, cols)
    values = np.broadcast_to(block[..., None], rows.shape)
    n = 6 * mesh.n_nodes
    return sp.csr_matrix((values.ravel(), (rows.ravel(), cols.ravel())), shape=(n, n))
