"""Read a TOML scene file into a :class:`Scene` (format: docs/scene-format.md)."""
from __future__ import annotations

import inspect
import tomllib
import warnings
from importlib import resources
from pathlib import Path

import numpy as np

from ..elements.options import DEFAULT_DRILLING, STRAIN_TRANSFERS, ElementOptions
from ..elements import get_element
from ..errors import MeshError, SceneError, ShellbodyWarning
from ..material import Material, Section
from ..mesh import generators
from ..mesh.io import read_mesh
from ..mesh.trimesh import TriMesh, triangle_areas
from ..mesh.validate import validate_mesh
from .expressions import number_or_expression
from .expressions import Expression
from .interfaces import body_interfaces, warn_of_unused_connectors
from .masses import body_masses, inertia_matrix
from .model import (DOF_NAMES, Accuracy, ControllerSpec, FrameLoad, JointSpec, Load, Probe,
                    RigidBody, Scene, ShellBody, Simulation, Support)
from .sections import (FROM_MESH, material_by_region, material_from_sections, nonstructural_mass,
                       thickness_by_region, thickness_from_sections, warn_of_other_file_materials)
from .selections import select_nodes
from .signals import connection, signal_fmu
from .table import Table, non_negative, one_of, positive


REDUCTIONS = ("mean", "max", "min", "maxabs")


def shipped_scenes() -> dict[str, str]:
    """The scenes shipped as package data: name -> its one-line description."""
    out = {}
    for f in sorted(resources.files("shellbody.models").iterdir(), key=lambda f: f.name):
        if f.name.endswith(".toml"):
            head = tomllib.loads(f.read_text()).get("scene", {})
            out[f.name[:-5]] = head.get("description", "").strip().splitlines()[0] if head.get("description") else ""
    return out


def shipped_scene(name: str) -> Path:
    """Path of a scene shipped as package data, such as ``scordelis_lo``."""
    path = resources.files("shellbody.models").joinpath(f"{name}.toml")
    if not path.is_file():
        raise SceneError(f"no shipped scene named '{name}' and no such file (shipped scenes: "
                         f"{', '.join(shipped_scenes())}; `shellbody scenes` lists them)")
    return Path(str(path))


ACCURACY_PROBE_KINDS = ("joint_angle", "joint_rate", "frame_position", "frame_deflection", "displacement",
                        "von_mises", "strain_energy", "kinetic_energy", "potential_energy")
MESH_SCALE = "mesh scale"   # override keys no generator argument can have
DENSITY_SCALE = "density scale"


