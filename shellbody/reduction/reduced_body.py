"""A shell reduced to a few modes for the floating frame of reference, with a disk cache.

``reduce_shell`` assembles K and M once, ties rigid interfaces into the model,
computes the modal basis (``free`` or ``craig-bampton``, with mean axes or a
frame attached to an interface, see :mod:`.modal_basis`), the inertia
invariants and the static responses of :mod:`.static_response`.
The result is stored under a hash of every input, so a repeated run skips the
assembly and the eigen-solve.
"""
from __future__ import annotations

import hashlib
import logging
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from ..assembly import ShellOperators
from ..elements import get_element
from ..elements.options import ElementOptions
from ..errors import SceneError, SolveError
from ..linalg import column_nodes
from ..material import Material, MaterialMap, Section
from ..mesh.trimesh import TriMesh
from ..point_masses import PointMass, point_mass_matrix
from ..rigid_motion import rigid_link
from .interfaces import Interface, average_operator, rigid_tie
from .invariants import InertiaInvariants, inertia_invariants
from .modal_basis import clamped_basis, craig_bampton_basis, free_basis
from .static_response import (anchored, centrifugal_loads, frame_acceleration_loads,
                              modal_geometric_stiffness, relieved_loads, relieved_static_response,
                              residual_flexibility)

LOG = logging.getLogger(__name__)

CACHE_VERSION = "reduced-body-9"   # 2: deterministic mode signs; 3: residual flexibility; 4: attached frames;
# 5: element options (nodal directors); 6: mitc3+ is the curved element (mitc3+-flat the old one);
# 7: the bubble elements' three-point rule; 8: modes, reduced stiffness and (where K's rounding shows)
# static responses of F^T F, not of K rounded; 9: the constraint modes too
BASES = ("free", "craig-bampton")


@dataclass(frozen=True)
class InterfaceFrame:
    """An interface frame in the floating frame: undeformed position and its modal motion."""

    position: np.ndarray   # (3,) relative to the frame origin
    modal: np.ndarray      # (6, M): translation and rotation of the frame per unit modal coordinate


@dataclass
class ReducedBody:
    basis: str
    origin: np.ndarray          # undeformed centre of mass, in global coordinates (the frame origin)
    mesh: TriMesh
    section: Section
    element: str
    options: ElementOptions
    held_nodes: np.ndarray      # nodes that keep six DOFs (the interfaces')
    phi: np.ndarray             # (6n, M) mode shapes on the nodal DOFs, M-orthonormal
    omega2: np.ndarray          # (M,) squared circular frequencies (K_qq = diag(omega2))
    invariants: InertiaInvariants
    interfaces: dict[str, InterfaceFrame]
    residual: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))   # (6n, 6F), see residual_flexibility
    # geometric stiffening (empty unless asked): Phi^T K_sigma Phi per unit spin component w_k
    # (shellbody.rigid_motion.spin_weights) and per unit interface load, (6, M, M) and (6F, M, M);
    # with an attached frame also per unit component of (Omega_dot, A^T (a - g)), (6, M, M)
    geometric_spin: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
    geometric_loads: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
    geometric_accel: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
    frame: str = ""             # the interface the floating frame is attached to ("": mean axes)
    key: str = ""
    _operators: ShellOperators | None = field(default=None, repr=False)

    @property
    def n_modes(self) -> int:
        return self.phi.shape[1]

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.sqrt(np.maximum(self.omega2, 0.0)) / (2 * np.pi)

    def operators(self) -> ShellOperators:
        """The shell's strain operators, rebuilt on demand for stress recovery."""
        if self._operators is None:
            self._operators = ShellOperators.build(self.mesh, self.section, get_element(self.element),
                                                   self.options, (), self.held_nodes)
        return self._operators

    def nodal_displacement(self, q: np.ndarray) -> np.ndarray:
        """(6n,) elastic DOFs in the floating frame."""
        return self.phi @ q

    def strain_energy(self, q: np.ndarray) -> float:
        return 0.5 * float(np.sum(self.omega2 * q * q))

    def save(self, path: Path) -> None:
        inv = {f"inv_{k}": v for k, v in self.invariants.arrays().items()}
        ifc = {}
        for name, f in self.interfaces.items():
            ifc[f"ifpos_{name}"], ifc[f"ifmod_{name}"] = f.position, f.modal
        m = self.section.material
        np.savez(path, basis=self.basis, origin=self.origin, nodes=self.mesh.nodes, triangles=self.mesh.triangles,
                 material=np.array([[mat.E, mat.nu, mat.rho] for mat in self.section.materials]),
                 material_of=m.of_element if isinstance(m, MaterialMap) else np.zeros(0, int),
                 thickness=self.section.thickness, nonstructural=self.section.nonstructural,
                 thickness_parts=np.zeros(0, int) if self.section.parts is None else self.section.parts,
                 element=self.element,
                 options=np.array(self.options.key(), dtype=object).astype(str), held_nodes=self.held_nodes,
                 phi=self.phi,
                 omega2=self.omega2, residual=self.residual, geometric_spin=self.geometric_spin,
                 geometric_loads=self.geometric_loads, geometric_accel=self.geometric_accel, frame=self.frame,
                 key=self.key, **inv, **ifc)

    @staticmethod
    def load(path: Path) -> "ReducedBody":
        d = np.load(path, allow_pickle=False)
        inv = InertiaInvariants(**{k[4:]: (float(d[k]) if k == "inv_mass" else d[k]) for k in d.files
                                   if k.startswith("inv_")})
        interfaces = {k[6:]: InterfaceFrame(d[k], d["ifmod_" + k[6:]]) for k in d.files if k.startswith("ifpos_")}
        return ReducedBody(basis=str(d["basis"]), origin=d["origin"], mesh=TriMesh(d["nodes"], d["triangles"]),
                           section=Section(_material(d), _one_or_each(d["thickness"]), _parts(d),
                                           _one_or_each(d["nonstructural"]) if "nonstructural" in d.files else 0.0),
                           element=str(d["element"]), options=_options(d["options"]), held_nodes=d["held_nodes"],
                           phi=d["phi"], omega2=d["omega2"],
                           invariants=inv, interfaces=interfaces, residual=d["residual"],
                           geometric_spin=d["geometric_spin"], geometric_loads=d["geometric_loads"],
                           geometric_accel=d["geometric_accel"], frame=str(d["frame"]), key=str(d["key"]))


