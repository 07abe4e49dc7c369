"""DSG3 (Bletzinger, Bischoff & Ramm 2000): CST membrane, linear bending, discrete shear gap."""
import numpy as np

from .base import ShellElement, element_constant
from .geometry import ElementGeometry
from .operators import dsg3_shear_local


def dsg3_shear(geom: ElementGeometry) -> tuple[np.ndarray, np.ndarray]:
    return dsg3_shear_local(geom), geom.area[:, None].copy()


DSG3 = ShellElement(
    name="dsg3",
    description="DSG3: constant membrane and bending strains, discrete-shear-gap transverse shear",
    smoothing=element_constant,
    shear=dsg3_shear,
)
