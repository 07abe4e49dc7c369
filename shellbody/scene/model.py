"""Plain objects a scene file turns into; analyses take these, never raw TOML."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..elements.base import Plane, ShellElement
from ..elements.options import ElementOptions
from ..errors import SceneError
from ..material import Material, Section
from ..mesh.trimesh import TriMesh, triangle_areas
from ..point_masses import PointMass
from .expressions import Expression

DOF_NAMES = ("ux", "uy", "uz", "rx", "ry", "rz")


@dataclass
class InterfaceSpec:
    """A node selection tied to a frame at ``point`` (global, t = 0): 'rigid' or 'average'."""

    name: str
    nodes: np.ndarray
    point: np.ndarray
    kind: str
    connector: str = ""   # the mesh file's rigid element it takes, if it takes one


@dataclass
class ShellBody:
    name: str
    mesh: TriMesh
    section: Section
    element: ShellElement
    options: ElementOptions
    selections: dict[str, np.ndarray]
    symmetry_planes: list[Plane] = field(default_factory=list)
    # used when the shell is a flexible body of a multibody scene
    modes: int = 5
    basis: str = "free"
    damping: list[float] = field(default_factory=list)   # modal damping ratios, one per mode or one for all
    rayleigh: tuple[float, float] = (0.0, 0.0)           # C = a M + b K, i.e. c_k = a + b omega_k^2
    interfaces: dict[str, InterfaceSpec] = field(default_factory=dict)
    fmu: Path | None = None      # a ready FMU that stands in for this body in co-simulation
    geometric_stiffening: bool = False   # the modes' geometric stiffness under spin and joint loads
    frame: str | None = None     # the rigid interface the floating frame is attached to (None: mean axes)
    stated: frozenset[str] = frozenset({"modes", "basis", "mesh"})   # of these, those the scene gives
    masses: list[PointMass] = field(default_factory=list)   # point masses the shell carries

    @property
    def mass(self) -> float:
        """The shell's mass and that of the point masses it carries."""
        areal = self.section.areal_mass(self.mesh.n_elements)
        return float(areal @ triangle_areas(self.mesh.nodes, self.mesh.triangles)) + sum(m.mass for m in self.masses)


@dataclass
class RigidBody:
    name: str
    mass: float
    inertia: np.ndarray        # (3, 3) about the centre of mass, global axes at t = 0
    centre: np.ndarray         # centre of mass at t = 0
    frames: dict[str, np.ndarray]   # frame points at t = 0


@dataclass
class JointSpec:
    name: str
    kind: str
    body_a: str
    frame_a: str
    body_b: str | None         # None: the ground
    frame_b: str | None
    axis: np.ndarray
    angle: Expression | None = None


@dataclass
class FrameLoad:
    """A force or torque (global components, numbers or expressions of t) on a body frame."""

    name: str
    body: str
    frame: str
    kind: str
    value: list


@dataclass
class ControllerSpec:
    """A PD controller on a joint angle, done monolithically (``shellbody run``)."""

    name: str
    joint: str
    body: str
    frame: str
    axis: np.ndarray
    kp: float
    kd: float
    target: float | Expression


@dataclass(frozen=True)
class SignalVariable:
    type: str          # Real, Integer, Enumeration, Boolean or String
    causality: str     # input, output, parameter, local, ...


@dataclass
class SignalFmu:
    """An FMU that exchanges signals only (a controller, say) in a co-simulation."""

    name: str
    path: Path
    parameters: dict[str, float]
    variables: dict[str, SignalVariable] = field(default_factory=dict)
    can_roll_back: bool = False
    variable_steps: bool = True


@dataclass
class Connection:
    """A signal connection for co-simulation: ``gain * source + offset`` to ``target``
    (sources and targets: :mod:`shellbody.scene.signals`).  ``round`` rounds for an
    Integer or Enumeration target; a Boolean target is true where the value exceeds
    ``threshold``."""

    source: str
    target: str
    gain: float = 1.0
    offset: float = 0.0
    round: bool = False
    threshold: float | None = None
    source_type: str = "Real"
    target_type: str = "Real"

    def convert(self, value: float) -> float | int | bool:
        x = self.gain * value + self.offset
        if self.target_type == "Boolean":
            return bool(x > self.threshold) if self.threshold is not None else bool(x)
        if self.target_type in ("Integer", "Enumeration"):
            return int(round(x))
        return x


