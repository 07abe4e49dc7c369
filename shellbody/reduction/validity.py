"""Where the linear elastic model of a floating-frame body stops holding (numpy only: the FMU
slave imports this module; the native FMU mirrors it in C).

- **Elastic rotation**: the strains and the inertia coupling err by about theta^2 / 2 where the
  elastic rotation theta of the shell's normals reaches it, so results degrade beyond
  ELASTIC_ROTATION_LIMIT (2% at 0.2 rad).  `run` checks every node; an FMU checks the nodes
  where each mode rotates most.
- **Spin without geometric stiffening**: a body spinning at Omega stiffens its softest mode by
  about SOUTHWELL Omega^2 / omega_1^2 (Southwell's coefficient of a cantilever's first mode,
  tests/test_geometric_stiffness.py), which a model without the stiffening misses; above
  STIFFENING_LIMIT the result is degraded.  `run` takes omega_1 with the body's joints held; an
  FMU, which sees no joints, its lowest modal frequency (with a frame attached to an interface,
  the clamped one; with mean axes the free-free one, so it warns later).
- **Inertia cancelled by an attached frame's stiffening**: with the frame on an interface, the
  geometric stiffness forces K_accel(a) q depend on the frame's acceleration a, so they add
  P = d(K_accel(a) q)/da to the mass matrix (its modal rows only).  Where det(M + P) / det(M),
  over the motions the joints allow, reaches 0 the accelerations have no solution and a step of
  any size fails: a free strip with its frame on the hub bent by opposite end torques at 23.6 ms,
  the spin-up strip as a free FMU from 2.65 s (the shipped scene's joints hold its frame in `run`,
  where the ratio stays 1).  Below INERTIA_LIMIT a run or an FMU warns."""
from __future__ import annotations

import numpy as np

ELASTIC_ROTATION_LIMIT = 0.2   # rad
SOUTHWELL, STIFFENING_LIMIT = 1.19, 0.05
CHECK_NODES_PER_MODE = 4
INERTIA_LIMIT = 0.5


def nodal_rotations(phi: np.ndarray) -> np.ndarray:
    """(n, 3, M): the rotation DOFs of the modes at every node."""
    return phi.reshape(len(phi) // 6, 6, -1)[:, 3:]


def rotation_check_rows(phi: np.ndarray, per_mode: int = CHECK_NODES_PER_MODE) -> np.ndarray:
    """(k, 3, M): :func:`nodal_rotations` at the ``per_mode`` nodes where each mode rotates most."""
    rotations = nodal_rotations(phi)
    if rotations.shape[2] == 0:
        return rotations[:0]
    peaks = np.argsort(-np.linalg.norm(rotations, axis=1), axis=0)[:per_mode]   # (per_mode, M)
    return rotations[np.unique(peaks)]


def peak_rotation(rows: np.ndarray, q: np.ndarray) -> float:
    """The largest elastic rotation (rad) over the rows (k, 3, M) for modal coordinates q."""
    r = (rows.reshape(3 * len(rows), rows.shape[2]) @ q).reshape(-1, 3)   # one matrix-vector product
    return float(np.sqrt(np.einsum("ij,ij->i", r, r)).max(initial=0.0))


def mode_peak_rotations(rows: np.ndarray) -> np.ndarray:
    """(M,): each mode's largest rotation over the rows (k, 3, M); ``|q| @ it`` bounds
    :func:`peak_rotation` from above (the triangle inequality), a check that needs no nodes."""
    return np.linalg.norm(rows, axis=1).max(axis=0, initial=0.0)


def rotation_warning(body: str, theta: float, t: float) -> str:
    return (f"body '{body}': its elastic rotation reached {theta:.2f} rad ({np.degrees(theta):.0f} degrees) at "
            f"t = {t:.4g}; the floating frame's linear elastic model holds below about {ELASTIC_ROTATION_LIMIT} "
            "rad, so the results from here on are degraded (stiffen the body or split it into several bodies)")


def stiffening_missed(spin2: float, softest: float) -> float:
    """The share by which centrifugal stiffening would stiffen a mode of ``softest`` rad/s at a spin
    of sqrt(spin2) rad/s."""
    return SOUTHWELL * spin2 / softest ** 2 if softest > 0 else 0.0


def spin_warning(body: str, spin: float, softest: float, t: float, held: bool) -> str:
    mode = "its softest mode with its joints held" if held else "its softest mode"
    return (f"body '{body}' spins at {spin:.3g} rad/s at t = {t:.4g}, against the {softest:.3g} rad/s of {mode}: "
            f"centrifugal (geometric) stiffening, which this model does not have, would stiffen that mode by about "
            f"{100 * stiffening_missed(spin * spin, softest):.0f}%; the elastic response from here on is degraded")


def inertia_left(M: np.ndarray, P: np.ndarray, Z: np.ndarray | None = None) -> float:
    """det(Z^T (M + P) Z) / det(Z^T M Z): how much of its inertia the frame-acceleration stiffening P
    leaves the motions Z allows (Z: a basis of them; None: every velocity)."""
    if Z is not None:
        M, P = Z.T @ M @ Z, Z.T @ P @ Z
    sign, logdet = np.linalg.slogdet(M + P)
    return float(sign * np.exp(logdet - np.linalg.slogdet(M)[1]))


def inertia_warning(bodies: str, left: float, t: float) -> str:
    return (f"{bodies}: the geometric stiffness of its frame's acceleration acts on its accelerations like "
            f"inertia, and at t = {t:.4g} the determinant of its mass matrix with it is {left:.2g} of the one without; "
            "where that ratio reaches 0 the accelerations have no solution and a step of any size fails: the "
            "linear stiffening of a frame attached to an interface does not hold for this motion (use frame = \"mean\")")


SMALLER_STEP = "; take a smaller step"   # how a failed Newton iteration's reason ends


def with_inertia_hint(reason: str, bodies: str, left: float) -> str:
    """A failed step's ``reason`` where :func:`inertia_left` is below INERTIA_LIMIT: its advice to take
    a smaller step replaced by the cause."""
    reason = reason[:-len(SMALLER_STEP)] if reason.endswith(SMALLER_STEP) else reason
    return (f"{reason}; a smaller step will not help: the stiffening of {bodies} by its frame's acceleration has "
            f"brought the determinant of its mass matrix to {left:.2g} of the one without it (use frame = \"mean\")")
