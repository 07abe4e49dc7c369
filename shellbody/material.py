"""Isotropic linear-elastic shell material and its section matrices (paper Eq. 78)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SHEAR_CORRECTION = 5.0 / 6.0


@dataclass(frozen=True)
class Material:
    E: float
    nu: float
    rho: float = 0.0
    name: str = "material"

    @property
    def G(self) -> float:
        return self.E / (2.0 * (1.0 + self.nu))

    def plane_stress(self) -> np.ndarray:
        """D0 of Eq. 78, acting on Voigt strains (eps_x, eps_y, gamma_xy)."""
        E, nu = self.E, self.nu
        return E / (1 - nu**2) * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])


@dataclass(frozen=True)
class Section:
    """A material at a thickness: D_m = t D0, D_b = t^3/12 D0, D_s = kappa t G I (Eq. 78)."""

    material: Material
    thickness: float

    @property
    def D_membrane(self) -> np.ndarray:
        return self.thickness * self.material.plane_stress()

    @property
    def D_bending(self) -> np.ndarray:
        return self.thickness**3 / 12.0 * self.material.plane_stress()

    @property
    def D_shear(self) -> np.ndarray:
        return SHEAR_CORRECTION * self.thickness * self.material.G * np.eye(2)

    @property
    def flexural_rigidity(self) -> float:
        m = self.material
        return m.E * self.thickness**3 / (12.0 * (1 - m.nu**2))
