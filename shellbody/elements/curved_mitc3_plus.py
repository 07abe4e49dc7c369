"""MITC3+ as Lee, Lee & Bathe (2014) define it: a continuum-mechanics (degenerated) shell with nodal directors.

The flat-facet elements of this package see the shell's curvature only between
facets.  MITC3+ interpolates the geometry with a director V_k at each corner,

    X(r, s, zeta) = sum_k h_k x_k + zeta t/2 sum_k h_k V_k,

and the displacement with the director's rotation d_k = theta_k x V_k
(Lee, Lee & Bathe 2014, Eq. 1-4), the cubic bubble included:

    u = sum_k h_k u_k + zeta t/2 (sum_k f_k d_k + f_4 d_4),   f_k = h_k - f_4/3,

with d_4 the bubble's own director rotation (two DOFs in the plane normal to
V_4 = mean V_k, which is also the bubble's geometric director, so the bubble
drops out of X).  The covariant strains e_ij = (g_i . u_,j + g_j . u_,i)/2
with g_i = X_,i are taken at MITC3+'s three-point rule in (r, s) and two Gauss points
in zeta, without e_zz (plane stress leaves the normal strain free); the transverse shears e_rz, e_sz are replaced by MITC3+'s tied field
(:func:`.mitc3_plus.tied_shear_field`, tied at each zeta) and the strains are
carried into an orthonormal frame with e_3 along the director, where plane
stress (sigma_33 = 0) applies.  The bubble is condensed element by element.

Directors: the area-weighted nodal normal at smooth nodes (that of the
mirrored mesh on a symmetry plane); at a fold (a facet
more than FOLD_ANGLE from the nodal normal, or a junction edge) each facet
uses its own normal, so the director is discontinuous there as a folded
shell's is.  d_k = theta_k x V_k does not see theta_k . V_k: that component
is held by the drilling rows of :mod:`.nodal_director` (smooth nodes) or the
drilling penalty (nodes that keep six DOFs).

With every V_k equal to the facet normal the element is the flat MITC3+
(tested to round-off).  Mass and stress recovery use the facet's section: the
membrane strain and curvature at the centroid (zeta = 0 and the difference of
zeta = +-1 over t, where the bubble's gradient vanishes), in the frame of the
centroid's director.
"""
from __future__ import annotations

import numpy as np

from ..material import Section
from ..mesh.trimesh import TriMesh
from .base import CurvedOperators, ShellElement, element_constant
from .geometry import ElementGeometry
from .mitc3_plus import (QUADRATURE_POINTS, QUADRATURE_WEIGHTS, TYING_POINTS, tied_shear_field, bubble_values)
from .nodal_director import fold_nodes
from .operators import shape_values

THICKNESS_POINTS = np.array([-1.0, 1.0]) / np.sqrt(3.0)   # two-point Gauss in zeta, weights 1
SHAPE_GRADIENTS = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])   # dh_k / d(r, s)
VOIGT_PAIRS = (np.array([0, 1, 0, 0, 1]), np.array([0, 1, 1, 2, 2]))   # (a, b) of eps_11 ... gamma_23
VOIGT_FACTORS = np.array([1.0, 1.0, 2.0, 2.0, 2.0])
CHUNK = 256   # elements per batch: 256 assembled fastest of 64 to 4096 (the strain arrays stay in cache)


def element_directors(mesh: TriMesh, geom: ElementGeometry, normals: np.ndarray) -> np.ndarray:
    """(E, 3, 3) the director of each element corner: the nodal normal, or the facet's own at a fold."""
    V = normals[mesh.triangles]
    fold = fold_nodes(mesh, geom, normals)[mesh.triangles]
    V[fold] = np.broadcast_to(geom.normals[:, None, :], V.shape)[fold]
    return V


def _tangent_basis(v: np.ndarray, towards: np.ndarray) -> np.ndarray:
    """(..., 3, 2) orthonormal e_1, e_2 normal to v, e_1 along the projection of ``towards``."""
    e3 = v / np.linalg.norm(v, axis=-1, keepdims=True)
    e1 = towards - np.sum(towards * e3, axis=-1, keepdims=True) * e3
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    return np.stack([e1, np.cross(e3, e1)], axis=-1)


