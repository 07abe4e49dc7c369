"""The discrete operators of a scene body."""
import numpy as np
import scipy.sparse as sp

from ..assembly import ShellOperators
from ..scene.model import ShellBody, Support


def held_nodes(body: ShellBody, supports: list[Support] = ()) -> np.ndarray:
    """Nodes that keep all six DOFs: those of the interfaces and those whose rotations a support fixes."""
    held = [i.nodes for i in body.interfaces.values()]
    held += [s.nodes for s in supports if s.body == body.name and any(d >= 3 for d in s.dofs)]
    return np.unique(np.concatenate(held)).astype(int) if held else np.zeros(0, int)


def body_operators(body: ShellBody, supports: list[Support] = ()) -> ShellOperators:
    return ShellOperators.build(body.mesh, body.section, body.element, body.options, body.symmetry_planes,
                                held_nodes(body, supports), body.masses)


def free_tangent_basis(ops: ShellOperators, free: np.ndarray) -> sp.csr_matrix:
    """The columns of :meth:`NodalDirector.tangent_basis` (the DOFs the elements see, five at a
    director node) that touch only the DOFs ``free``: the unknowns of a solve with supports.
    They are orthonormal, so B^T is their least-squares fit."""
    basis = ops.director.tangent_basis()
    supported = np.ones(ops.n_dof, bool)
    supported[free] = False
    return basis[:, np.flatnonzero(abs(basis[supported]).sum(axis=0).A1 == 0)].tocsr()