def load_scene(path: str | Path, element: str | None = None, mesh_density: int | None = None,
               mesh_options: dict | None = None, mesh_scale: float | None = None,
               density_scale: dict[str, float] | None = None) -> Scene:
    """Parse and check a scene.

    ``element``, ``mesh_density`` (the generator's N) and ``mesh_options``
    (other generator arguments, such as ``distortion`` and ``seed``) override
    those of every body with a generated mesh; ``mesh_scale`` multiplies the
    generator's N and M (the number of triangles by its square);
    ``density_scale`` ({"N": s, "M": s}) multiplies the generator's own N and M
    where a generated mesh leaves N out, each on its own, and nothing the scene
    states (a stated M is kept).
    """
    overrides = dict(mesh_options or {})
    if mesh_density is not None:
        overrides["N"] = mesh_density
    if mesh_scale is not None:
        overrides[MESH_SCALE] = mesh_scale
    if density_scale is not None:
        overrides[DENSITY_SCALE] = density_scale
    path = Path(path)
    source = str(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SceneError(f"scene file '{path}' does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{source}: not valid TOML: {exc}") from None
    root = Table(data, "", source)
    head = root.table("scene", None) or Table({}, "scene", source)
    name = head.get("name", str, path.stem)
    description = head.get("description", str, "")
    units = head.get("units", str, "SI", one_of("SI", "consistent"))
    head.finish()

    materials = {}
    mats = root.table("materials", None)
    mats = Table({}, "materials", source) if mats is None else mats   # none where the meshes give them
    for mname in mats.keys():
        m = mats.table(mname)
        nu = m.get("nu", float, check=lambda v: None if -1 < v < 0.5 else f"must be in (-1, 0.5), got {v}")
        materials[mname] = Material(E=m.get("E", float, check=positive), nu=nu,
                                    rho=m.get("rho", float, 0.0, non_negative), name=mname)
        m.finish()
    mats.finish()

    bodies, rigid = {}, {}
    tb = root.table("bodies")
    for bname in tb.keys():
        t = tb.table(bname)
        if t.get("kind", str, "shell", one_of("shell", "rigid")) == "rigid":
            rigid[bname] = _rigid_body(t, bname, materials)
        else:
            bodies[bname] = _body(t, bname, materials, path.parent, element, overrides)
    tb.finish()
    if not bodies and not rigid:
        raise SceneError(f"{source}: [bodies] defines no body")
    frames = {**{b: set(v.interfaces) for b, v in bodies.items()}, **{b: set(v.frames) for b, v in rigid.items()}}

    supports = [_support(t, bodies) for t in root.tables("supports")]
    loads, frame_loads = [], []
    for t in root.tables("loads"):
        if t.get("type", str, "") in ("force", "torque"):
            frame_loads.append(_frame_load(t, frames))
        else:
            loads.append(_load(t, bodies))
    joints = [_joint(t, i, frames) for i, t in enumerate(root.tables("joints"))]
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        raise SceneError(f"{source}: two joints share the name '{next(n for n in names if names.count(n) > 1)}'")
    probes = []
    tp = root.table("probes", None)
    if tp is not None:
        probes = [_probe(tp.table(pname), pname, bodies, frames, names) for pname in tp.keys()]
        tp.finish()
    simulation = _simulation(root.table("simulation", None))
    controllers = [_controller(t, frames, names) for t in root.tables("controllers")]
    signal_fmus = {f.name: f for f in (signal_fmu(t, path.parent) for t in root.tables("fmus"))}
    scene = Scene(path, name, description, units, materials, bodies, supports, loads, probes,
                  rigid_bodies=rigid, joints=joints, frame_loads=frame_loads, simulation=simulation,
                  controllers=controllers, signal_fmus=signal_fmus)
    scene.connections = [connection(t, scene, frames, names) for t in root.tables("connections")]
    scene.accuracy = _accuracy(root.table("accuracy", None), probes)
    _check_set_points(scene)
    _check_assembly(scene)
    root.finish()
    for s in supports:
        if s.symmetry_plane is not None:
            bodies[s.body].symmetry_planes.append(s.symmetry_plane)
    return scene


def _mesh(t: Table, base: Path, overrides: dict) -> TriMesh:
    overrides = dict(overrides)
    scale = overrides.pop(MESH_SCALE, None)
    density = overrides.pop(DENSITY_SCALE, None)
    if "file" in t:
        if scale is not None:
            raise t.error("file", "is a mesh file: a mesh scale applies to generated meshes only")
        file = base / t.get("file", str)
        instance = t.get("instance", str, None)
        t.finish()
        return read_mesh(file, instance)
    gen_name = t.get("generator", str, check=one_of(*generators.GENERATORS))
    kwargs = {k: t.get(k, (int, float, str, bool)) for k in t.keys() if k != "generator"}
    if scale is not None:   # the scene's N and M, or the generator's own N (M follows it by default)
        kwargs.setdefault("N", inspect.signature(generators.GENERATORS[gen_name]).parameters["N"].default)
        for k in ("N", "M"):
            if isinstance(kwargs.get(k), int):
                kwargs[k] = max(1, round(kwargs[k] * scale))
    if density is not None and "N" not in kwargs:
        kwargs.update(left_out_densities(gen_name, kwargs, density))
    kwargs.update(overrides)
    t.finish()
    try:
        return generators.GENERATORS[gen_name](**kwargs)
    except TypeError as exc:
        raise SceneError(f"{t.source}: [{t.path}] bad arguments for generator '{gen_name}': {exc}") from None


def left_out_densities(generator: str, stated: dict, density: dict[str, float]) -> dict[str, int]:
    """The N, and M where the generator has one and ``stated`` (the mesh table's arguments) leaves it
    out, of a generated mesh that leaves N out, each the generator's own times its factor in
    ``density`` ({"N": s, "M": s}; M is then pinned: it no longer follows N)."""
    params = inspect.signature(generators.GENERATORS[generator]).parameters
    n0 = params["N"].default
    out = {"N": max(1, round(n0 * density.get("N", 1.0)))}
    if "M" in params and "M" not in stated:
        out["M"] = max(1, round((params["M"].default or n0) * density.get("M", 1.0)))
    return out


def _has_m(mesh_t: Table) -> bool:
    """Whether the generator of a mesh table has a second density M."""
    gen = generators.GENERATORS.get(mesh_t.data.get("generator"))
    return gen is not None and "M" in inspect.signature(gen).parameters


def _body(t: Table, name: str, materials, base: Path, element: str | None, overrides: dict) -> ShellBody:
    material_table = t.table("material") if isinstance(t.data.get("material"), dict) else None
    mat = None if material_table is not None else t.get("material", str)
    if material_table is None and mat != FROM_MESH and mat not in materials:
        raise t.error("material", f"names an undefined material '{mat}' (defined: {sorted(materials)}), or "
                                  f"\"{FROM_MESH}\" takes the mesh file's")
    given = t.data.get("thickness")
    thickness = None if isinstance(given, dict) or given == FROM_MESH else t.get("thickness", float, check=positive)
    el_name = t.get("element", str, "ecss-mitc3")
    if element is not None:
        el = get_element(element)  # a command-line override: its error names no scene key
    else:
        try:
            el = get_element(el_name)
        except SceneError as exc:
            raise t.error("element", str(exc)) from None
    options = ElementOptions(
        drilling=t.get("drilling", float, DEFAULT_DRILLING, positive),
        shear_stabilization=t.get("shear_stabilization", float, 0.0, non_negative),
        nodal_director=t.get("nodal_director", bool, True),
        strain_transfer=t.get("strain_transfer", str, "projection", one_of(*STRAIN_TRANSFERS)))
    junctions = t.get("allow_junctions", bool, False)
    mesh_t = t.table("mesh")
    try:
        mesh = _mesh(mesh_t, base, overrides)
        validate_mesh(mesh, allow_junctions=junctions)
    except MeshError as exc:
        raise SceneError(f"{t.source}: [{mesh_t.path}] {exc}") from None
    selections: dict[str, np.ndarray] = {}
    sets = t.table("sets", None)
    if sets is not None:
        for sname in sets.keys():
            selections[sname] = select_nodes(mesh, sets.table(sname), selections)
        sets.finish()
    parts = None   # where the mesh gives corner thicknesses, the parts over which they are continuous
    if given == FROM_MESH:
        t.get("thickness", str)
        thickness, parts = thickness_from_sections(t, mesh)
    elif thickness is None:
        thickness = thickness_by_region(t.table("thickness"), mesh, selections)
    nonstructural = nonstructural_mass(t, mesh, selections)
    span = np.sqrt(triangle_areas(mesh.nodes, mesh.triangles).sum())
    thickest = float(np.max(thickness))
    if thickest > 0.5 * span:
        warnings.warn(f"{t.source}: '{t.key_path('thickness')}' = {thickest:g} is {thickest / span:.2g} times the "
                      f"square root of the mid-surface area ({span:.3g}): no shell model holds for so thick a body",
                      ShellbodyWarning, stacklevel=2)
    modes = t.get("modes", int, 5, lambda v: None if v >= 0 else f"must be >= 0, got {v}")
    max_modes = mesh.n_nodes - 7
    if "modes" in t and modes > max_modes:
        raise t.error("modes", f"asks for {modes} modes but the mesh has only {mesh.n_nodes} nodes "
                               f"({6 * mesh.n_nodes} DOFs; {modes} modes need at least {modes + 7} nodes)")
    basis = t.get("basis", str, "free", one_of("free", "craig-bampton"))
    damping = t.get("damping", (float, list), 0.0)
    damping = t.numbers("damping") if isinstance(damping, list) else [damping]
    if any(d < 0 for d in damping) or len(damping) not in (1, max(modes, 1)):
        raise t.error("damping", f"must be one ratio >= 0 or one per mode ({modes}), got {damping}")
    fmu = t.get("fmu", str, None)
    if fmu is not None and not (base / fmu).is_file():
        raise t.error("fmu", f"names a missing file '{base / fmu}'")
    stiffening = t.get("geometric_stiffening", bool, False)
    rayleigh = t.vector("rayleigh", 2, [0.0, 0.0])
    if min(rayleigh) < 0:
        raise t.error("rayleigh", f"must be two coefficients [a, b] >= 0 of C = a M + b K, got {rayleigh}")
    interfaces = body_interfaces(t.table("interfaces", None), mesh, selections)
    masses = body_masses(t, mesh, selections)
    warn_of_unused_connectors(t, mesh, interfaces, masses)
    frame = t.get("frame", str, "mean")
    if frame != "mean" and (frame not in interfaces or interfaces[frame].kind != "rigid"):
        raise t.error("frame", f"must be 'mean' (mean axes) or a rigid interface of the body "
                               f"{sorted(k for k, i in interfaces.items() if i.kind == 'rigid')}, got '{frame}'")
    t.finish()
    # a generated mesh without N leaves its density to an [accuracy] table, and without M (where its
    # generator has one) its density along the second direction; a file's is stated
    stated = frozenset([k for k in ("modes", "basis") if k in t] + ["mesh"] * ("N" in mesh_t or "file" in mesh_t)
                       + ["mesh.M"] * ("M" in mesh_t or "file" in mesh_t or not _has_m(mesh_t)))
    if material_table is not None:
        material = material_by_region(material_table, mesh, selections, materials)
    else:
        material = material_from_sections(t, mesh) if mat == FROM_MESH else materials[mat]
    warn_of_other_file_materials(t, mesh, material)
    return ShellBody(name, mesh, Section(material, thickness, parts, nonstructural), el, options, selections,
                     modes=modes, basis=basis, damping=damping, rayleigh=tuple(rayleigh), interfaces=interfaces,
                     fmu=(base / fmu) if fmu is not None else None, geometric_stiffening=stiffening,
                     frame=None if frame == "mean" else frame, stated=stated, masses=masses)


def _rigid_body(t: Table, name: str, materials) -> RigidBody:
    """A rigid body given by mass and inertia, or by a box of a material (axes along x, y, z)."""
    if "box" in t:
        b = t.table("box")
        mat = b.get("material", str)
        if mat not in materials:
            raise b.error("material", f"names an undefined material '{mat}' (defined: {sorted(materials)})")
        size = np.asarray(b.vector("size"))
        if (size <= 0).any():
            raise b.error("size", f"must be three lengths > 0, got {size.tolist()}")
        centre = np.asarray(b.vector("centre"))
        b.finish()
        mass = materials[mat].rho * float(np.prod(size))
        if mass <= 0:
            raise b.error("material", f"material '{mat}' needs a density rho > 0 for a rigid box")
        sq = size**2
        inertia = mass / 12.0 * np.diag([sq[1] + sq[2], sq[0] + sq[2], sq[0] + sq[1]])
    else:
        mass = t.get("mass", float, check=positive)
        inertia = inertia_matrix(t, definite=True)
        centre = np.asarray(t.vector("centre"))
    frames = {"centre": centre}
    tf = t.table("frames", None)
    if tf is not None:
        for fname in tf.keys():
            frames[fname] = np.asarray(tf.vector(fname))
        tf.finish()
    t.finish()
    return RigidBody(name, mass, inertia, centre, frames)


def _frame_ref(t: Table, key: str, frames: dict[str, set], ground_ok: bool):
    ref = t.get(key, str)
    if ground_ok and ref == "ground":
        return None, None
    body, _, frame = ref.partition(".")
    if body not in frames:
        raise t.error(key, f"names an undefined body '{body}' (bodies: {sorted(frames)})")
    if frame not in frames[body]:
        raise t.error(key, f"names a missing frame '{frame}' of body '{body}' (frames: {sorted(frames[body])})")
    return body, frame


def _joint(t: Table, index: int, frames) -> JointSpec:
    name = t.get("name", str, f"joint{index}")
    kind = t.get("type", str, check=one_of("revolute", "spherical", "fixed", "prismatic", "driven"))
    body_a, frame_a = _frame_ref(t, "a", frames, ground_ok=False)
    body_b, frame_b = _frame_ref(t, "b", frames, ground_ok=True)
    axis = np.asarray(t.vector("axis", default=[0.0, 0.0, 1.0]))
    if np.linalg.norm(axis) == 0:
        raise t.error("axis", "must not be the zero vector")
    angle = None
    if kind == "driven" and "angle" in t:   # without it, a connection to joint.<name>.angle sets the angle
        angle = Expression(t.get("angle", str), ("t",), f"{t.source}: '{t.key_path('angle')}'")
    t.finish()
    return JointSpec(name, kind, body_a, frame_a, body_b, frame_b, axis / np.linalg.norm(axis), angle)


def _check_set_points(scene: Scene) -> None:
    """Every driven joint has its angle from the scene (``angle``) or from one connection, not both."""
    fed = {}
    for c in scene.connections:
        if c.target.startswith("joint."):
            fed.setdefault(c.target.split(".")[1], []).append(c.source)
    for j in scene.joints:
        sources = fed.get(j.name, [])
        if j.kind == "driven" and j.angle is None and not sources:
            raise SceneError(f"{scene.path}: driven joint '{j.name}' needs 'angle' (a function of t) or a "
                             f"[[connections]] entry to 'joint.{j.name}.angle'")
        if j.angle is not None and sources:
            raise SceneError(f"{scene.path}: driven joint '{j.name}' has both 'angle' and a connection from "
                             f"'{sources[0]}'; give one")
        if len(sources) > 1:
            raise SceneError(f"{scene.path}: the set-point of driven joint '{j.name}' is fed twice ({sources})")


ASSEMBLY_GAP = 1e-6   # of the larger body's size: room for the rounding of a scene's coordinates


def _check_assembly(scene: Scene) -> None:
    """Every joint between two bodies is assembled at t = 0: its frames coincide (a prismatic
    joint's may be apart along its axis).  The joints assume it (dynamics/joints.py); an open one
    made the first Newton iteration diverge ('joint ... is open by 5.8e+196')."""
    def point_and_size(body: str, frame: str) -> tuple[np.ndarray, float]:
        if body in scene.rigid_bodies:
            r = scene.rigid_bodies[body]
            return r.frames[frame], float(np.ptp(np.array([r.centre, *r.frames.values()]), axis=0).max())
        b = scene.bodies[body]
        return b.interfaces[frame].point, float(np.ptp(b.mesh.nodes, axis=0).max())

    for j in scene.joints:
        if j.body_b is None:   # the ground frame is placed where frame a is
            continue
        (pa, sa), (pb, sb) = point_and_size(j.body_a, j.frame_a), point_and_size(j.body_b, j.frame_b)
        gap = pb - pa
        if j.kind == "prismatic":
            gap = gap - (gap @ j.axis) * j.axis
        if np.linalg.norm(gap) > ASSEMBLY_GAP * max(sa, sb, np.finfo(float).tiny):
            raise SceneError(f"{scene.path}: joint '{j.name}' is not assembled at t = 0: frame "
                             f"'{j.body_a}.{j.frame_a}' at {pa.tolist()} and '{j.body_b}.{j.frame_b}' at {pb.tolist()} "
                             f"are {np.linalg.norm(gap):.3g} apart{' across the axis' if j.kind == 'prismatic' else ''}; "
                             "put both frames at the joint")


def _controller(t: Table, frames, joints) -> ControllerSpec:
    name = t.get("name", str, t.path)
    t.get("type", str, "pd", one_of("pd"))
    joint = t.get("joint", str, check=lambda v: None if v in joints else f"names no joint (joints: {joints})")
    body, frame = _frame_ref(t, "frame", frames, ground_ok=False)
    axis = np.asarray(t.vector("axis", default=[0.0, 0.0, 1.0]))
    spec = ControllerSpec(name, joint, body, frame, axis / np.linalg.norm(axis),
                          t.get("kp", float, check=non_negative), t.get("kd", float, 0.0, non_negative),
                          number_or_expression(t.get("target", (float, str), 0.0), ("t",),
                                               f"{t.source}: '{t.key_path('target')}'"))
    t.finish()
    return spec


def _frame_load(t: Table, frames) -> FrameLoad:
    kind = t.get("type", str)
    body, frame = _frame_ref(t, "frame", frames, ground_ok=False)
    raw = t.get("value", list)
    if len(raw) != 3:
        raise t.error("value", f"must list 3 components (numbers or expressions of t), got {raw!r}")
    value = [number_or_expression(v, ("t",), f"{t.source}: '{t.key_path('value')}[{i}]'") for i, v in enumerate(raw)]
    t.finish()
    return FrameLoad(t.path, body, frame, kind, value)


def _simulation(t: Table | None) -> Simulation:
    if t is None:
        return Simulation()
    d = Simulation()
    end = t.get("end", float, None, positive)
    step = t.get("step", float, None, lambda v: None if 0 < v and (end is None or v <= end)
                 else f"must be in (0, end = {end}], got {v}")
    sim = Simulation(end=end, step=step,
                     rho_inf=t.get("rho_inf", float, d.rho_inf,
                                   lambda v: None if 0 <= v <= 1 else f"must be in [0, 1], got {v}"),
                     gravity=t.vector("gravity", default=d.gravity),
                     snapshots=sorted(t.numbers("snapshots", d.snapshots)),
                     output_every=t.get("output_every", int, d.output_every,
                                        lambda v: None if v >= 1 else f"must be >= 1, got {v}"),
                     adaptive=t.get("adaptive", bool, d.adaptive),
                     integrator=t.get("integrator", str, d.integrator, one_of("generalized-alpha", "radau")),
                     tolerance=t.get("tolerance", float, d.tolerance, positive),
                     min_step=t.get("min_step", float, d.min_step, positive),
                     signal_order=t.get("signal_order", str, d.signal_order, one_of("gauss-seidel", "jacobi")))
    outside = [v for v in sim.snapshots if not 0 <= v <= (end if end is not None else np.inf)]
    if outside:
        raise t.error("snapshots", f"must lie in [0, end = {end}], got {outside[0]}")
    if sim.integrator == "radau" and sim.adaptive:
        raise t.error("adaptive", "applies to the generalized-alpha integrator; radau always controls its error "
                                  "by tolerance")
    t.finish()
    return sim


def _accuracy(t: Table | None, probes: list[Probe]) -> Accuracy | None:
    """[accuracy]: probes (dynamic ones of the scene) and one of tolerance or relative."""
    if t is None:
        return None
    dynamic = [p.name for p in probes if p.kind in ACCURACY_PROBE_KINDS]
    names = t.get("probes", list)
    unknown = [n for n in names if n not in dynamic]
    if not names or unknown:
        raise t.error("probes", f"must name probes of the scene of types {list(ACCURACY_PROBE_KINDS)} "
                                f"({dynamic}), got {names}")
    tolerance = t.get("tolerance", float, None, positive)
    relative = t.get("relative", float, None, positive)
    if (tolerance is None) == (relative is None):
        raise t.error("tolerance", "give exactly one of tolerance (absolute, in the probes' units) or relative")
    t.finish()
    return Accuracy([str(n) for n in names], tolerance, relative)


def _pick_body(t: Table, bodies: dict) -> ShellBody:
    if "body" in t:
        b = t.get("body", str)
        if b not in bodies:
            raise t.error("body", f"names an undefined body '{b}' (defined: {sorted(bodies)})")
        return bodies[b]
    t.get("body", str, None)
    if len(bodies) != 1:
        raise t.error("body", "is required when the scene has more than one body")
    return next(iter(bodies.values()))


def _nodes(t: Table, body: ShellBody, required: bool = True) -> np.ndarray | None:
    """Nodes named by 'set' (a selection or mesh set) or nearest to the point 'at'."""
    if "at" in t:
        point = np.asarray(t.vector("at"))
        return np.array([int(np.argmin(np.linalg.norm(body.mesh.nodes - point, axis=1)))])
    if "set" not in t:
        if required:
            raise SceneError(f"{t.source}: [{t.path}] needs 'set' (a selection) or 'at' (a point)")
        return None
    sname = t.get("set", str)
    if sname in body.selections:
        return body.selections[sname]
    if sname in body.mesh.node_sets:
        return body.mesh.node_sets[sname]
    raise t.error("set", f"names no selection of body '{body.name}' "
                         f"(defined: {sorted(body.selections) + sorted(body.mesh.node_sets)})")


def _support(t: Table, bodies) -> Support:
    body = _pick_body(t, bodies)
    nodes = _nodes(t, body)
    plane = None
    if "symmetry" in t:
        n = np.asarray(t.vector("symmetry"))
        if np.linalg.norm(n) == 0:
            raise t.error("symmetry", "must not be the zero vector")
        n = n / np.linalg.norm(n)
        axis = int(np.argmax(np.abs(n)))
        if not np.isclose(abs(n[axis]), 1.0):
            raise t.error("symmetry", "must be a coordinate axis direction such as [1, 0, 0]")
        # Symmetry about a plane of normal e_a: u_a = 0 and the two rotations about in-plane axes vanish.
        dofs = [axis] + [3 + b for b in range(3) if b != axis]
        plane = (body.mesh.nodes[nodes].mean(axis=0), n)
        values = [0.0] * 3
    else:
        fix = t.get("fix", (list, str))
        if fix == "all":
            fix = list(DOF_NAMES)
        if isinstance(fix, str) or not fix or any(f not in DOF_NAMES for f in fix):
            raise t.error("fix", f"must be 'all' or a list of DOF names from {list(DOF_NAMES)}, got {fix!r}")
        dofs = [DOF_NAMES.index(f) for f in fix]
        values = t.numbers("value", [0.0] * len(dofs))
        if len(values) != len(dofs):
            raise t.error("value", f"must list one value per fixed DOF ({len(dofs)}), got {values!r}")
    t.finish()
    return Support(body.name, t.path, nodes, dofs, values, plane)


def _load(t: Table, bodies) -> Load:
    body = _pick_body(t, bodies)
    kind = t.get("type", str, check=one_of("surface", "pressure", "gravity", "point"))
    where = f"{t.source}: '{t.key_path('value')}'"
    if kind == "point":
        nodes = _nodes(t, body)
        load = Load(body.name, kind, t.path, value=t.vector("force", default=[0.0] * 3),
                    moment=t.vector("moment", default=[0.0] * 3), nodes=nodes)
    elif kind == "gravity":
        for m in body.section.materials:
            if m.rho <= 0:
                raise t.error("type", f"'gravity' needs a density rho > 0 in material '{m.name}'")
        load = Load(body.name, kind, t.path, value=t.vector("value"))
    elif kind == "surface":
        load = Load(body.name, kind, t.path, value=t.vector("value"))
    else:
        load = Load(body.name, kind, t.path,
                    value=number_or_expression(t.get("value", (float, str)), ("x", "y", "z"), where))
    if kind != "point":
        eset = t.get("elements", str, None)
        if eset is not None:
            if eset not in body.mesh.element_sets:
                raise t.error("elements", f"names no element set of body '{body.name}' "
                                          f"(defined: {sorted(body.mesh.element_sets)})")
            load.elements = body.mesh.element_sets[eset]
    t.finish()
    return load


DYNAMIC_PROBES = ("joint_angle", "joint_rate", "frame_position", "frame_deflection", "kinetic_energy",
                  "potential_energy", "constraint_residual")


def _probe(t: Table, name: str, bodies, frames, joints) -> Probe:
    kind = t.get("type", str, check=one_of("displacement", "strain_energy", "von_mises", *DYNAMIC_PROBES))
    if kind in ("joint_angle", "joint_rate"):
        joint = t.get("joint", str, check=lambda v: None if v in joints else f"names no joint (joints: {joints})")
        t.finish()
        return Probe(name, None, kind, joint=joint)
    if kind in ("frame_position", "frame_deflection"):
        body, frame = _frame_ref(t, "frame", frames, ground_ok=False)
        comp = "xyz".index(t.get("component", str, check=one_of("x", "y", "z")))
        t.finish()
        return Probe(name, body, kind, frame=frame, component=comp)
    if kind in ("kinetic_energy", "potential_energy", "constraint_residual"):
        t.finish()
        return Probe(name, None, kind)
    body = _pick_body(t, bodies)
    probe = Probe(name, body.name, kind)
    if kind == "displacement":
        probe.nodes = _nodes(t, body)
        if "component" in t:
            comp = t.get("component", str, check=one_of(*DOF_NAMES))
            idx = DOF_NAMES.index(comp)
            probe.direction, probe.rotation = np.eye(3)[idx % 3], idx >= 3
        else:
            d = np.asarray(t.vector("direction"))
            probe.direction = d / np.linalg.norm(d)
        probe.reduce = t.get("reduce", str, "mean", one_of(*REDUCTIONS))
    elif kind == "von_mises":
        probe.nodes = _nodes(t, body, required=False)
        probe.surface = t.get("surface", str, "top", one_of("top", "middle", "bottom"))
        probe.reduce = t.get("reduce", str, "max", one_of(*REDUCTIONS))
    t.finish()
    return probe
