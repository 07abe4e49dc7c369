"""MITC3 (Lee & Bathe 2004): CST membrane, linear bending, shear tied at edge centres."""
from .base import ShellElement, element_constant, mitc3_shear

MITC3 = ShellElement(
    name="mitc3",
    description="MITC3: constant membrane and bending strains, MITC-tied transverse shear",
    smoothing=element_constant,
    shear=mitc3_shear,
)
