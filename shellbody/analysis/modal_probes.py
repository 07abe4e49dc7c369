"""Displacement and von Mises probes of a reduced body, as linear maps of its modal coordinates.

Both are elastic quantities in the floating frame, so they need only the
modal coordinates q:
- displacement: the elastic displacement (or rotation) of each probe node along
  the probe direction, given in body axes, d = (n^T Phi_node) q;
- von Mises: at each element corner of the selection, the stress components
  (sx, sy, txy, txz, tyz) on the probe's surface per unit modal coordinate, so
  sigma = S q at every corner (the stress is linear in u = Phi q), and the von
  Mises stress follows corner by corner.
The probe's ``reduce`` (mean, max, min, maxabs) then applies over nodes or corners.
"""
from __future__ import annotations

import numpy as np

from ..reduction.reduced_body import ReducedBody
from ..scene.model import Probe
from .probes import ModalProbe
from .stress import corner_strains, surface_stresses

MODAL_PROBE_KINDS = ("displacement", "von_mises")


def modal_probe(probe: Probe, body: ReducedBody) -> ModalProbe:
    """The linear map of one scene probe of kind displacement or von_mises."""
    if probe.kind not in MODAL_PROBE_KINDS:
        raise ValueError(f"probe '{probe.name}' of kind '{probe.kind}' is not a modal probe")
    M = body.n_modes
    nodal = body.phi.reshape(body.mesh.n_nodes, 6, M)
    if probe.kind == "displacement":
        part = nodal[probe.nodes, 3:] if probe.rotation else nodal[probe.nodes, :3]
        return ModalProbe(probe.name, probe.kind, probe.reduce, "rad" if probe.rotation else "m",
                          np.einsum("i,pim->pm", probe.direction, part))
    ops = body.operators()
    tri = body.mesh.triangles
    per_mode = []
    for k in range(M):  # a few modes; each is one vectorised stress recovery
        u = body.phi[:, k]
        eps, kap = corner_strains(ops, u)
        per_mode.append(surface_stresses(ops, u, eps, kap)[probe.surface])
    stress = np.stack(per_mode, axis=-1) if per_mode else np.zeros(tri.shape + (5, 0))   # (E, 3 corners, 5, M)
    at = np.ones(tri.shape, bool) if probe.nodes is None else np.isin(tri, probe.nodes)
    return ModalProbe(probe.name, probe.kind, probe.reduce, "Pa", stress[at])


def body_modal_probes(probes: list[Probe], body_name: str, body: ReducedBody) -> list[ModalProbe]:
    """The modal probes among a scene's probes that belong to one body."""
    return [modal_probe(p, body) for p in probes if p.body == body_name and p.kind in MODAL_PROBE_KINDS]
