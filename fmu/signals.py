"""The signal side of a co-simulation: the signal FMUs, stepped by the master, and the values the
scene's connections carry between them, the bodies and the frame loads.

Timing: once per macro step, before the bodies move, each signal FMU reads its
inputs and is stepped over [t, t + H].  Gauss-Seidel (the default): in scene
order, each FMU reads its inputs just before its step, from the bodies at t and
from the signal FMUs stepped before it.  Jacobi (``signal_order = "jacobi"``):
every FMU reads its inputs first, all from the state at t.  A load fed by a
signal takes the source's value after that exchange (the FMU outputs at t + H,
the body quantities at t) and holds it over the step.  A driven joint's
set-point ramps over the step from its value at t to the value delivered, which
it reaches at t + H (:class:`SetPoint`).  The inputs are also set once when the
run starts, so the first step's outputs follow from real inputs.
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

from ..errors import SceneError
from ..scene.model import Scene
from ..scene.signals import LOAD_COMPONENTS
from .fmus import FmuInstance

class Bodies(Protocol):
    """What the signals read of the bodies (a :class:`.coupling.Coupling` is one)."""

    t: float
    fmus: dict

    def joint_angle_and_rate(self, name: str) -> tuple[float, float]: ...

    def joint_reaction(self, name: str) -> np.ndarray: ...

    def frame_quantity(self, body: str, frame: str, what: str) -> float: ...


class SetPoint:
    """A driven joint's angle fed by a signal, f(t) = v0 + rate (t - t0): linear over each macro step
    (first-order hold), so the angle is continuous; f'' is zero within a step."""

    def __init__(self):
        self.state = (0.0, 0.0, 0.0)   # t0, v0, rate

    def __call__(self, t: float) -> tuple[float, float, float]:
        t0, v0, rate = self.state
        return v0 + rate * (t - t0), rate, 0.0

    def hold(self, t: float, value: float) -> None:
        self.state = (t, value, 0.0)

    def ramp(self, t: float, H: float, value: float) -> None:
        """From its value at t to ``value`` at t + H."""
        now = self(t)[0]
        self.state = (t, now, (value - now) / H)


class SignalExchange:
    def __init__(self, scene: Scene, coupling: Bodies):
        self.scene, self.coupling, self.order = scene, coupling, scene.simulation.signal_order
        self.fmus: dict[str, FmuInstance] = {}
        try:
            for name, spec in scene.signal_fmus.items():
                self.fmus[name] = FmuInstance(name, spec.path, spec.parameters)
        except BaseException:
            self.close()
            raise
        self.incoming = {name: [c for c in scene.connections if c.target.partition(".")[0] == name]
                         for name in self.fmus}
        self.load_connections = [c for c in scene.connections if c.target.startswith("load.")]
        self.set_point_connections = [c for c in scene.connections if c.target.startswith("joint.")]
        self.set_points = {c.target.split(".")[1]: SetPoint() for c in self.set_point_connections}
        self.loads: dict[tuple[str, str], np.ndarray] = {}   # (body, frame) -> force and torque, held over the step

    def require(self, rollback: bool, variable_steps: bool, why: str) -> None:
        """Refuse, before the run starts, signal FMUs that cannot do what the run will ask of them."""
        for name, f in self.fmus.items():
            if rollback and not f.can_roll_back:
                raise SceneError(f"{self.scene.path}: FMU '{name}' cannot get and set its state "
                                 f"(canGetAndSetFMUstate is false), which {why} needs")
            if variable_steps and not f.variable_steps:
                raise SceneError(f"{self.scene.path}: FMU '{name}' cannot handle a variable communication step "
                                 f"(canHandleVariableCommunicationStepSize is false), which {why} needs")

    def start(self) -> None:
        for name, f in self.fmus.items():
            for c in self.incoming[name]:
                f.set(c.target.partition(".")[2], c.convert(self.source(c.source)))
        self._update_loads()
        for c in self.set_point_connections:
            joint = c.target.split(".")[1]
            value, angle = c.convert(self.source(c.source)), self.coupling.joint_angle_and_rate(joint)[0]
            if abs(value - angle) > 1e-6:
                raise SceneError(f"{self.scene.path}: the set-point of driven joint '{joint}' from '{c.source}' is "
                                 f"{value:.6g} rad at t = 0, but the joint starts at {angle:.6g} rad")
            self.set_points[joint].hold(0.0, value)

    def source(self, source: str) -> float:
        head, _, rest = source.partition(".")
        co = self.coupling
        if source == "time":
            return co.t
        if head == "joint":
            name, _, what = rest.rpartition(".")
            if what in ("angle", "rate"):
                return co.joint_angle_and_rate(name)[what == "rate"]
            return float(co.joint_reaction(name)[LOAD_COMPONENTS.index(what)])
        if head == "frame":
            body, frame, what = rest.split(".")
            return co.frame_quantity(body, frame, what)
        if head in co.fmus:
            return co.fmus[head].output(rest)
        return self.fmus[head].get(rest)

    def exchange(self, H: float) -> None:
        """Step the signal FMUs over [t, t + H]; their outputs then load the bodies over it."""
        t = self.coupling.t
        if self.order == "jacobi":
            values = {name: [(c.target.partition(".")[2], c.convert(self.source(c.source))) for c in cs]
                      for name, cs in self.incoming.items()}
            for name, f in self.fmus.items():
                for var, value in values[name]:
                    f.set(var, value)
                f.step(t, H)
        else:
            for name, f in self.fmus.items():
                for c in self.incoming[name]:
                    f.set(c.target.partition(".")[2], c.convert(self.source(c.source)))
                f.step(t, H)
        self._update_loads()
        for c in self.set_point_connections:
            self.set_points[c.target.split(".")[1]].ramp(t, H, c.convert(self.source(c.source)))

    def _update_loads(self) -> None:
        self.loads = {}
        for c in self.load_connections:
            body, frame, comp = c.target.split(".")[1:]
            vec = self.loads.setdefault((body, frame), np.zeros(6))
            vec[LOAD_COMPONENTS.index(comp)] += c.convert(self.source(c.source))

    def columns(self) -> list[str]:
        return [f"signal.{c.target}" for c in self.scene.connections]

    def values(self) -> dict[str, float]:
        """The value every connection delivers to its target now (after gain, offset and conversion)."""
        return {f"signal.{c.target}": float(c.convert(self.source(c.source))) for c in self.scene.connections}

    def output_values(self) -> np.ndarray:
        """The signal FMUs' connected outputs, for the adaptive error estimate."""
        return np.array([self.source(c.source) for c in self.scene.connections
                         if c.source.partition(".")[0] in self.fmus])

    def calls(self) -> int:
        return sum(f.calls for f in self.fmus.values())

    def save(self) -> dict:
        return {"loads": {k: v.copy() for k, v in self.loads.items()},
                "set_points": {k: p.state for k, p in self.set_points.items()},
                "fmu": {n: f.save() for n, f in self.fmus.items()}}

    def restore(self, snap: dict) -> None:
        self.loads = {k: v.copy() for k, v in snap["loads"].items()}
        for k, state in snap["set_points"].items():
            self.set_points[k].state = state
        for n, state in snap["fmu"].items():
            self.fmus[n].restore(state)

    def release(self, snap: dict) -> None:
        for n, state in snap["fmu"].items():
            self.fmus[n].free(state)

    def close(self) -> None:
        for f in self.fmus.values():
            f.close()
