"""A shell body's interfaces: the scene's node selections tied to a point, or the mesh file's rigid
elements (``connector``: a Nastran RBE2 or RBE3, an Abaqus coupling) as they tie its nodes."""
from __future__ import annotations

import warnings

import numpy as np

from ..errors import ShellbodyWarning
from ..mesh.trimesh import TriMesh
from ..point_masses import PointMass
from .model import InterfaceSpec
from .selections import check_lever, select_nodes
from .table import Table, one_of

KINDS = ("rigid", "average")


def body_interfaces(t: Table | None, mesh: TriMesh, selections: dict[str, np.ndarray]) -> dict[str, InterfaceSpec]:
    """``[bodies.NAME.interfaces.IFACE]``: ``point``, ``kind`` and a node selection, or a
    ``connector`` of the mesh file, whose nodes, point and kind it takes unless ``point`` or
    ``kind`` says otherwise."""
    interfaces = {}
    if t is None:
        return interfaces
    for name in t.keys():
        it = t.table(name)
        if "connector" in it:
            interfaces[name] = _from_connector(it, name, mesh)
            continue
        point = np.asarray(it.vector("point"))
        kind = it.get("kind", str, "rigid", one_of(*KINDS))
        interfaces[name] = InterfaceSpec(name, select_nodes(mesh, it, selections), point, kind)
        check_lever(it, interfaces[name].nodes, point, mesh, "interface's")
    t.finish()
    return interfaces


def _from_connector(it: Table, name: str, mesh: TriMesh) -> InterfaceSpec:
    tie_name = it.get("connector", str)
    tie = mesh.connectors.get(tie_name)
    if tie is None:
        raise it.error("connector", f"names no rigid element of mesh '{mesh.name}' (it has {sorted(mesh.connectors)})")
    if tie.unusable:
        raise it.error("connector", f"names {tie_name} ({tie.where}), which {tie.unusable}")
    point = np.asarray(it.vector("point")) if "point" in it else tie.point
    kind = it.get("kind", str, tie.kind, one_of(*KINDS))
    it.finish()
    if tie.otherwise and kind == "average":
        warnings.warn(f"{it.source}: '{it.path}' takes {tie_name} ({tie.where}), which has {tie.otherwise}: "
                      "shellbody's average interface weighs the translations of its nodes equally",
                      ShellbodyWarning, stacklevel=4)
    check_lever(it, tie.nodes, point, mesh, "interface's")
    return InterfaceSpec(name, tie.nodes, point, kind, tie_name)


def warn_of_unused_connectors(t: Table, mesh: TriMesh, interfaces: dict[str, InterfaceSpec],
                              masses: list[PointMass]) -> None:
    """Warn of the mesh file's rigid elements that no interface and no point mass of the body takes:
    what they tie is left out."""
    carriers = {found.connector for found in mesh.point_masses if found.name in {m.name for m in masses}}
    taken = {spec.connector for spec in interfaces.values()} | carriers
    left = sorted(name for name in mesh.connectors if name not in taken)
    if left:
        warnings.warn(f"{t.source}: mesh '{mesh.name}' ties nodes by {', '.join(left[:5])}"
                      f"{', ...' * (len(left) > 5)}, which no interface of '{t.path}' takes: what they tie is left "
                      "out (connector = \"NAME\" in an interface takes one)", ShellbodyWarning, stacklevel=3)

