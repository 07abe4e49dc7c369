"""MITC3+ (Lee, Lee & Bathe 2014) on flat facets, and its edge-centre smoothed variant ECSS-MITC3+.

The published MITC3+ is curved (nodal directors: :mod:`.curved_mitc3_plus`,
``mitc3+``); ``mitc3+-flat`` is its bubble and tied shear on the flat facets
every other element here uses, and the parent ECSS-MITC3+ smooths.

MITC3+ enriches the rotations of MITC3 with a cubic bubble: with the corner
shape functions h_i and f_4 = 27 r s (1 - r - s),

    theta(r, s) = sum_i (h_i - f_4 / 3) theta_i + f_4 theta_4
                = sum_i h_i theta_i + f_4 beta,        beta = theta_4 - mean_i theta_i,

so the two bubble rotations beta (about the facet's x and y axes) are the
element's own DOFs; the displacements stay linear, so the membrane strain is
the CST's.  The bubble adds the curvature grad(f_4) beta, which has zero mean
over the element (f_4 vanishes on its edges) and vanishes at its corners and
centroid.

Transverse shear is tied at six interior points (Lee, Lee & Bathe 2014,
Eq. 15-17), from the covariant shear e_rt = w_,r + g_r . phi, e_st = w_,s +
g_s . phi with phi = (theta_y, -theta_x), bubble included:

    e~_rt = 2/3 (e_rt^B - e_st^B / 2) + 1/3 (e_rt^C + e_st^C) + c (3 s - 1) / 3
    e~_st = 2/3 (e_st^A - e_rt^A / 2) + 1/3 (e_rt^C + e_st^C) + c (1 - 3 r) / 3
    c = e_rt^F - e_rt^D - e_st^F + e_st^E

A (1/6, 2/3), B (2/3, 1/6), C (1/6, 1/6) lie on the lines from the centroid
to the corners; D, E, F lie at distance of order d = 1e-4 from the centroid,
so c is small and only the twisting part of the shear field feeds it.  A
constant covariant field is reproduced exactly (the consistency a patch test
needs).  The element is integrated with the three-point rule of degree 2 at
(1/6, 1/6), (2/3, 1/6), (1/6, 2/3), the rule the published values were computed
with as far as they tell: exact for the membrane, the shear and the nodal
bending, it under-integrates only the bubble's own bending energy (quartic),
which softens the condensed element.  With it the published values (Ko, Lee,
Lee & Bathe 2017) reproduce to 0.2%; with the exact six-point rule of degree 4
the element is stiffer, by 0.1-0.3% on Scordelis-Lo and 1.2-3.7% on the pinched
cylinder (docs/elements.md).  The bubble is condensed element by element in
:mod:`shellbody.assembly`.

ECSS-MITC3+ replaces the constant curvature and membrane strain of each facet
by ECSS-MITC3's edge-centre smoothed linear fields and keeps MITC3+'s bubble
curvature and shear: the bubble curvature is element-local (its mean, which is
what the smoothing averages, is zero), so the condensation stays
element-local.  No published code gives this element; docs/elements.md
measures it against both parents.
"""
from __future__ import annotations

import numpy as np

from .base import RotationBubble, ShellElement, element_constant
from .ecss_mitc3 import edge_centre_smoothing
from .geometry import ElementGeometry
from .operators import TX, TY, W, covariant_to_cartesian, shape_values

# The three-point rule of degree 2 on the triangle, weights summing to 1: the one the published
# values were computed with (module doc).
QUADRATURE_POINTS = np.array([[1 / 6, 1 / 6], [2 / 3, 1 / 6], [1 / 6, 2 / 3]])
QUADRATURE_WEIGHTS = np.full(3, 1 / 3)

TYING_OFFSET = 1e-4   # d of Lee, Lee & Bathe 2014
_third, _d = 1.0 / 3.0, TYING_OFFSET
TYING_POINTS = {
    "A": (1 / 6, 2 / 3), "B": (2 / 3, 1 / 6), "C": (1 / 6, 1 / 6),
    "D": (_third + _d, _third - 2 * _d), "E": (_third - 2 * _d, _third + _d), "F": (_third + _d, _third + _d),
}


def bubble_values(rs: np.ndarray) -> np.ndarray:
    """(P,) f_4 = 27 r s (1 - r - s)."""
    r, s = rs[:, 0], rs[:, 1]
    return 27.0 * r * s * (1 - r - s)


def bubble_gradients(geom: ElementGeometry, rs: np.ndarray) -> np.ndarray:
    """(E, P, 2) grad f_4 in the facet's (x, y) at natural points rs."""
    r, s = rs[:, 0], rs[:, 1]
    natural = np.stack([27.0 * s * (1 - 2 * r - s), 27.0 * r * (1 - r - 2 * s)], axis=1)   # (P, 2)
    xy = geom.local_xy
    jac = np.stack([xy[:, 1] - xy[:, 0], xy[:, 2] - xy[:, 0]], axis=1)
    return np.einsum("eab,pb->epa", np.linalg.inv(jac), natural)


