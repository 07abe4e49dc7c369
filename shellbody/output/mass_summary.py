"""A shell body's mass as its model holds it, the weight check of an imported model: the shell's
own (rho t), its non-structural mass, its point masses, their total and centre of mass."""
from __future__ import annotations

import numpy as np

from ..mesh.trimesh import triangle_areas
from ..scene.model import ShellBody


def mass_summary(body: ShellBody) -> dict:
    """{shell, nonstructural, point_masses, total (kg), centre_of_mass [x, y, z]}: the shell's parts
    at the element centroids (exact for a mass per area constant over each triangle), the point
    masses at their points."""
    n, mesh, section = body.mesh.n_elements, body.mesh, body.section
    areas = triangle_areas(mesh.nodes, mesh.triangles)
    own = section.element_density(n) * section.element_thickness(n) * areas
    added = np.broadcast_to(np.asarray(section.nonstructural, float), (n,)) * areas
    carried = np.array([m.mass for m in body.masses])
    centroids = mesh.nodes[mesh.triangles].mean(axis=1)
    moment = (own + added) @ centroids + sum((m.mass * m.point for m in body.masses), np.zeros(3))
    total = float(own.sum() + added.sum() + carried.sum())
    return {"shell": float(own.sum()), "nonstructural": float(added.sum()), "point_masses": float(carried.sum()),
            "total": total, "centre_of_mass": (moment / total).tolist()}


def mass_line(name: str, summary: dict) -> str:
    """:func:`mass_summary` in words."""
    parts = [f"shell {summary['shell']:.6g}"] + [f"{label} {summary[key]:.6g}" for key, label in
                                                 (("nonstructural", "non-structural"), ("point_masses", "point masses"))
                                                 if summary[key]]
    centre = ", ".join(f"{c:.6g}" for c in summary["centre_of_mass"])
    return f"body '{name}': mass {summary['total']:.6g} kg ({', '.join(parts)}), centre of mass ({centre})"
