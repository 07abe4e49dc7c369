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
  the clamped one; with mean axes the free-free one, so it warns later)."""
from __future__ import annotations

import numpy as np

ELASTIC_ROTATION_LIMIT = 0.2   # rad
SOUTHWELL, STIFFENING_LIMIT = 1.19, 0.05
CHECK_NODES_PER_MODE = 4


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
