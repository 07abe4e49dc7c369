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

    def stress(self, strain: np.ndarray) -> np.ndarray:
        """Plane stresses D0 eps of Voigt strains (..., 3)."""
        return strain @ self.plane_stress().T


@dataclass(frozen=True, eq=False)
class MaterialMap:
    """Several materials over a shell's elements: element e is of ``materials[of_element[e]]``.

    Its moduli are (E,) arrays and its plane stress (E, 3, 3), element by element, so the
    formulas that take a :class:`Material` broadcast over the elements."""

    materials: tuple[Material, ...]
    of_element: np.ndarray

    def _each(self, value: str) -> np.ndarray:
        """(E,) each element's material's ``value``."""
        return np.array([getattr(m, value) for m in self.materials])[self.of_element]

    E = property(lambda self: self._each("E"))
    nu = property(lambda self: self._each("nu"))
    rho = property(lambda self: self._each("rho"))
    G = property(lambda self: self._each("G"))

    @property
    def name(self) -> str:
        return " + ".join(m.name for m in self.materials)

    def plane_stress(self) -> np.ndarray:
        """(E, 3, 3) each element's D0 (Eq. 78)."""
        return np.array([m.plane_stress() for m in self.materials])[self.of_element]

    def stress(self, strain: np.ndarray) -> np.ndarray:
        """Plane stresses of Voigt strains (E, ..., 3), each element's by its own D0."""
        D0 = self.plane_stress()
        return np.einsum("e...b,eab->e...a", strain, D0)


@dataclass(frozen=True, eq=False)
class Section:
    """A material at a thickness, each one for the whole shell or one per element (E,):
    D_m = t D0, D_b = t^3/12 D0, D_s = kappa t G I (Eq. 78).  ``parts`` (E,) labels the parts over
    which a thickness given at element corners is continuous (None: the elements of one thickness);
    ``nonstructural`` is a mass per area that adds no stiffness (paint, insulation, fuel: Nastran's
    PSHELL NSM), one or one per element."""

    material: Material | MaterialMap
    thickness: float | np.ndarray
    parts: np.ndarray | None = None
    nonstructural: float | np.ndarray = 0.0

    @property
    def uniform(self) -> bool:
        """One thickness (the material may still differ by element)."""
        return np.ndim(self.thickness) == 0

    @property
    def materials(self) -> tuple[Material, ...]:
        m = self.material
        return m.materials if isinstance(m, MaterialMap) else (m,)

    def element_thickness(self, n_elements: int) -> np.ndarray:
        """(E,) each element's thickness."""
        return np.broadcast_to(np.asarray(self.thickness, float), (n_elements,))

    def element_plane_stress(self, n_elements: int) -> np.ndarray:
        """(E, 3, 3) each element's D0."""
        return np.broadcast_to(self.material.plane_stress(), (n_elements, 3, 3))

    def element_shear_modulus(self, n_elements: int) -> np.ndarray:
        """(E,) each element's kappa G."""
        return np.broadcast_to(np.asarray(self.shear_modulus, float), (n_elements,))

    def element_density(self, n_elements: int) -> np.ndarray:
        """(E,) each element's density rho."""
        return np.broadcast_to(np.asarray(self.material.rho, float), (n_elements,))

    def areal_mass(self, n_elements: int) -> np.ndarray:
        """(E,) each element's mass per area: rho t and its non-structural mass."""
        return self.element_density(n_elements) * self.element_thickness(n_elements) + self.nonstructural

    def regions(self, n_elements: int) -> np.ndarray | None:
        """(E,) labels of the parts of one thickness (or of a continuous one, ``parts``) and one
        E and nu; None for a uniform section.  Smoothing does not cross from one part to another,
        where strains jump."""
        labels = self.parts
        if labels is None and not self.uniform:
            labels = np.unique(self.element_thickness(n_elements), return_inverse=True)[1]
        if isinstance(self.material, MaterialMap):   # where E or nu changes, so do the strains
            m = self.material
            keys = np.stack([m.E, m.nu] + ([] if labels is None else [labels]), axis=1)
            labels = np.unique(keys, axis=0, return_inverse=True)[1].ravel()
        return labels

    @property
    def max_thickness(self) -> float:
        return float(np.max(self.thickness))

    @property
    def shear_modulus(self) -> float | np.ndarray:
        """kappa G: D_s = t kappa G I; one, or one per element."""
        return SHEAR_CORRECTION * self.material.G

    @property
    def D_membrane(self) -> np.ndarray:
        """Of a uniform section: (a, a), or (E, a, a) one per element of several materials, as all
        the D_ below."""
        return self.thickness * self.material.plane_stress()

    @property
    def D_bending(self) -> np.ndarray:
        return self.thickness**3 / 12.0 * self.material.plane_stress()

    @property
    def D_shear(self) -> np.ndarray:
        return np.multiply.outer(self.shear_modulus * self.thickness, np.eye(2))

    @property
    def flexural_rigidity(self) -> float | np.ndarray:
        """E t^3 / (12 (1 - nu^2)): one, or one per element."""
        m = self.material
        return m.E * np.asarray(self.thickness) ** 3 / (12.0 * (1 - m.nu**2))
