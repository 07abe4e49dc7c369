"""What a result was computed with: each shell body's element and variant settings, for the
summaries of ``static``, ``modes``, ``run`` and ``cosim`` (docs/elements.md: the published element
unless a setting says otherwise)."""
from __future__ import annotations

from dataclasses import asdict

from ..elements.base import element_constant
from ..scene.model import Scene, ShellBody


def _smoothed(body: ShellBody) -> bool:
    return body.element.smoothing is not element_constant


def _mesh(body: ShellBody, triangles: bool) -> dict:
    return {"triangles": body.mesh.n_elements} if triangles else {}


def element_settings(scene: Scene, triangles: bool = True) -> dict[str, dict]:
    """Per shell body: its element, ElementOptions fields and, with ``triangles`` (false where an
    [accuracy] table chooses the mesh after this scene), its triangle count; a ready FMU: its file."""
    return {name: ({"fmu": str(b.fmu)} if b.fmu is not None else
                   {"element": b.element.name, **_mesh(b, triangles), **asdict(b.options)})
            for name, b in scene.bodies.items()}


def element_lines(scene: Scene, triangles: bool = True) -> dict[str, str]:
    """Per shell body, a line with :func:`element_settings` in words."""
    return {name: f"body '{name}': a ready FMU, {b.fmu.name} (its own element settings)" if b.fmu is not None else
            f"body '{name}': {b.element.name}" + (f" on {b.mesh.n_elements} triangles" if triangles else "")
            + f"; {b.options.describe(_smoothed(b))}"
            for name, b in scene.bodies.items()}

