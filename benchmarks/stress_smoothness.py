"""Stress smoothness on the clamped hyperboloid (paper Figs. 8-9).

For each element, solves the hyperboloid at N = 16 and measures how much the
top-surface von Mises stress jumps across interior edges: each element's own
field is evaluated at the edge centre from both sides (for the flat bubble
elements with the bubble's curvature, which vanishes at the corners but not at
the edge centres; the curved MITC3+ recovers its strains at the centroid).
Reports the mean jump over the mean stress, and the 95th percentile of the
local relative jump, and draws each element's raw (not averaged) field.
Usage:  python benchmarks/stress_smoothness.py [--out docs]
"""
from __future__ import annotations

import argparse
import os
from dataclasses import replace
from pathlib import Path

import numpy as np

from shellbody.analysis.static import solve_static
from shellbody.analysis.stress import corner_strains, surface_von_mises
from shellbody.elements.mitc3_plus import bubble_curvature
from shellbody.elements.operators import EDGE_CENTRES
from shellbody.material import Section
from shellbody.mesh.trimesh import LOCAL_EDGES
from shellbody.scene.loader import load_scene, shipped_scene

ELEMENTS = ("ecss-mitc3", "mitc3", "dsg3", "ns-fem", "mitc3+", "mitc3+-flat", "ecss-mitc3+")
# label -> (element, mesh pattern, ElementOptions fields): the shipped elements; ECSS-MITC3 with the
# orthogonal transfer between facets under which Eq. 77 holds exactly (the default projection is not
# orthogonal); and ECSS-MITC3 and MITC3 on the one-way diagonals of the generators' former default
VARIANTS = ({el: (el, None, {}) for el in ELEMENTS}
            | {"ecss-mitc3, rotation transfer": ("ecss-mitc3", None, {"strain_transfer": "rotation"}),
               "ecss-mitc3, right diagonals": ("ecss-mitc3", "right", {}),
               "mitc3, right diagonals": ("mitc3", "right", {})})


def interior_edges(topo):
    """(e, m, k, mk): each interior edge once, as local edge m of e and local edge mk of k."""
    e, m = np.nonzero(topo.neighbour >= 0)
    keep = e < topo.neighbour[e, m]                       # each interior edge once
    e, m = e[keep], m[keep]
    return e, m, topo.neighbour[e, m], topo.neighbour_edge[e, m]


def centre_jumps(topo, mid: np.ndarray):
    """Jump and mean of the one-sided edge-centre values ``mid`` (E, 3)."""
    e, m, k, mk = interior_edges(topo)
    a, b = mid[e, m], mid[k, mk]
    return np.abs(a - b), 0.5 * (a + b)


def corner_jumps(triangles: np.ndarray, topo, corner: np.ndarray):
    """Jump and mean of the one-sided values at both end nodes of every interior edge."""
    e, m, k, _ = interior_edges(topo)
    ends = triangles[e][:, LOCAL_EDGES].reshape(len(e), 3, 2)[np.arange(len(e)), m]      # (n, 2) global nodes
    local_e = LOCAL_EDGES[m]                                                             # (n, 2) local in e
    local_k = np.argmax(triangles[k][:, None, :] == ends[:, :, None], axis=2)            # (n, 2) local in k
    a = corner[e[:, None], local_e]
    b = corner[k[:, None], local_k]
    return np.abs(a - b).ravel(), 0.5 * (a + b).ravel()


def solve(element: str, t: float, N: int, pattern: str | None = None, **options):
    """Mesh, top-surface von Mises at element corners, and at edge centres from each element's own field."""
    sc = load_scene(shipped_scene("hyperboloid_clamped"), element=element, mesh_density=N,
                    mesh_options={"pattern": pattern} if pattern else None)
    body = sc.bodies["shell"]
    body.section = Section(body.section.material, t)
    body.options = replace(body.options, **options)
    sol = solve_static(sc).bodies["shell"]
    ops, u = sol.operators, sol.displacement
    eps, kap = corner_strains(ops, u)
    kap_mid = kap[:, LOCAL_EDGES].mean(axis=2)
    if ops.bubble is not None:
        kap_mid = kap_mid + np.einsum("epab,eb->epa", bubble_curvature(ops.geometry, EDGE_CENTRES),
                                      ops.bubble_rotations(u))
    mid = surface_von_mises(ops, u, eps[:, LOCAL_EDGES].mean(axis=2), kap_mid)["top"]
    return body.mesh, sol.stress.corner_von_mises["top"], mid


def figure(fields: dict, t: float, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.tri as mtri

    vmax = max(np.percentile(c, 99) for _, c, _ in fields.values())
    cols = 4
    rows = -(-len(fields) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols + 1.5, 3.6 * rows + 0.4), sharey=True,
                             layout="constrained", squeeze=False)
    for ax in axes.flat[len(fields):]:
        ax.set_axis_off()
    for ax, (el, (mesh, corner, _)) in zip(axes.flat, fields.items()):
        p = mesh.nodes[mesh.triangles].reshape(-1, 3)
        theta = np.degrees(np.arctan2(p[:, 2], p[:, 0]))
        tri = mtri.Triangulation(theta, p[:, 1], np.arange(len(p)).reshape(-1, 3))
        im = ax.tripcolor(tri, corner.ravel(), shading="gouraud", vmin=0, vmax=vmax, cmap="jet")
        ax.set_title(el)
        ax.set_xlabel("theta (deg)")
    for ax in axes[:, 0]:
        ax.set_ylabel("y")
    fig.colorbar(im, ax=axes, label="top-surface von Mises (Pa), raw element fields")
    fig.suptitle(f"Clamped hyperboloid, t = {t:g}, N = 16")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="docs")
    ap.add_argument("--N", type=int, default=16)
    args = ap.parse_args()
    out = Path(args.out)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    lines = [f"Machine: {os.cpu_count()} cores. Regenerate with `python benchmarks/stress_smoothness.py`.", "",
             "Jumps of the top-surface von Mises stress across interior edges, each side evaluated from its own "
             "element field, relative to the mean stress: at the edge centres (where ECSS-MITC3 is continuous "
             "by construction, Eq. 75-77) and at the edges' end nodes (where no element is).", "",
             "| t | element | edge centres: mean jump / mean | 95th pct local | end nodes: mean jump / mean "
             "| 95th pct local |",
             "|---:|---|---:|---:|---:|---:|"]
    for t in (1e-2, 1e-3):
        fields = {label: solve(el, t, args.N, pattern, **opts) for label, (el, pattern, opts) in VARIANTS.items()}
        for el, (mesh, corner, mid) in fields.items():
            cells = []
            for jump, mean in (centre_jumps(mesh.edges, mid), corner_jumps(mesh.triangles, mesh.edges, corner)):
                rel = jump / np.maximum(mean, 1e-12 * mean.max())
                cells += [f"{jump.mean() / mean.mean():.4f}", f"{np.percentile(rel, 95):.4f}"]
            lines.append(f"| {t:g} | {el} | " + " | ".join(cells) + " |")
        figure({el: fields[el] for el in ELEMENTS}, t, out / "figures" / f"stress_hyperboloid_t{t:g}.png")
    lines += ["", "![t = 0.01](figures/stress_hyperboloid_t0.01.png)", "",
              "![t = 0.001](figures/stress_hyperboloid_t0.001.png)"]
    text = "\n".join(lines)
    (out / "stress_smoothness_results.md").write_text("# Stress smoothness: results\n\n" + text + "\n")
    print(text)


if __name__ == "__main__":
    main()