class _Element:
    """The kinematics of a batch of curved triangles; strains act on 18 nodal DOFs then 2 bubble DOFs."""

    def __init__(self, x: np.ndarray, V: np.ndarray, x_axis: np.ndarray, t: float):
        self.x, self.V, self.t, self.x_axis = x, V, t, x_axis
        self.dx = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]], axis=1)   # (E, 2, 3) x_,r, x_,s
        self.dV = np.stack([V[:, 1] - V[:, 0], V[:, 2] - V[:, 0]], axis=1)
        self.bubble_basis = _tangent_basis(V.mean(axis=1), x_axis)          # (E, 3, 2): d_4 = basis beta

    def covariant(self, rs: np.ndarray, zeta: np.ndarray):
        """Base vectors g_r, g_s, g_z (E, P, Z, 3, 3) and covariant strains e_ij per DOF (E, P, Z, 3, 3, 20).

        g_i . u_,j term by term: a translation u_k gives g_i h_k,j, a rotation theta_k
        g_i . (theta_k x V_k) = theta_k . (V_k x g_i), the bubble g_i . B beta."""
        n_el, P, Z, t = len(self.x), len(rs), len(zeta), self.t
        h = shape_values(rs)                                         # (P, 3)
        r, s = rs[:, 0], rs[:, 1]
        f4 = bubble_values(rs)
        df4 = np.stack([27.0 * s * (1 - 2 * r - s), 27.0 * r * (1 - r - 2 * s)], axis=1)   # (P, 2)
        half = 0.5 * t * zeta                                        # (Z,)
        # d/d(r, s, zeta) of the director term's shape functions f_k (k = 1..3) and f_4, per (P, Z)
        rot = np.empty((P, Z, 3, 3))                                 # [p, z, j, k]
        rot[:, :, :2] = half[None, :, None, None] * (SHAPE_GRADIENTS.T[None] - df4[:, :, None] / 3.0)[:, None]
        rot[:, :, 2] = 0.5 * t * (h - f4[:, None] / 3.0)[:, None]
        bub = np.empty((P, Z, 3))
        bub[:, :, :2] = half[None, :, None] * df4[:, None]
        bub[:, :, 2] = 0.5 * t * f4[:, None]
        g = np.empty((n_el, P, Z, 3, 3))
        g[..., :2, :] = self.dx[:, None, None] + half[None, None, :, None, None] * self.dV[:, None, None]
        g[..., 2, :] = 0.5 * t * np.einsum("pk,ekd->epd", h, self.V)[:, :, None]
        gu = np.zeros((n_el, P, Z, 3, 3, 20))                        # [i, j, dof]
        cross = np.cross(self.V[:, None, None, None], g[..., :, None, :])   # (E, P, Z, i, k, 3): V_k x g_i
        for k in range(3):
            gu[..., :2, 6 * k:6 * k + 3] = g[..., :, None, :] * SHAPE_GRADIENTS[k][:, None]
            gu[..., 6 * k + 3:6 * k + 6] = rot[None, :, :, None, :, k, None] * cross[..., :, None, k, :]
        gu[..., 18:] = bub[None, :, :, None, :, None] * (g @ self.bubble_basis[:, None, None])[..., :, None, :]
        return g, 0.5 * (gu + np.swapaxes(gu, 3, 4))

    def local_strains(self, rs: np.ndarray, zeta: np.ndarray, tied: bool):
        """(eps_11, eps_22, gamma_12, gamma_13, gamma_23) per DOF (E, P, Z, 5, 20) in the director frame,
        and det J (E, P, Z); with ``tied``, e_rz and e_sz are MITC3+'s assumed field."""
        g, e = self.covariant(rs, zeta)
        # e_zz is an artefact of the inextensible director and plane stress leaves the normal strain
        # free; carried into the frame it stiffens e_11, e_22 and locks thin curved shells (docs/elements.md).
        e[..., 2, 2, :] = 0.0
        if tied:
            at = {name: self.covariant(np.array([p]), zeta)[1][:, 0] for name, p in TYING_POINTS.items()}
            shears = tied_shear_field({k: (v[:, :, 0, 2], v[:, :, 1, 2]) for k, v in at.items()}, rs[:, 0], rs[:, 1])
            for a, field in enumerate(shears):
                e[..., a, 2, :] = e[..., 2, a, :] = field
        frame = np.concatenate([_tangent_basis(g[..., 2, :], self.x_axis[:, None, None]),
                                (g[..., 2, :] / np.linalg.norm(g[..., 2, :], axis=-1, keepdims=True))[..., None]],
                               axis=-1)                               # (E, P, Z, 3, 3) columns e_a
        lam = np.einsum("epzxi,epzxa->epzia", np.linalg.inv(g), frame)   # g^i . e_a, g^i the columns of J^-1
        # (eps_11, eps_22, gamma_12, gamma_13, gamma_23) = sum_ij w_ab e_ij lam_ia lam_jb, w = 1 or 2
        a, b = VOIGT_PAIRS
        weights = VOIGT_FACTORS * lam[..., :, None, a] * lam[..., None, :, b]          # (E, P, Z, i, j, 5)
        voigt = np.swapaxes(weights.reshape(weights.shape[:3] + (9, 5)), -1, -2) @ e.reshape(e.shape[:3] + (9, 20))
        return voigt, np.linalg.det(g)


