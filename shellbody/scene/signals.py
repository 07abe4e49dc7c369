"""Signal FMUs (``[[fmus]]``) and ``[[connections]]`` of a co-simulation scene, checked when the
scene is read: every FMU is an FMI 2.0 Co-Simulation FMU with a binary for this platform, and
every connection joins a source to a target of a type it may feed (docs/scene-format.md).

Sources: ``time``; ``joint.<name>.<angle|rate|Fx|Fy|Fz|Mx|My|Mz>`` (the reaction on body a,
global axes); ``frame.<body>.<frame>.<x|y|z|vx|vy|vz|wx|wy|wz|ax|ay|az|alphax|alphay|alphaz>``;
``<flexible body>.<output>`` (an output of its FMU: ``probe.<name>``, energies, interface
kinematics); ``<fmu>.<output>``.  Targets: ``<fmu>.<input>``,
``load.<body>.<frame>.<Fx|Fy|Fz|Mx|My|Mz>`` (added to that frame's load),
``joint.<driven joint>.angle`` (its set-point, rad).
"""
from __future__ import annotations

import zipfile
from pathlib import Path

from fmpy import platform, read_model_description, sharedLibraryExtension

from ..errors import SceneError
from .model import Connection, Scene, SignalFmu, SignalVariable
from .table import Table

LOAD_COMPONENTS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
JOINT_QUANTITIES = ("angle", "rate") + LOAD_COMPONENTS
FRAME_QUANTITIES = ("x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz", "ax", "ay", "az", "alphax", "alphay", "alphaz")
INTEGRAL = ("Integer", "Enumeration", "Boolean")


def read_cosimulation_fmu(path: Path, name: str):
    """The model description of an FMI 2.0 Co-Simulation FMU with a binary for this platform;
    a one-line SceneError otherwise."""
    import xml.etree.ElementTree as ET

    try:   # the version first: fmpy's schema check would only say the file is not valid FMI 2.0
        with zipfile.ZipFile(path) as z:
            version = ET.fromstring(z.read("modelDescription.xml")).get("fmiVersion")
            entries = set(z.namelist())
        if version != "2.0":
            raise SceneError(f"FMU '{name}' ({path}) is FMI {version}; only FMI 2.0 Co-Simulation is supported")
        md = read_model_description(str(path))
    except SceneError:
        raise
    except Exception as exc:   # zipfile, XML and fmpy's validation raise several kinds
        raise SceneError(f"FMU '{name}' ({path}) cannot be read: {str(exc).splitlines()[0]}") from None
    if md.coSimulation is None:
        raise SceneError(f"FMU '{name}' ({path}) is Model Exchange only; co-simulation needs an FMI 2.0 "
                         "Co-Simulation FMU")
    binary = f"binaries/{platform}/{md.coSimulation.modelIdentifier}{sharedLibraryExtension}"
    if binary not in entries:
        raise SceneError(f"FMU '{name}' ({path}) has no binary for this platform ({binary})")
    return md


def signal_fmu(t: Table, base: Path) -> SignalFmu:
    name = t.get("name", str)
    file = base / t.get("file", str)
    if not file.is_file():
        raise t.error("file", f"names a missing file '{file}'")
    params = t.get("parameters", dict, {})
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in params.values()):
        raise t.error("parameters", "must map parameter names to numbers")
    t.finish()
    md = read_cosimulation_fmu(file, name)
    variables = {v.name: SignalVariable(v.type, v.causality) for v in md.modelVariables}
    for key in params:
        if key not in variables or variables[key].causality != "parameter":
            raise t.error("parameters", f"names '{key}', which is no parameter of FMU '{name}' "
                                        f"(parameters: {sorted(k for k, v in variables.items() if v.causality == 'parameter')})")
    return SignalFmu(name, file, {k: float(v) for k, v in params.items()}, variables,
                     bool(md.coSimulation.canGetAndSetFMUstate),
                     bool(md.coSimulation.canHandleVariableCommunicationStepSize))


