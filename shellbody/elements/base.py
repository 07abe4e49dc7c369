"""The one interface every shell element implements.

An element is described by how it smooths the constant membrane and bending
strains of each facet (its :class:`Smoothing`) and by its transverse-shear
operator.  The assembler (``shellbody.assembly``) turns these into sparse
matrices; nothing here loops over elements.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import scipy.sparse as sp

from ..mesh.trimesh import TriMesh
from .geometry import ElementGeometry
from .operators import EDGE_CENTRES, mitc3_shear_local

# A symmetry plane as (point, normal); ECSS mirrors strains across it.
Plane = tuple[np.ndarray, np.ndarray]
ON_PLANE = 1e-8   # a point within this fraction of the mesh size of a plane lies on it


def plane_offset(x: np.ndarray, plane: Plane) -> tuple[np.ndarray, np.ndarray]:
    """Signed distances of points x (..., 3) from a plane, and its unit normal."""
    point, n = plane
    n = np.asarray(n, float) / np.linalg.norm(n)
    return (x - np.asarray(point, float)) @ n, n


@dataclass(frozen=True)
class Smoothing:
    """Sample points of the smoothed membrane/bending strain and how to reach them.

    ``S`` maps the stacked constant element strains (3E, each in its element
    frame) to strains at P sample points (3P); ``domain`` (P, E) holds the area
    of element e that sample point p integrates, so that with the elements'
    section matrices D_e, K = B^T S^T diag(sum_e domain_pe D_e) S B is exact.
    ``corners`` maps the sample-point strains to the strains at the three
    corners of every element, in that element's frame (9E), which defines the
    element's strain field for stress recovery.
    """

    S: sp.csr_matrix
    domain: sp.csr_matrix
    corners: sp.csr_matrix

    def weighted(self, per_element: np.ndarray) -> np.ndarray:
        """(P,) each sample point's integral of an element-wise constant field (a thickness power)."""
        return self.domain @ per_element


@dataclass(frozen=True)
class RotationBubble:
    """What the bubble rotations beta (local theta_x, theta_y) add at the element's quadrature points."""

    points: np.ndarray     # (Q, 2) natural coordinates
    weights: np.ndarray    # (Q,) fractions of the element area
    curvature: np.ndarray  # (E, Q, 3, 2) curvature per unit beta
    shear: np.ndarray      # (E, Q, 2, 2) Cartesian transverse shear per unit beta


@dataclass(frozen=True)
class CurvedOperators:
    """A curved element's own energy and strain operators on the 18 global DOFs of each element, its
    bubble condensed in."""

    energy_root: np.ndarray   # (E, 18, 18) G_e with K_e = G_e^T G_e, bubble condensed
    membrane: np.ndarray      # (E, 3, 3, 6) centroid membrane strain, director frame
    bending: np.ndarray       # (E, 3, 3, 6) centroid curvature
    shear: np.ndarray         # (E, 2Q, 3, 6) transverse shear at the quadrature points, zeta = 0
    shear_area: np.ndarray    # (E, Q) area each shear point stands for


@dataclass(frozen=True)
class ShellElement:
    """``shear`` gives the shear operator on the nodal DOFs at its points and the area of each;
    ``bubble``, for bubble-enriched elements, what the element's own rotations add at those points
    (which then are its quadrature points for bending too).  A curved element (nodal directors,
    :mod:`.curved_mitc3_plus`) builds all its operators itself with ``curved`` instead."""

    name: str
    description: str
    smoothing: Callable[[TriMesh, ElementGeometry, Sequence[Plane], str, np.ndarray | None], Smoothing]
    shear: Callable[[ElementGeometry], tuple[np.ndarray, np.ndarray]] | None = None
    bubble: Callable[[ElementGeometry], RotationBubble] | None = None
    curved: Callable[..., CurvedOperators] | None = None


def element_constant(mesh: TriMesh, geom: ElementGeometry, planes: Sequence[Plane],
                     transfer: str, regions: np.ndarray | None = None) -> Smoothing:
    """No smoothing: one sample point per element at its own constant strain."""
    n_el = mesh.n_elements
    return Smoothing(
        S=sp.identity(3 * n_el, format="csr"),
        domain=sp.diags(geom.area, format="csr"),
        corners=sp.kron(sp.identity(n_el), sp.kron(np.ones((3, 1)), np.eye(3)), format="csr"),
    )


def mitc3_shear(geom: ElementGeometry) -> tuple[np.ndarray, np.ndarray]:
    """MITC3 shear at the edge centres, which integrates its (linear)^2 energy exactly."""
    ops = mitc3_shear_local(geom, EDGE_CENTRES)
    return ops, np.repeat(geom.area[:, None] / 3.0, 3, axis=1)