def _centre_of_mass(ops: ShellOperators, M_t: sp.csr_matrix) -> np.ndarray:
    """The frame origin: the centre of mass of the shell's translational (all of its) mass, from its
    row sums (exact for linear triangles), and of its point masses."""
    shell = M_t - point_mass_matrix(ops.masses, ops.mesh.nodes) if ops.masses else M_t
    weights = np.asarray(shell.sum(axis=1)).ravel().reshape(-1, 6)[:, 0]
    carried = sum(m.mass * m.point for m in ops.masses)
    return (weights @ ops.mesh.nodes + carried) / (weights.sum() + sum(m.mass for m in ops.masses))


def _material(saved) -> Material | MaterialMap:
    materials = tuple(Material(float(E), float(nu), float(rho)) for E, nu, rho in np.atleast_2d(saved["material"]))
    of = saved["material_of"] if "material_of" in saved.files else np.zeros(0, int)
    return MaterialMap(materials, of) if len(of) else materials[0]


def _one_or_each(saved: np.ndarray) -> float | np.ndarray:
    return float(saved) if saved.ndim == 0 else saved


def _parts(saved) -> np.ndarray | None:
    parts = saved["thickness_parts"] if "thickness_parts" in saved.files else np.zeros(0, int)
    return parts if len(parts) else None


def _options(saved: np.ndarray) -> ElementOptions:
    drilling, alpha, director, transfer = (str(v) for v in saved)
    return ElementOptions(float(drilling), float(alpha), director == "True", transfer)


def cache_dir() -> Path:
    return Path(os.environ.get("SHELLBODY_CACHE", Path.home() / ".cache" / "shellbody")) / "reduced"