def _fmu_variable_type(t: Table, key: str, ref: str, scene: Scene, causality: str, others: str) -> str:
    """The type of ``<fmu>.<variable>``, which must be an ``causality`` of a signal FMU."""
    head, _, var_name = ref.partition(".")
    fmu = scene.signal_fmus.get(head)
    if fmu is None or not var_name:
        raise t.error(key, f"must be {others} an FMU of [[fmus]] {sorted(scene.signal_fmus)}, followed by a "
                           f"variable; got {ref!r}")
    var = fmu.variables.get(var_name)
    if var is None or var.causality != causality:
        names = sorted(k for k, v in fmu.variables.items() if v.causality == causality)
        raise t.error(key, f"names '{ref}', which is no {causality} of FMU '{fmu.name}' ({causality}s: {names})")
    return var.type


def _source_type(t: Table, source: str, scene: Scene, frames: dict[str, set], joints: list[str]) -> str:
    parts = source.split(".")
    if source == "time":
        return "Real"
    if parts[0] == "joint":
        if len(parts) != 3 or parts[1] not in joints or parts[2] not in JOINT_QUANTITIES:
            raise t.error("from", f"must be 'joint.<name>.<{'|'.join(JOINT_QUANTITIES)}>' with a joint of {joints}, "
                                  f"got {source!r}")
        return "Real"
    if parts[0] == "frame":
        if len(parts) != 4 or parts[1] not in frames or parts[2] not in frames[parts[1]] or \
                parts[3] not in FRAME_QUANTITIES:
            raise t.error("from", f"must be 'frame.<body>.<frame>.<{'|'.join(FRAME_QUANTITIES)}>', got {source!r}")
        return "Real"
    if parts[0] in scene.bodies and len(parts) >= 2:
        return "Real"   # an output of the body's FMU, checked against the FMU when the run starts
    return _fmu_variable_type(t, "from", source, scene, "output",
                              f"'time', 'joint.', 'frame.', a flexible body {sorted(scene.bodies)} or")


def _target_type(t: Table, target: str, scene: Scene, frames: dict[str, set]) -> str:
    parts = target.split(".")
    if parts[0] == "load":
        if len(parts) != 4 or parts[1] not in frames or parts[2] not in frames[parts[1]] or \
                parts[3] not in LOAD_COMPONENTS:
            raise t.error("to", f"must be 'load.<body>.<frame>.<{'|'.join(LOAD_COMPONENTS)}>', got {target!r}")
        return "Real"
    if parts[0] == "joint":
        driven = [j.name for j in scene.joints if j.kind == "driven"]
        if len(parts) != 3 or parts[1] not in driven or parts[2] != "angle":
            raise t.error("to", f"must be 'joint.<name>.angle' with a driven joint of {driven}, got {target!r}")
        return "Real"
    return _fmu_variable_type(t, "to", target, scene, "input", "'load.', 'joint.' or")


def connection(t: Table, scene: Scene, frames: dict[str, set], joints: list[str]) -> Connection:
    """One [[connections]] entry, with the conversion rules of docs/scene-format.md enforced."""
    source, target = t.get("from", str), t.get("to", str)
    c = Connection(source, target, gain=t.get("gain", float, 1.0), offset=t.get("offset", float, 0.0),
                   round=t.get("round", bool, False), threshold=t.get("threshold", float, None),
                   source_type=_source_type(t, source, scene, frames, joints),
                   target_type=_target_type(t, target, scene, frames))
    t.finish()
    integral_map = c.source_type in INTEGRAL and float(c.gain).is_integer() and float(c.offset).is_integer()
    if c.target_type in ("Integer", "Enumeration") and not (integral_map or c.round):
        raise t.error("to", f"is {c.target_type} and '{source}' gives {'non-integral values' if c.source_type in INTEGRAL else c.source_type}: "
                            "add 'round = true' to round to the nearest integer")
    if c.target_type == "Boolean" and c.threshold is None and not (c.source_type == "Boolean" and c.gain == 1
                                                                    and c.offset == 0):
        raise t.error("to", f"is Boolean and '{source}' is {c.source_type}: add 'threshold = X' "
                            "(true where gain * value + offset > X)")
    if c.round and c.target_type not in ("Integer", "Enumeration"):
        raise t.error("round", f"applies to Integer and Enumeration targets only; '{target}' is {c.target_type}")
    if c.threshold is not None and c.target_type != "Boolean":
        raise t.error("threshold", f"applies to Boolean targets only; '{target}' is {c.target_type}")
    return c
