"""The discrete operators of a scene body."""
import numpy as np

from ..assembly import ShellOperators
from ..scene.model import ShellBody, Support


def held_nodes(body: ShellBody, supports: list[Support] = ()) -> np.ndarray:
    """Nodes that keep all six DOFs: those of the interfaces and those whose rotations a support fixes."""
    held = [i.nodes for i in body.interfaces.values()]
    held += [s.nodes for s in supports if s.body == body.name and any(d >= 3 for d in s.dofs)]
    return np.unique(np.concatenate(held)).astype(int) if held else np.zeros(0, int)


def body_operators(body: ShellBody, supports: list[Support] = ()) -> ShellOperators:
    return ShellOperators.build(body.mesh, body.section, body.element, body.options, body.symmetry_planes,
                                held_nodes(body, supports))