@dataclass
class Simulation:
    """The [simulation] table; every scene has one, with these defaults where the file is silent.
    ``end`` and ``step`` (the macro step in co-simulation) have no default: a run needs them
    from the scene or the command line."""

    end: float | None = None
    step: float | None = None
    rho_inf: float = 0.9
    gravity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    snapshots: list[float] = field(default_factory=list)
    output_every: int = 1
    adaptive: bool = False
    integrator: str = "generalized-alpha"   # or "radau" (error-controlled, order 5; docs/dynamics.md)
    tolerance: float = 1e-6      # local error per step, in the units of the coordinates
    min_step: float = 1e-9
    signal_order: str = "gauss-seidel"   # co-simulation: order of the signal FMUs, or "jacobi"


MAX_STEPS = 1e9   # more steps than any run ends in (days at microseconds a step)


def check_step_count(end: float, step: float, what: str) -> None:
    """Refuse a ``what`` (a step, a macro step) that would take more than MAX_STEPS to reach
    ``end``: such a run never ends, and below about 1e-16 of t a step no longer advances t."""
    if end / step > MAX_STEPS:
        raise SceneError(f"the {what} {step:g} would take {end / step:.1e} steps to reach end = {end:g}, more than "
                         f"{MAX_STEPS:.0e}: no such run ends; take a larger {what}")


@dataclass
class Support:
    body: str
    where: str
    nodes: np.ndarray
    dofs: list[int]
    values: list[float]
    symmetry_plane: Plane | None = None


@dataclass
class Load:
    """kind: 'surface' (traction per area), 'pressure' (along the facet normal),
    'gravity' (acceleration, uses the density) or 'point' (force and moment at each node)."""

    body: str
    kind: str
    where: str
    value: list[float] | float | Expression | None = None
    moment: list[float] | None = None
    nodes: np.ndarray | None = None
    elements: np.ndarray | None = None


@dataclass
class Probe:
    """Static kinds: 'displacement' (a DOF or a direction), 'strain_energy', 'von_mises'.
    Dynamic kinds: 'joint_angle', 'joint_rate' (of ``joint``), 'frame_position' and
    'frame_deflection' (the elastic part) of ``frame``, a global ``component``, 'strain_energy' of a body, 'kinetic_energy', 'potential_energy',
    'constraint_residual'."""

    name: str
    body: str | None
    kind: str
    nodes: np.ndarray | None = None
    direction: np.ndarray | None = None
    rotation: bool = False
    reduce: str = "mean"
    surface: str = "top"
    joint: str | None = None
    frame: str | None = None
    component: int = 0


@dataclass(frozen=True)
class Accuracy:
    """The [accuracy] table: the probes whose error must stay within ``tolerance`` (absolute, in
    their units) or ``relative`` (of each probe's largest magnitude over the run)."""

    probes: list[str]
    tolerance: float | None = None
    relative: float | None = None

    def bound(self, peak: float) -> float:
        """The error allowed to a probe whose largest magnitude is ``peak``."""
        return self.tolerance if self.tolerance is not None else self.relative * peak


@dataclass
class Scene:
    path: Path
    name: str
    description: str
    units: str
    materials: dict[str, Material]
    bodies: dict[str, ShellBody]
    supports: list[Support]
    loads: list[Load]
    probes: list[Probe]
    rigid_bodies: dict[str, RigidBody] = field(default_factory=dict)
    joints: list[JointSpec] = field(default_factory=list)
    frame_loads: list[FrameLoad] = field(default_factory=list)
    simulation: Simulation = field(default_factory=Simulation)
    controllers: list[ControllerSpec] = field(default_factory=list)
    signal_fmus: dict[str, SignalFmu] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)
    accuracy: Accuracy | None = None

    @property
    def si_units(self) -> bool:
        """Whether the numbers are SI (``[scene] units``); else any consistent set, whose units no
        output names."""
        return self.units == "SI"
