"""Build the FMI 2.0 Co-Simulation FMU of one flexible shell body of a scene (pythonfmu).

The FMU's resources hold the reduced body (``body.npz``) and the slave
(:mod:`fmu.slave`) under a module name unique to the body and its inputs, so
two different shell FMUs can live in one host process.  The host's Python
must have shellbody and its dependencies installed (docs/fmu.md).
"""
from __future__ import annotations

import hashlib
import re
import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..errors import SceneError
from ..reduction.interfaces import Interface
from ..reduction.modal_probes import body_modal_probes
from ..reduction.reduced_body import ReducedBody, reduce_shell
from ..scene.loader import load_scene
from ..scene.model import Scene
from .status_guard import add_status_guard

SLAVE = Path(__file__).with_name("slave.py")


def reduce_scene_body(scene: Scene, body: str, modes: int | None = None, basis: str | None = None) -> ReducedBody:
    if body not in scene.bodies:
        raise SceneError(f"{scene.path}: no flexible body named '{body}' (flexible bodies: {sorted(scene.bodies)})")
    b = scene.bodies[body]
    if not b.interfaces:
        raise SceneError(f"{scene.path}: body '{body}' has no interfaces; an FMU needs at least one")
    return reduce_shell(b.mesh, b.section, b.element.name, b.modes if modes is None else modes, basis or b.basis,
                        [Interface(i.name, i.nodes, i.point, i.kind) for i in b.interfaces.values()],
                        b.drilling, b.shear_stabilization)


def module_name(body: str, key: str) -> str:
    return f"shellbody_{re.sub(r'[^0-9a-zA-Z_]', '_', body)}_{key[:12]}"


def build_fmu(scene_path: str | Path, body: str, out: str | Path | None = None, modal_outputs: bool = False,
              energies: bool = False, modes: int | None = None, basis: str | None = None,
              slave: Path = SLAVE, guard: bool = True) -> Path:
    """Build ``<out>`` (default ``<body>.fmu`` in the working folder); returns its path.

    Besides the interface kinematics, the FMU exposes only what is asked for:
    the modal coordinates (``modal_outputs``), the kinetic, strain and gravity
    potential energies (``energies``), the strain energy when a scene probe
    asks for it, and one output ``probe.<name>`` per displacement or von Mises
    probe of the scene on this body.  ``slave`` replaces the slave script, e.g.
    by a subclass of ``ShellBodySlave`` that injects faults; ``guard=False``
    leaves out the C status guard (:mod:`.status_guard`).
    """
    slave = Path(slave)
    from pythonfmu.builder import FmuBuilder

    scene = load_scene(scene_path)
    red = reduce_scene_body(scene, body, modes, basis)
    probes = body_modal_probes(scene.probes, body, red)
    strain = energies or any(p.kind == "strain_energy" and p.body == body for p in scene.probes)
    probe_arrays = {}
    for i, mp in enumerate(probes):
        probe_arrays.update({f"probe{i}_name": mp.name, f"probe{i}_kind": mp.kind, f"probe{i}_reduce": mp.reduce,
                             f"probe{i}_unit": mp.unit, f"probe{i}_matrix": mp.matrix})
    h = hashlib.sha256(f"{red.key}|{modal_outputs}|{energies}|{strain}|{slave.read_bytes().hex()}".encode())
    for mp in probes:
        h.update(repr((mp.name, mp.kind, mp.reduce, mp.unit)).encode())
        h.update(np.ascontiguousarray(mp.matrix).tobytes())
    key = h.hexdigest()
    name = module_name(body, key)
    out = Path(out) if out else Path(f"{body}.fmu")
    if out.suffix != ".fmu":
        raise SceneError(f"the FMU file name must end in .fmu, got '{out}'")
    with tempfile.TemporaryDirectory(prefix="shellbody_fmu_") as tmp:
        tmp = Path(tmp)
        arrays = {f"inv_{k}": v for k, v in red.invariants.arrays().items()}
        for iname, f in red.interfaces.items():
            arrays[f"ifpos_{iname}"], arrays[f"ifmod_{iname}"] = f.position, f.modal
        np.savez(tmp / "body.npz", key=key, model_name=f"shell_{body}", origin=red.origin, omega2=red.omega2,
                 interfaces=np.array(list(red.interfaces)), modal_outputs=modal_outputs, energy_outputs=energies,
                 strain_output=strain, probes=len(probes), **probe_arrays, **arrays)
        script = tmp / f"{name}.py"
        shutil.copy2(slave, script)
        built = FmuBuilder.build_FMU(script, dest=out.resolve(), project_files=[tmp / "body.npz"],
                                     canGetAndSetFMUstate=True, canSerializeFMUstate=True)
    finish_fmu(Path(built), guard)
    return Path(built)


def finish_fmu(fmu: Path, guard: bool = True) -> None:
    """Rewrite the archive pythonfmu built: units on every Real, and the C status guard
    (:mod:`.status_guard`) in front of the binary unless ``guard`` is False."""
    import zipfile

    with zipfile.ZipFile(fmu) as z:
        entries = {i.filename: z.read(i.filename) for i in z.infolist()}
    entries["modelDescription.xml"] = add_units(entries["modelDescription.xml"])
    if guard:
        import xml.etree.ElementTree as ET

        model_id = ET.fromstring(entries["modelDescription.xml"]).find("CoSimulation").get("modelIdentifier")
        add_status_guard(entries, model_id)
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in entries.items():
            z.writestr(name, data)


def add_units(model_description: bytes) -> bytes:
    """Give every Real variable the unit its description ends with, e.g. '(N.m)'.

    pythonfmu writes no units, so the modelDescription.xml gets a
    UnitDefinitions section and unit attributes.
    """
    import xml.etree.ElementTree as ET

    root = ET.fromstring(model_description)
    units = set()
    for var in root.iter("ScalarVariable"):
        match = re.search(r"\(([^()]+)\)$", var.get("description", ""))
        real = var.find("Real")
        if match and real is not None:
            real.set("unit", match.group(1))
            units.add(match.group(1))
    definitions = ET.Element("UnitDefinitions")
    for u in sorted(units):
        ET.SubElement(definitions, "Unit", name=u)
    # UnitDefinitions comes before TypeDefinitions/LogCategories/DefaultExperiment/ModelVariables
    anchor = next(i for i, child in enumerate(root) if child.tag in
                  ("TypeDefinitions", "LogCategories", "DefaultExperiment", "ModelVariables"))
    root.insert(anchor, definitions)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
