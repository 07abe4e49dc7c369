"""Inertia invariants of a reduced flexible body (paper Sect. 2, Eq. 24-27, and Appendix A).

The nodal velocity of the shell, in the floating frame, is

    V = E V_b + B(x) Omega + Phi qdot,   x = x0 + Phi_t q,

with E the unit translations (6n x 3), B(x) = [-skew(x); I] the rigid
rotation field (the rotary part acts on the nodal rotations, i.e. the
through-thickness motion z S_b q of Eq. 8-12), and T = V^T M_FE V / 2 with
the consistent shell mass.  Its blocks are affine or quadratic in q:

    m        = E^T M E (/ 3)                 S(q)  = S0 + sum_k q_k S1_k
    Et       = E^T M Phi                     J(q)  = J0 + sum_k q_k J1_k + sum_kl q_k q_l J2_kl
    Ib(q)    = Ib0 + sum_k q_k Ib1_k         Mqq   = Phi^T M Phi

with B_k = [-skew(Phi_t,k); 0], S0 = E^T M B0, S1_k = E^T M B_k,
J0 = B0^T M B0, J1_k = B0^T M B_k + B_k^T M B0, J2_kl = B_k^T M B_l,
Ib0 = B0^T M Phi, Ib1_k = B_k^T M Phi.  They are computed once with sparse
products over the whole mesh; per step everything costs O(M^2).
``membrane`` and ``bending`` split J0 into the rho t and rho t^3/12 parts.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..rigid_motion import rigid_link, skew


@dataclass(frozen=True)
class InertiaInvariants:
    mass: float
    S0: np.ndarray     # (3, 3)
    S1: np.ndarray     # (M, 3, 3)
    Et: np.ndarray     # (3, M)
    J0: np.ndarray     # (3, 3)
    J1: np.ndarray     # (M, 3, 3)
    J2: np.ndarray     # (M, M, 3, 3)
    Ib0: np.ndarray    # (3, M)
    Ib1: np.ndarray    # (M, 3, M)
    Mqq: np.ndarray    # (M, M)
    J0_membrane: np.ndarray  # rho t part of J0
    J0_bending: np.ndarray   # rho t^3 / 12 part of J0

    @property
    def n_modes(self) -> int:
        return self.Mqq.shape[0]

    def S(self, q: np.ndarray) -> np.ndarray:
        return self.S0 + (q @ self.S1.reshape(len(q), 9)).reshape(3, 3)

    def J(self, q: np.ndarray) -> np.ndarray:
        m = len(q)
        return self.J0 + ((q @ self.J1.reshape(m, 9)) + q @ (q @ self.J2.reshape(m, m * 9)).reshape(m, 9)).reshape(3, 3)

    def Ib(self, q: np.ndarray) -> np.ndarray:
        m = len(q)
        return self.Ib0 + (q @ self.Ib1.reshape(m, 3 * m)).reshape(3, m)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


def _deformation_rotation_fields(phi: np.ndarray) -> np.ndarray:
    """(6n, 3M): B_k = [-skew(Phi_t,k); 0] for every mode k, side by side."""
    n = phi.shape[0] // 6
    m = phi.shape[1]
    ut = phi.reshape(n, 6, m)[:, :3, :].transpose(2, 0, 1)          # (M, n, 3)
    out = np.zeros((n, 6, m, 3))
    out[:, :3] = -np.moveaxis(skew(ut), 0, 2)                        # (n, 3, M, 3)
    return out.reshape(6 * n, 3 * m)


def inertia_invariants(M_trans: sp.spmatrix, M_rot: sp.spmatrix, nodes: np.ndarray, origin: np.ndarray,
                       phi: np.ndarray) -> InertiaInvariants:
    """Invariants from the translational (rho t) and rotary (rho t^3/12) parts of the shell mass."""
    M = (M_trans + M_rot).tocsr()
    n_modes = phi.shape[1]
    link = rigid_link(nodes, origin)                                 # (6n, 6): [E | B0]
    E, B0 = link[:, :3], link[:, 3:]
    Bs = _deformation_rotation_fields(phi)
    M_link, M_phi, M_Bs = M @ link, M @ phi, M @ Bs
    rigid = link.T @ M_link
    J2 = (Bs.T @ M_Bs).reshape(n_modes, 3, n_modes, 3).transpose(0, 2, 1, 3)
    B0_M_Bs = (B0.T @ M_Bs).reshape(3, n_modes, 3).transpose(1, 0, 2)   # (M, 3, 3): B0^T M B_k
    return InertiaInvariants(
        mass=float(np.trace(rigid[:3, :3]) / 3.0),
        S0=rigid[:3, 3:],
        S1=(E.T @ M_Bs).reshape(3, n_modes, 3).transpose(1, 0, 2),
        Et=E.T @ M_phi,
        J0=rigid[3:, 3:],
        J1=B0_M_Bs + B0_M_Bs.transpose(0, 2, 1),
        J2=J2,
        Ib0=B0.T @ M_phi,
        Ib1=(Bs.T @ M_phi).reshape(n_modes, 3, n_modes),
        Mqq=phi.T @ M_phi,
        J0_membrane=B0.T @ (M_trans @ B0),
        J0_bending=B0.T @ (M_rot @ B0),
    )
