"""The settings that choose a shell element's variant, beside its name (docs/elements.md)."""
from __future__ import annotations

from dataclasses import dataclass

DEFAULT_DRILLING = 1e-2
STRAIN_TRANSFERS = ("rotation", "projection")


@dataclass(frozen=True)
class ElementOptions:
    """drilling: eps_d of the Hughes-Brezzi penalty at six-DOF nodes; shear_stabilization: alpha of
    Lyly-Stenberg (0: the published element); nodal_director: five DOFs at smooth nodes;
    strain_transfer: how ECSS carries a neighbour's strain into a facet's frame."""

    drilling: float = DEFAULT_DRILLING
    shear_stabilization: float = 0.0
    nodal_director: bool = True
    strain_transfer: str = "projection"

    def key(self) -> tuple:
        return (self.drilling, self.shear_stabilization, self.nodal_director, self.strain_transfer)
