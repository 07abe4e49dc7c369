"""Turn a multibody scene into a :class:`MultibodySystem` with its initial state."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..reduction.interfaces import Interface
from ..reduction.reduced_body import ReducedBody, reduce_shell
from ..scene.expressions import Expression
from ..scene.model import Scene
from .flexible_body import FloatingBody
from .joints import Joint
from .system import BodyState, FrameLoad, JointController, MultibodySystem


@dataclass
class BuiltSystem:
    system: MultibodySystem
    states: list[BodyState]
    reduced: dict[str, ReducedBody]
    reduction_seconds: float


def _axes(axis: np.ndarray) -> np.ndarray:
    """An orthonormal frame (columns x, y, z) with z along ``axis``."""
    z = axis / np.linalg.norm(axis)
    ref = np.eye(3)[np.argmin(np.abs(z))]
    x = ref - (ref @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _time_function(value) -> callable:
    if isinstance(value, Expression):
        return lambda t: float(value(t=t))
    return lambda t: float(value)


def _angle_function(expr: Expression, eps: float = 1e-6):
    """f(t) with f'(t) and f''(t) by central differences (the expression is smooth)."""
    f = lambda t: float(expr(t=t))
    return lambda t: (f(t), (f(t + eps) - f(t - eps)) / (2 * eps), (f(t + eps) - 2 * f(t) + f(t - eps)) / eps**2)


def build_system(scene: Scene, modes: int | None = None, basis: str | None = None) -> BuiltSystem:
    start = time.perf_counter()
    bodies, states, reduced = [], [], {}
    for b in scene.bodies.values():
        n = b.modes if modes is None else modes
        red = reduce_shell(b.mesh, b.section, b.element.name, n, basis or b.basis,
                           [Interface(i.name, i.nodes, i.point, i.kind) for i in b.interfaces.values()],
                           b.drilling, b.shear_stabilization)
        ratios = np.resize(np.asarray(b.damping or [0.0]), red.n_modes)
        a, c = b.rayleigh
        damping = 2 * ratios * np.sqrt(red.omega2) + a + c * red.omega2
        bodies.append(FloatingBody.from_reduced(b.name, red, damping))
        states.append(BodyState(red.origin.copy(), np.eye(3), np.zeros(red.n_modes), np.zeros(6 + red.n_modes)))
        reduced[b.name] = red
    reduction_seconds = time.perf_counter() - start
    for r in scene.rigid_bodies.values():
        bodies.append(FloatingBody.rigid(r.name, r.mass, r.inertia, {k: p - r.centre for k, p in r.frames.items()}))
        states.append(BodyState(r.centre.copy(), np.eye(3), np.zeros(0), np.zeros(6)))
    ground = {}
    joints = []
    positions = {(b.name, k): states[i].R + f.position for i, b in enumerate(bodies) for k, f in b.frames.items()}
    for j in scene.joints:
        frame_b = j.frame_b
        if j.body_b is None:
            frame_b = f"{j.name}@ground"
            ground[frame_b] = (positions[(j.body_a, j.frame_a)], np.eye(3))
        joints.append(Joint(j.name, j.kind, j.body_a, j.frame_a, j.body_b, frame_b,
                            angle=_angle_function(j.angle) if j.angle is not None else None, axes=_axes(j.axis)))
    loads = []
    for load in scene.frame_loads:
        fns = [_time_function(v) for v in load.value]
        vec = lambda t, fns=fns: np.array([f(t) for f in fns])
        zero = lambda t: np.zeros(3)
        loads.append(FrameLoad(load.body, load.frame, vec if load.kind == "force" else zero,
                               vec if load.kind == "torque" else zero))
    gravity = np.asarray(scene.simulation.gravity if scene.simulation else [0.0, 0.0, 0.0], float)
    controllers = [JointController(c.name, c.joint, c.body, c.frame, c.axis, c.kp, c.kd, _time_function(c.target))
                   for c in scene.controllers]
    system = MultibodySystem(bodies, joints, ground, loads, gravity, controllers)
    return BuiltSystem(system, states, reduced, reduction_seconds)