def input_key(mesh: TriMesh, section: Section, element: str, n_modes: int, basis: str,
              interfaces: list[Interface], options: ElementOptions, geometric: bool = False,
              frame: str | None = None, masses: Sequence[PointMass] = ()) -> str:
    h = hashlib.sha256(CACHE_VERSION.encode())
    for a in (mesh.nodes, mesh.triangles):
        h.update(np.ascontiguousarray(a).tobytes())
    m, *others = section.materials
    h.update(repr((m.E, m.nu, m.rho, element, n_modes, basis, options.key(), geometric, frame or "")).encode())
    if isinstance(section.material, MaterialMap):
        h.update(repr([(o.E, o.nu, o.rho) for o in others]).encode())
        h.update(np.ascontiguousarray(section.material.of_element, dtype=np.int64).tobytes())
    h.update(repr(section.thickness).encode() if section.uniform else np.asarray(section.thickness).tobytes())
    if section.parts is not None:
        h.update(np.ascontiguousarray(section.parts, dtype=np.int64).tobytes())
    if np.any(section.nonstructural):
        h.update(b"nsm" + np.ascontiguousarray(section.nonstructural, dtype=float).tobytes())
    for f in interfaces:
        h.update(repr((f.name, f.kind, np.asarray(f.point, float).tolist())).encode())
        h.update(np.ascontiguousarray(f.nodes, dtype=np.int64).tobytes())
    for m in masses:
        h.update(m.key())
    return h.hexdigest()[:32]