def _covariant_shear(geom: ElementGeometry, r: float, s: float, bubble: bool):
    """Displacement-based (e_rt, e_st) at (r, s): on the nodal DOFs (E, 3, 6) each, or on beta (E, 2)."""
    xy = geom.local_xy
    out = []
    for a, base in enumerate((xy[:, 1] - xy[:, 0], xy[:, 2] - xy[:, 0])):
        if bubble:
            out.append(bubble_values(np.array([[r, s]]))[0] * np.stack([-base[:, 1], base[:, 0]], axis=1))
            continue
        h = shape_values(np.array([[r, s]]))[0]
        op = np.zeros((len(xy), 3, 6))
        op[:, 0, W], op[:, a + 1, W] = -1.0, 1.0
        op[:, :, TY] = h * base[:, :1]
        op[:, :, TX] = -h * base[:, 1:]
        out.append(op)
    return out


def tied_shear_field(tied: dict, r: np.ndarray, s: np.ndarray):
    """e~_rt, e~_st at the points (r, s) from the tied covariant values (module doc): (E, P, ...)."""
    (rt_a, st_a), (rt_b, st_b), (rt_c, st_c) = tied["A"], tied["B"], tied["C"]
    c = (tied["F"][0] - tied["D"][0] - tied["F"][1] + tied["E"][1])[:, None]
    common = (rt_c + st_c) / 3.0
    shape = (1, -1) + (1,) * (rt_a.ndim - 1)
    r, s = r.reshape(shape), s.reshape(shape)
    return ((2.0 / 3.0 * (rt_b - 0.5 * st_b) + common)[:, None] + c * (3 * s - 1) / 3.0,
            (2.0 / 3.0 * (st_a - 0.5 * rt_a) + common)[:, None] + c * (1 - 3 * r) / 3.0)


def assumed_shear(geom: ElementGeometry, bubble: bool) -> np.ndarray:
    """MITC3+ shear at the quadrature points: on the nodal DOFs (E, 2Q, 3, 6), or on beta (E, Q, 2, 2)."""
    tied = {name: _covariant_shear(geom, *rs, bubble) for name, rs in TYING_POINTS.items()}
    r, s = QUADRATURE_POINTS[:, 0], QUADRATURE_POINTS[:, 1]
    gamma = np.swapaxes(covariant_to_cartesian(geom, *tied_shear_field(tied, r, s)), 1, 2)   # (E, Q, 2, ...)
    return gamma if bubble else gamma.reshape(len(gamma), 2 * len(r), 3, 6)


def mitc3_plus_shear(geom: ElementGeometry) -> tuple[np.ndarray, np.ndarray]:
    """The nodal part of MITC3+'s shear and the area each quadrature point integrates."""
    return assumed_shear(geom, bubble=False), geom.area[:, None] * QUADRATURE_WEIGHTS


def bubble_curvature(geom: ElementGeometry, rs: np.ndarray) -> np.ndarray:
    """(E, P, 3, 2) kappa = (theta_y,x, -theta_x,y, theta_y,y - theta_x,x) of f_4 beta per unit
    beta (local theta_x, theta_y) at natural points rs."""
    grad = bubble_gradients(geom, rs)
    curvature = np.zeros(grad.shape[:2] + (3, 2))
    curvature[..., 0, 1] = grad[..., 0]
    curvature[..., 1, 0] = -grad[..., 1]
    curvature[..., 2, 1] = grad[..., 1]
    curvature[..., 2, 0] = -grad[..., 0]
    return curvature


def rotation_bubble(geom: ElementGeometry) -> RotationBubble:
    """The curvature of f_4 beta at the quadrature points, and beta's shear."""
    return RotationBubble(QUADRATURE_POINTS, QUADRATURE_WEIGHTS, bubble_curvature(geom, QUADRATURE_POINTS),
                          assumed_shear(geom, bubble=True))


MITC3_PLUS_FLAT = ShellElement(
    name="mitc3+-flat",
    description="MITC3+ on flat facets: CST membrane, bubble-enriched rotations, MITC3+-tied shear, three-point rule",
    smoothing=element_constant,
    shear=mitc3_plus_shear,
    bubble=rotation_bubble,
)

ECSS_MITC3_PLUS = ShellElement(
    name="ecss-mitc3+",
    description="ECSS-MITC3+: edge-centre smoothed membrane and bending, MITC3+ bubble and shear, three-point rule",
    smoothing=edge_centre_smoothing,
    shear=mitc3_plus_shear,
    bubble=rotation_bubble,
)