def _material(section: Section, shear_factor: np.ndarray, elements: np.ndarray) -> np.ndarray:
    """(e, 5, 5) plane stress of ``elements`` in the director frame, kappa G on the shears times the
    stabilisation factor (E,)."""
    n = len(shear_factor)
    C = np.zeros((len(elements), 5, 5))
    C[:, :3, :3] = section.element_plane_stress(n)[elements]
    C[:, 3, 3] = C[:, 4, 4] = section.element_shear_modulus(n)[elements] * shear_factor[elements]
    return C


def _condensed_root(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """From energy rows (E, R, 20) = [R_e | G_e] the root of the Schur complement on the 18 nodal DOFs,
    and beta = -U^-1 Q^T R_e q with G_e = Q U (as :meth:`ShellOperators._condensed_bubble`)."""
    q, u = np.linalg.qr(rows[..., 18:])
    nodal = rows[..., :18]
    along = np.einsum("era,erq->eaq", q, nodal)
    projected = nodal - q @ along
    return np.linalg.qr(projected, mode="r"), -np.linalg.solve(u, along)


def curved_operators(mesh: TriMesh, geom: ElementGeometry, section: Section, shear_factor: np.ndarray,
                     normals: np.ndarray) -> CurvedOperators:
    """The curved MITC3+ element's operators (module doc) with directors from the nodal ``normals``
    (those of :class:`.nodal_director.NodalDirector`, so the drilling rows hold what the element does not see)."""
    V = element_directors(mesh, geom, normals)
    thickness = section.element_thickness(mesh.n_elements)
    weights = (0.5 * QUADRATURE_WEIGHTS)[:, None] * np.ones(len(THICKNESS_POINTS))   # (Q, Z): r, s area 1/2
    parts, order, batches = [], [], []
    for t in np.unique(thickness):   # the kinematics take one thickness a batch (a shell has few)
        group = np.flatnonzero(thickness == t)
        batches += [(t, group[lo:lo + CHUNK]) for lo in range(0, len(group), CHUNK)]
    for t, sl in batches:
        order.append(sl)
        el = _Element(mesh.nodes[mesh.triangles[sl]], V[sl], geom.frames[sl, :, 0], float(t))
        eps, det = el.local_strains(QUADRATURE_POINTS, THICKNESS_POINTS, tied=True)
        root = np.linalg.cholesky(_material(section, shear_factor, sl)).swapaxes(1, 2)   # C = L L^T -> L^T
        rows = np.sqrt(det * weights)[..., None, None] * np.einsum("eab,epzbq->epzaq", root, eps)
        energy, bubble = _condensed_root(rows.reshape(len(eps), -1, 20))
        centre, _ = el.local_strains(np.array([[1 / 3, 1 / 3]]), np.array([-1.0, 0.0, 1.0]), tied=False)
        shear, _ = el.local_strains(QUADRATURE_POINTS, np.zeros(1), tied=True)
        fold = lambda op: op[..., :18] + op[..., 18:] @ bubble                      # bubble condensed in
        centre = fold(centre[:, 0, :, :3].reshape(len(eps), 9, 20)).reshape(-1, 3, 3, 18)
        parts.append((energy, centre[:, 1], (centre[:, 2] - centre[:, 0]) / t,
                      fold(shear[:, :, 0, 3:].reshape(len(eps), -1, 20))))
    back = np.argsort(np.concatenate(order))
    energy, membrane, bending, shear = (np.concatenate(p)[back] for p in zip(*parts))
    as_ops = lambda a: a.reshape(a.shape[:2] + (3, 6))
    return CurvedOperators(energy, as_ops(membrane), as_ops(bending), as_ops(shear),
                           geom.area[:, None] * QUADRATURE_WEIGHTS)


MITC3_PLUS = ShellElement(
    name="mitc3+",
    description="MITC3+ (Lee, Lee & Bathe 2014): curved, nodal directors, bubble rotations, tied shear, three-point rule",
    smoothing=element_constant,
    curved=curved_operators,
)
