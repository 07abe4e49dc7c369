"""The four-bar of models/four_bar.toml (a closed loop of hinges in the plane y = 0.025): its
closed-form kinematics, and variants of the scene with a rigid or a Craig-Bampton coupler, as
docs/limits.md measures them (benchmarks/four_bar.py)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..scene.loader import load_scene, shipped_scene
from ..scene.model import Scene

O2, O4 = np.array([0.0, -0.15]), np.array([0.7, -0.387298])   # ground pivots, (x, z)
B0 = np.array([0.6, 0.0])                                        # the coupler-rocker hinge at t = 0
CRANK, COUPLER = 0.15, 0.6
ROCKER = float(np.linalg.norm(B0 - O4))                          # 0.4 to the scene's 6 digits
RIGID_COUPLER = """[bodies.coupler]
kind = "rigid"
box = { material = "steel", centre = [0.3, 0.025, 0.0], size = [0.6, 0.05, 0.005] }
frames = { a = [0.0, 0.025, 0.0], b = [0.6, 0.025, 0.0] }

"""


def rotate_y(v: np.ndarray, angle: float) -> np.ndarray:
    """(x, z) rotated about +y: x' = x cos + z sin, z' = -x sin + z cos."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1]])


def rocker_angles(crank_angles: np.ndarray) -> np.ndarray:
    """The rocker's rotation about y for each crank rotation (in the order of a motion): B from the
    intersection of the coupler's circle about A with the rocker's about O4, on the branch nearest
    its last position."""
    B, out = B0, []
    for angle in crank_angles:
        A = O2 + rotate_y(np.array([0.0, CRANK]), angle)
        d = np.linalg.norm(O4 - A)
        along = (COUPLER**2 - ROCKER**2 + d**2) / (2 * d)
        e = (O4 - A) / d
        n = np.array([-e[1], e[0]]) * np.sqrt(COUPLER**2 - along**2)
        B = min((A + along * e + n, A + along * e - n), key=lambda p: np.linalg.norm(p - B))
        v0, v = B0 - O4, B - O4
        out.append(np.arctan2(v0[1] * v[0] - v0[0] * v[1], v0 @ v))
    return np.array(out)


def four_bar_scene(folder: Path, coupler: str = "craig-bampton") -> Scene:
    """The shipped four-bar with its coupler ``craig-bampton`` (as shipped: 4 fixed-interface modes
    and both interfaces' constraint modes), ``free`` (6 free modes) or ``rigid``, written to
    ``folder``."""
    text = shipped_scene("four_bar").read_text()
    if coupler == "free":
        start = text.index("modes = 4\n")
        text = text[:start] + 'modes = 6\nbasis = "free"\n' + text[text.index("\n", text.index("basis =", start)) + 1:]
    elif coupler == "rigid":
        start, end = text.index("[bodies.coupler]"), text.index("[bodies.crank]")
        text = text[:start] + RIGID_COUPLER + text[end:]
        text = text[:text.index("[probes.coupler_strain_energy]")]
    path = Path(folder) / f"four_bar_{coupler}.toml"
    path.write_text(text)
    return load_scene(path)
