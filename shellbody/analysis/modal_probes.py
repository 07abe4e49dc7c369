"""Displacement and von Mises probes of a reduced body, as linear maps of its modal coordinates
and interface loads.

Both are elastic quantities in the floating frame, recovered by the modal
acceleration method: u = Phi q + Psi f, with f the loads on the interface
frames in body axes (6 per interface, in the body's interface order) and Psi
the residual flexibility (:func:`shellbody.reduction.reduced_body.residual_flexibility`),
the static part of the response that the modes miss.  Without it a free basis
misreads the stress next to a loaded interface (measured 0.86 to 1.43 times
the full finite-element stress, docs/limits.md).
- displacement: the elastic displacement (or rotation) of each probe node along
  the probe direction, given in body axes, d = n^T (Phi q + Psi f)_node;
- von Mises: at each element corner of the selection, the stress components
  (sx, sy, txy, txz, tyz) on the probe's surface per unit modal coordinate and
  per unit interface load, so sigma = S [q; f] at every corner, and the von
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
    """The linear map of one scene probe of kind displacement or von_mises, acting on [q; f]."""
    if probe.kind not in MODAL_PROBE_KINDS:
        raise ValueError(f"probe '{probe.name}' of kind '{probe.kind}' is not a modal probe")
    shapes = np.hstack([body.phi, body.residual.reshape(len(body.phi), -1)])
    M = shapes.shape[1]
    nodal = shapes.reshape(body.mesh.n_nodes, 6, M)
    if probe.kind == "displacement":
        part = nodal[probe.nodes, 3:] if probe.rotation else nodal[probe.nodes, :3]
        return ModalProbe(probe.name, probe.kind, probe.reduce, "rad" if probe.rotation else "m",
                          np.einsum("i,pim->pm", probe.direction, part))
    ops = body.operators()
    tri = body.mesh.triangles
    per_mode = []
    for k in range(M):  # a few modes and loads; each is one vectorised stress recovery
        u = shapes[:, k]
        eps, kap = corner_strains(ops, u)
        per_mode.append(surface_stresses(ops, u, eps, kap)[probe.surface])
    stress = np.stack(per_mode, axis=-1) if per_mode else np.zeros(tri.shape + (5, 0))   # (E, 3 corners, 5, M)
    at = np.ones(tri.shape, bool) if probe.nodes is None else np.isin(tri, probe.nodes)
    return ModalProbe(probe.name, probe.kind, probe.reduce, "Pa", stress[at])


def body_modal_probes(probes: list[Probe], body_name: str, body: ReducedBody) -> list[ModalProbe]:
    """The modal probes among a scene's probes that belong to one body."""
    return [modal_probe(p, body) for p in probes if p.body == body_name and p.kind in MODAL_PROBE_KINDS]
