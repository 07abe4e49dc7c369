"""Turn a multibody scene into the objects of :mod:`shellbody.dynamics`: reduced bodies, joints,
loads and the :class:`MultibodySystem` with its initial state.

The dynamics layer knows nothing of scenes; the monolithic run and the
co-simulation both build their joints and loads here.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..dynamics.flexible_body import FloatingBody
from ..dynamics.joints import Joint
from ..dynamics.system import BodyState, FrameLoad, JointController, MultibodySystem
from ..errors import SceneError, SolveError
from ..reduction.interfaces import Interface
from ..reduction.reduced_body import ReducedBody, reduce_shell
from ..scene.expressions import Expression
from ..scene.model import RigidBody, Scene, ShellBody


@dataclass
class BuiltSystem:
    system: MultibodySystem
    states: list[BodyState]
    reduced: dict[str, ReducedBody]
    reduction_seconds: float


def joint_axes(axis: np.ndarray) -> np.ndarray:
    """An orthonormal frame (columns x, y, z) with z along ``axis``."""
    z = axis / np.linalg.norm(axis)
    ref = np.eye(3)[np.argmin(np.abs(z))]
    x = ref - (ref @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def time_function(value) -> Callable[[float], float]:
    if isinstance(value, Expression):
        return lambda t: float(value(t=t))
    return lambda t: float(value)


def angle_function(expr: Expression, eps: float = 1e-6):
    """f(t) with f'(t) and f''(t) by central differences (the expression is smooth)."""
    f = lambda t: float(expr(t=t))
    return lambda t: (f(t), (f(t + eps) - f(t - eps)) / (2 * eps), (f(t + eps) - 2 * f(t) + f(t - eps)) / eps**2)


def reduce_body(b: ShellBody, modes: int | None = None, basis: str | None = None) -> ReducedBody:
    """The reduced (modal) body of one shell body of a scene; ``modes`` and ``basis`` override the scene's."""
    try:
        return reduce_shell(b.mesh, b.section, b.element.name, b.modes if modes is None else modes, basis or b.basis,
                            [Interface(i.name, i.nodes, i.point, i.kind) for i in b.interfaces.values()],
                            b.options, geometric=b.geometric_stiffening, frame=b.frame, masses=b.masses)
    except SolveError as exc:   # the reduction's own messages do not know the body
        raise SolveError(f"body '{b.name}': {exc}") from None


def reduce_scene_body(scene: Scene, body: str, modes: int | None = None, basis: str | None = None) -> ReducedBody:
    """:func:`reduce_body` of the scene's flexible body ``body``, which must have interfaces."""
    if body not in scene.bodies:
        raise SceneError(f"{scene.path}: no flexible body named '{body}' (flexible bodies: {sorted(scene.bodies)})")
    if not scene.bodies[body].interfaces:
        raise SceneError(f"{scene.path}: body '{body}' has no interfaces; an FMU needs at least one")
    return reduce_body(scene.bodies[body], modes, basis)


def rigid_body(r: RigidBody) -> FloatingBody:
    return FloatingBody.rigid(r.name, r.mass, r.inertia, {k: p - r.centre for k, p in r.frames.items()})


def scene_joints(scene: Scene, positions: dict[tuple[str, str], np.ndarray], set_points: dict | None = None
                 ) -> tuple[list[Joint], dict[str, tuple[np.ndarray, np.ndarray]]]:
    """The scene's joints, and the ground frames ``<joint>@ground`` (position, orientation) of
    those tied to the ground, placed at body a's frame (``positions``: frame points at t = 0).
    ``set_points`` gives the angle functions of driven joints whose angle a signal sets."""
    set_points = set_points or {}
    joints, ground = [], {}
    for j in scene.joints:
        frame_b = j.frame_b
        if j.body_b is None:
            frame_b = f"{j.name}@ground"
            ground[frame_b] = (np.array(positions[(j.body_a, j.frame_a)], float), np.eye(3))
        joints.append(Joint(j.name, j.kind, j.body_a, j.frame_a, j.body_b, frame_b,
                            angle=angle_function(j.angle) if j.angle is not None else set_points.get(j.name),
                            axes=joint_axes(j.axis)))
    return joints, ground


def _remembering_last(fns: list[Callable[[float], float]]) -> Callable[[float], np.ndarray]:
    """t -> [f(t) for f in fns], its last value kept: a step asks for the loads at its end time in the
    iteration, the power and the interface loads (an expression is a few microseconds a call)."""
    last: list = [None, None]

    def vector(t: float) -> np.ndarray:
        if t != last[0]:
            last[0], last[1] = t, np.array([f(t) for f in fns])
        return last[1].copy()
    return vector


def scene_frame_loads(scene: Scene) -> list[FrameLoad]:
    """The scene's forces and torques on body frames, as functions of t."""
    loads = []
    zero = lambda t: np.zeros(3)
    for load in scene.frame_loads:
        vec = _remembering_last([time_function(v) for v in load.value])
        loads.append(FrameLoad(load.body, load.frame, vec if load.kind == "force" else zero,
                               vec if load.kind == "torque" else zero))
    return loads


def build_system(scene: Scene, modes: int | None = None, basis: str | None = None) -> BuiltSystem:
    """The monolithic system of a scene; a scene with signal FMUs or connections is refused (only a
    co-simulation runs those)."""
    if scene.signal_fmus or scene.connections:
        raise SceneError(f"{scene.path}: [[fmus]] and [[connections]] are run by `shellbody cosim` only; "
                         "`shellbody run` would leave them out")
    start = time.perf_counter()
    bodies, states, reduced = [], [], {}
    for b in scene.bodies.values():
        red = reduce_body(b, modes, basis)
        ratios = np.resize(np.asarray(b.damping or [0.0]), red.n_modes)
        a, c = b.rayleigh
        damping = 2 * ratios * np.sqrt(red.omega2) + a + c * red.omega2
        bodies.append(FloatingBody.from_reduced(b.name, red, damping))
        states.append(BodyState(red.origin.copy(), np.eye(3), np.zeros(red.n_modes), np.zeros(6 + red.n_modes)))
        reduced[b.name] = red
    reduction_seconds = time.perf_counter() - start
    for r in scene.rigid_bodies.values():
        bodies.append(rigid_body(r))
        states.append(BodyState(r.centre.copy(), np.eye(3), np.zeros(0), np.zeros(6)))
    positions = {(b.name, k): states[i].R + f.position for i, b in enumerate(bodies) for k, f in b.frames.items()}
    joints, ground = scene_joints(scene, positions)
    controllers = [JointController(c.name, c.joint, c.body, c.frame, c.axis, c.kp, c.kd, time_function(c.target))
                   for c in scene.controllers]
    system = MultibodySystem(bodies, joints, ground, scene_frame_loads(scene), np.asarray(scene.simulation.gravity,
                                                                                         float), controllers)
    return BuiltSystem(system, states, reduced, reduction_seconds)
