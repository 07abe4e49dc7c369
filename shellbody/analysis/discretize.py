"""The discrete operators of a scene body."""
from ..assembly import ShellOperators
from ..scene.model import ShellBody


def body_operators(body: ShellBody) -> ShellOperators:
    return ShellOperators.build(body.mesh, body.section, body.element, drilling=body.drilling,
                                symmetry_planes=body.symmetry_planes,
                                shear_stabilization=body.shear_stabilization)
