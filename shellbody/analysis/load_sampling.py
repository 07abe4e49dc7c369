"""How a step samples a scene's time-varying loads, drives and controller targets.

An integrator sees each time function f(t) of a scene only at the points where it evaluates it.
Generalized-alpha evaluates it at the step points, and between them the motion follows the line
through them. A co-simulation macro step interpolates the applied loads through its multiplier
scheme's nodes (``fmu.step_loads``: linear through the step's ends, or quadratic through its ends
and middle). The loads as the step sees them are that piecewise polynomial g_h. Their error

    e(h) = rms(f - g_h) / rms(f - mean f)

over the run says whether the step can follow them at all. At e = 1 a sampled sine has vanished:
with one step per period of a sine, every sample is the same. The shell double pendulum's torque
M0 sin(8 pi t) at a 0.25 s step has e = 1.0, and the pendulum never moves. Its energy balance
cannot tell: no energy enters, and the balance divides round-off by round-off (it read 5.4% at
0.25 s and 446% at 0.125 s, where the samples are all zeros too). Against the error of the joint
angle at t = 1 s
(``shellbody run double_pendulum --end 1 --step h``, against h = 1 ms):

| steps per period | 1 | 2 | 2.5 | 4 | 5 | 12.5 | 25 |
|---|---:|---:|---:|---:|---:|---:|---:|
| e(h), linear | 1.00 | 1.00 | 0.50 | 0.21 | 0.139 | 0.023 | 0.0058 |
| e(h), quadratic | 1.00 | 0.051 | 0.084 | 0.022 | 0.011 | 0.0007 | 0.0001 |
| angle error | 100% | 100% | 61% | 23% | 14% | 2.2% | 0.58% |

So e tracks the response's error here. A load with a jump has e proportional to sqrt(h), and is
smeared by every step: at h = 0.01 of a 1 s run, a jump at 0.1 s has e = 0.19. A warning from
LOAD_SAMPLING_WARNING = 0.25 up leaves such loads alone at ordinary steps. Below it, the energy
balance warns of steps too coarse for the motion (``output.run_writer``: 33% at 4 steps a period).
Loads that signal FMUs send are not known before the run, and are not checked.
"""
from __future__ import annotations

import warnings
from typing import Callable

import numpy as np

from ..errors import SceneError, ShellbodyWarning
from ..scene.expressions import Expression
from ..scene.model import Scene

LOAD_SAMPLING_WARNING = 0.25   # e(h) from which a step is said not to follow a load
LOAD_SAMPLING_ADVICE = 0.1     # e(h) of the step the warning suggests
STEPS_SAMPLED = 65536          # steps on which e(h) is measured: all of them, or this many spread over the run
POINTS_PER_STEP = 16
MAX_HALVINGS = 20
SPREAD_POINTS = 65536          # times at which a function's rms variation is measured
LOST = 0.95                    # e(h) from which the samples no longer carry the load (a lost sine's is 1)

Signal = Callable[[np.ndarray], np.ndarray]


def time_signals(scene: Scene, drives: bool = True) -> list[tuple[str, Signal]]:
    """(name, f) of every time-varying load component, drive angle (with ``drives``) and controller
    target of the scene; f takes an array of times (the expressions are numpy's)."""
    signals: list[tuple[str, Expression]] = []
    for load in scene.frame_loads:
        signals += [(f"load '{load.name}' ({load.kind} on {load.body}.{load.frame}), {axis} component", v)
                    for axis, v in zip("xyz", load.value) if isinstance(v, Expression)]
    if drives:
        signals += [(f"the drive of joint '{j.name}'", j.angle) for j in scene.joints if j.angle is not None]
    signals += [(f"the target of controller '{c.name}'", c.target) for c in scene.controllers
                if isinstance(c.target, Expression)]
    return [(name, lambda t, e=expr: np.broadcast_to(e(t=t), np.shape(t))) for name, expr in signals]


def sampling_error(f: Signal, end: float, h: float, nodes: tuple[float, ...] = (0.0, 1.0)) -> float:
    """e(h) of the module docstring: f against its interpolant through ``nodes`` (fractions of each
    step) over [0, end], on every step or, in longer runs, STEPS_SAMPLED spread evenly over the run
    (which can miss a feature shorter than a few steps); 0 for a constant."""
    count = int(np.ceil(end / h - 1e-9))
    starts = h * np.unique(np.linspace(0, count - 1, min(count, STEPS_SAMPLED)).astype(int))
    nodes_ = np.asarray(nodes)
    s = (np.arange(POINTS_PER_STEP) + 0.5) / POINTS_PER_STEP
    basis = np.ones((s.size, nodes_.size))   # Lagrange polynomials through the nodes, at s
    for j, nj in enumerate(nodes_):
        for m, nm in enumerate(nodes_):
            if m != j:
                basis[:, j] *= (s - nm) / (nj - nm)
    length = np.minimum(h, end - starts)[:, None]   # the last step ends at the end
    at_nodes = f(starts[:, None] + length * nodes_)
    inside = f(starts[:, None] + length * s)
    error = np.sqrt(np.mean((inside - at_nodes @ basis.T) ** 2))
    whole = f(np.linspace(0.0, end, SPREAD_POINTS))
    spread = np.sqrt(np.mean((whole - whole.mean()) ** 2))
    return float(error / spread) if spread > 1e-12 * max(np.max(np.abs(whole)), 1e-300) else 0.0


def step_sampling_warning(scene: Scene, end: float, h: float, what: str,
                          nodes: tuple[float, ...] = (0.0, 1.0)) -> str | None:
    """The warning for the time function the ``what`` (a step, a macro step) h follows worst, where
    its e(h) reaches LOAD_SAMPLING_WARNING, with the step that brings it to LOAD_SAMPLING_ADVICE."""
    worst, name, f = 0.0, "", None
    for label, g in time_signals(scene):
        try:
            e = sampling_error(g, end, h, nodes)
        except SceneError:   # not finite somewhere between the steps: the run reports it where it meets it
            continue
        if e > worst:
            worst, name, f = e, label, g
    if worst < LOAD_SAMPLING_WARNING:
        return None
    advised = h
    for _ in range(MAX_HALVINGS):
        advised /= 2
        try:
            if sampling_error(f, end, advised, nodes) <= LOAD_SAMPLING_ADVICE:
                break
        except SceneError:
            break
    lost = " (its samples have lost it)" if worst >= LOST else ""
    return (f"the {what} {h:g} s cannot follow {name}: the interpolant through the {what}'s samples of it is "
            f"off by {worst:.0%} of its variation (both rms){lost}, and the results follow the samples; a {what} "
            f"of at most {advised:.4g} s follows it within {LOAD_SAMPLING_ADVICE:.0%}")


def warn_if_step_misses_loads(scene: Scene, end: float, h: float, what: str,
                              nodes: tuple[float, ...] = (0.0, 1.0)) -> None:
    message = step_sampling_warning(scene, end, h, what, nodes)
    if message:
        warnings.warn(f"{scene.name}: {message}", ShellbodyWarning, stacklevel=3)
