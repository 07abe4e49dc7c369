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


@dataclass(frozen=True, eq=False)
class Section:
    """A material at a thickness, one for the whole shell or one per element (E,):
    D_m = t D0, D_b = t^3/12 D0, D_s = kappa t G I (Eq. 78).  ``parts`` (E,) labels the parts over
    which a thickness given at element corners is continuous (None: the elements of one thickness)."""

    material: Material
    thickness: float | np.ndarray
    parts: np.ndarray | None = None

    @property
    def uniform(self) -> bool:
        return np.ndim(self.thickness) == 0

    def element_thickness(self, n_elements: int) -> np.ndarray:
        """(E,) each element's thickness."""
        return np.broadcast_to(np.asarray(self.thickness, float), (n_elements,))

    def regions(self, n_elements: int) -> np.ndarray | None:
        """(E,) labels of the parts of one thickness, or of a continuous one (``parts``); None for a
        uniform section.  Smoothing does not cross from one part to another, where strains jump."""
        if self.parts is not None:
            return self.parts
        return None if self.uniform else np.unique(self.element_thickness(n_elements), return_inverse=True)[1]

    @property
    def max_thickness(self) -> float:
        return float(np.max(self.thickness))

    @property
    def shear_modulus(self) -> float:
        """kappa G: D_s = t kappa G I."""
        return SHEAR_CORRECTION * self.material.G

    @property
    def D_membrane(self) -> np.ndarray:
        """Of a uniform section, as all the D_ below."""
        return self.thickness * self.material.plane_stress()

    @property
    def D_bending(self) -> np.ndarray:
        return self.thickness**3 / 12.0 * self.material.plane_stress()

    @property
    def D_shear(self) -> np.ndarray:
        return self.shear_modulus * self.thickness * np.eye(2)

    @property
    def flexural_rigidity(self) -> float | np.ndarray:
        """E t^3 / (12 (1 - nu^2)): one, or one per element."""
        m = self.material
        return m.E * np.asarray(self.thickness) ** 3 / (12.0 * (1 - m.nu**2))
