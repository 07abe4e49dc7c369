"""Stress recovery from a displacement vector: strains and von Mises stress at the
top (z = +t/2, on the side the facet normal points to), middle and bottom surfaces.

Each element's membrane strain and curvature come from its own strain field
(constant for MITC3 and DSG3, linear for ECSS-MITC3, the mean of its nodes'
smoothed strains for NS-FEM), evaluated at its corners.  The middle surface
adds the transverse shear stress, taken at its parabolic peak 1.5 Q / t with
Q = kappa G t gamma times the element's shear stabilisation factor.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..assembly import ShellOperators
from ..material import SHEAR_CORRECTION

SURFACES = {"top": 0.5, "middle": 0.0, "bottom": -0.5}


@dataclass
class SurfaceStress:
    corner_von_mises: dict[str, np.ndarray]  # surface -> (E, 3) at element corners

    def element(self, surface: str) -> np.ndarray:
        """Element-centroid value (the mean of a linear field's corner values)."""
        return self.corner_von_mises[surface].mean(axis=1)

    def nodal(self, surface: str, triangles: np.ndarray, n_nodes: int) -> np.ndarray:
        """Unweighted mean over the elements around each node."""
        vals = self.corner_von_mises[surface]
        total = np.bincount(triangles.ravel(), vals.ravel(), minlength=n_nodes)
        count = np.bincount(triangles.ravel(), minlength=n_nodes)
        return total / np.maximum(count, 1)


def von_mises(sx, sy, txy, txz=0.0, tyz=0.0):
    return np.sqrt(np.maximum(sx * sx - sx * sy + sy * sy + 3.0 * (txy * txy + txz * txz + tyz * tyz), 0.0))


def corner_strains(ops: ShellOperators, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(E, 3, 3) membrane strains and curvatures at element corners, in element frames."""
    sm = ops.smoothing
    kap = sm.corners @ (sm.S @ (ops.bending @ u))
    return ops.corner_membrane_strains(u), kap.reshape(ops.mesh.n_elements, 3, 3)


def surface_stresses(ops: ShellOperators, u: np.ndarray, eps: np.ndarray, kap: np.ndarray) -> dict[str, np.ndarray]:
    """Stress components (sx, sy, txy, txz, tyz) per surface, shape (E, P, 5), element frames, from
    strains eps, kap of shape (E, P, 3) at P points per element; the shear stress is on the middle only."""
    sec = ops.section
    t = ops.thickness[:, None, None]
    w = ops.shear_weights
    gamma = np.einsum("ep,epa->ea", w / w.sum(axis=1, keepdims=True), ops.shear_strains(u))
    G = np.asarray(sec.material.G)[..., None]   # one, or one per element
    tau = 1.5 * SHEAR_CORRECTION * G * ops.shear_factor[:, None] * gamma
    out = {}
    for name, zeta in SURFACES.items():
        s = np.zeros(eps.shape[:2] + (5,))
        s[..., :3] = sec.material.stress(eps + zeta * t * kap)
        if name == "middle":
            s[..., 3:] = tau[:, None, :]
        out[name] = s
    return out


def surface_von_mises(ops: ShellOperators, u: np.ndarray, eps: np.ndarray, kap: np.ndarray) -> dict[str, np.ndarray]:
    """Von Mises stress per surface from strains eps, kap of shape (E, P, 3) at P points per element."""
    return {name: von_mises(*np.moveaxis(s, -1, 0)) for name, s in surface_stresses(ops, u, eps, kap).items()}


def recover_stress(ops: ShellOperators, u: np.ndarray) -> SurfaceStress:
    eps, kap = corner_strains(ops, u)
    return SurfaceStress(surface_von_mises(ops, u, eps, kap))