def reduce_shell(mesh: TriMesh, section: Section, element: str, n_modes: int, basis: str = "free",
                 interfaces: list[Interface] = (), options: ElementOptions = ElementOptions(), use_cache: bool = True,
                 geometric: bool = False, frame: str | None = None, masses: Sequence[PointMass] = ()) -> ReducedBody:
    """Reduce a shell to ``n_modes`` modes (see :mod:`.modal_basis` for what M means per basis), its
    floating frame on mean axes or, with ``frame``, attached to that rigid interface; with
    ``geometric``, also the modes' geometric stiffness under unit preloads (geometric stiffening);
    ``masses``: the point masses it carries."""
    if basis not in BASES:
        raise SceneError(f"unknown modal basis '{basis}', expected one of {list(BASES)}")
    for m in section.materials:
        if m.rho <= 0:
            raise SceneError(f"a flexible body needs a density rho > 0 (material '{m.name}')")
    if mesh.parts[0] > 1:   # its parts would move apart in modes of zero frequency, which no basis has
        raise SolveError(f"its mesh '{mesh.name}' falls into {mesh.parts[0]} parts that share no node "
                         f"({'; '.join(mesh.part_names())}): a flexible body is one connected shell; make each "
                         "part a body of its own and join them with [[joints]]")
    interfaces = list(interfaces)
    rigid_ifc = [f for f in interfaces if f.kind == "rigid"]
    if basis == "craig-bampton" and (not rigid_ifc or len(rigid_ifc) != len(interfaces)):
        raise SceneError("the craig-bampton basis needs at least one interface, all of kind 'rigid'")
    if frame is not None and frame not in [f.name for f in rigid_ifc]:
        raise SceneError(f"the floating frame can be attached to a rigid interface only, got '{frame}' "
                         f"(rigid interfaces: {sorted(f.name for f in rigid_ifc)})")
    key = input_key(mesh, section, element, n_modes, basis, interfaces, options, geometric, frame, masses)
    path = cache_dir() / f"{key}.npz"
    if use_cache and path.exists():
        LOG.info("reduced body: %d %s modes of %d triangles, from the cache (%s)", n_modes, basis,
                 mesh.n_elements, path)
        return ReducedBody.load(path)
    LOG.info("reduced body: %d %s modes of %d triangles", n_modes, basis, mesh.n_elements)

    n_dof = 6 * mesh.n_nodes
    max_modes = n_dof // 6 - 7
    if n_modes < 0 or n_modes > max_modes:
        raise SceneError(f"modes must be between 0 and {max_modes} for this mesh ({n_dof} DOFs), got {n_modes}")
    held_nodes = np.unique(np.concatenate([np.asarray(f.nodes, int) for f in interfaces] or [np.zeros(0, int)]))
    ops = ShellOperators.build(mesh, section, get_element(element), options, (), held_nodes, masses)
    M_t, M_r = ops.mass_parts()
    M = (M_t + M_r).tocsr()
    origin = _centre_of_mass(ops, M_t)

    # Solved on five DOFs at the director nodes, without the spring on their normal rotation, which
    # then G restores (NodalDirector.tangent_basis): the same answers from a smaller, sparser system.
    tie, frame_dofs = rigid_tie(mesh.nodes, interfaces, ops.director.tangent_basis())
    # K = F^T F through its root F = G' tie (G' the energy operator without the spring), so the modes
    # and the reduced stiffness do not carry K's rounding (:func:`.eigen.lowest_modes`)
    LOG.info("stiffness matrix: %d DOFs", tie.shape[1])
    Fr, Mr = (ops.energy_operator(director_spring=False) @ tie).tocsr(), (tie.T @ M @ tie).tocsr()
    G = ops.director.completed(mesh, ops.geometry, tie)
    rigid = rigid_link(mesh.nodes, origin)
    # the tie's own columns fit the rigid motions exactly (G adds only normal rotations), with a better
    # conditioned Gram matrix than G's: K r is round-off, as the deflation of the rigid modes needs
    rigid_r = spsolve(sp.csc_matrix(tie.T @ tie), sp.csc_matrix(tie.T @ rigid)).toarray()
    held = dict(zip([f.name for f in rigid_ifc], frame_dofs))
    clamped = held.pop(frame) if frame is not None else None
    boundary = np.concatenate(list(held.values())).astype(int) if basis == "craig-bampton" and held \
        else np.zeros(0, int)
    # the body's stiffness factorised once with some DOFs held, reused for the static responses
    nodes = column_nodes(tie)
    if clamped is not None:
        phi_r, omega2, held_stiffness = clamped_basis(Fr, Mr, clamped, boundary, n_modes, nodes)
    elif basis == "free":
        phi_r, omega2, held_stiffness = free_basis(Fr, Mr, rigid_r, n_modes, nodes)
    else:
        phi_r, omega2, held_stiffness = craig_bampton_basis(Fr, Mr, rigid_r, np.concatenate(frame_dofs), n_modes,
                                                            nodes)
    phi = G @ phi_r
    frames, maps = {}, []   # maps: each interface frame's motion from the reduced DOFs, (6, n_red)
    rigid_iter = iter(frame_dofs)
    for f in interfaces:
        if f.kind == "rigid":
            dofs = next(rigid_iter)
            W = sp.csr_matrix((np.ones(6), (np.arange(6), dofs)), shape=(6, G.shape[1]))
        else:
            W = average_operator(mesh.nodes[f.nodes], f.point, f.nodes, mesh.n_nodes, f.name) @ G
        maps.append(W)
        frames[f.name] = InterfaceFrame(np.asarray(f.point, float) - origin, np.asarray((W @ phi_r)))
    # a frame load w does the work w . (W u): its nodal load is W^T w
    loads = sp.vstack(maps).T.toarray() if maps else np.zeros((G.shape[1], 0))
    # one factorisation for the interface loads and, for geometric stiffening with mean axes, the unit
    # centrifugal fields
    spin_loads = G.T @ centrifugal_loads(M_t, mesh.nodes, origin) if geometric else np.zeros((G.shape[1], 0))
    mean_axes = clamped is None
    responses = relieved_static_response(held_stiffness, Mr, rigid_r,
                                         np.hstack([loads, spin_loads] if mean_axes else [loads]))
    response = responses[:, :loads.shape[1]]
    if not mean_axes:
        response = anchored(response, rigid_r, clamped)
    residual = G @ residual_flexibility(phi_r, omega2, relieved_loads(Mr, rigid_r, loads), response)
    spin_kg = load_kg = accel_kg = np.zeros((0, n_modes, n_modes))
    if geometric and mean_axes:   # preloads balanced by the rigid-body inertia they cause
        spin_kg = modal_geometric_stiffness(ops, phi, G @ responses[:, loads.shape[1]:])
        load_kg = modal_geometric_stiffness(ops, phi, G @ response)
    elif geometric:   # preloads held at the attached interface, the frame's own inertia among them
        accel_loads = G.T @ frame_acceleration_loads(M_t, mesh.nodes, origin)
        held_responses = held_stiffness.static_response(np.hstack([spin_loads, accel_loads, loads]), np.arange(6))
        spin_kg, accel_kg, load_kg = np.split(modal_geometric_stiffness(ops, phi, G @ held_responses), [6, 12])
    body = ReducedBody(basis=basis, origin=origin, mesh=mesh, section=section, element=element, options=options,
                       held_nodes=held_nodes, phi=phi, omega2=omega2,
                       invariants=inertia_invariants(M_t, M_r, mesh.nodes, origin, phi),
                       interfaces=frames, residual=residual, geometric_spin=spin_kg, geometric_loads=load_kg,
                       geometric_accel=accel_kg, frame=frame or "", key=key, _operators=ops)
    if use_cache:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        body.save(tmp)
        tmp.replace(path)
    return body
