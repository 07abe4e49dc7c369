"""Assembly time and peak memory of ECSS-MITC3 from 1e4 to 4e5 elements, and the
20 lowest modes of a 1e5-element shell.

Each size runs in a fresh process so its peak resident memory is its own.
Prints a Markdown table; `--out FILE` also writes it.  Usage:
    python benchmarks/assembly_scaling.py [--sizes 10000 ... ] [--out docs/performance.md]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np

from report import publish

CHILD = r"""
import json, resource, sys, time
import numpy as np
from shellbody.assembly import ShellOperators
from shellbody.elements import ELEMENTS
from shellbody.material import Material, Section
from shellbody.mesh.generators import cylinder_sector
n, modes = int(sys.argv[1]), int(sys.argv[2])
N = int(round(np.sqrt(n / 2)))
mesh = cylinder_sector(1.0, 1.0, 90.0, N=N)
sec = Section(Material(2.0e11, 0.3, 7800.0), 0.01)
t0 = time.perf_counter()
ops = ShellOperators.build(mesh, sec, ELEMENTS["ecss-mitc3"])
K = ops.stiffness()
t1 = time.perf_counter()
M = ops.mass_matrix()   # the mass the stiffness goes with (same nodal directors)
t2 = time.perf_counter()
out = {"elements": mesh.n_elements, "dofs": K.shape[0], "stiffness_s": t1 - t0, "mass_s": t2 - t1,
       "nnz": int(K.nnz)}
if modes:
    from shellbody.analysis.modes import shell_modes
    from shellbody.linalg import solver_backend, superlu_ordering
    from shellbody.rigid_motion import rigid_body_modes
    out["solver"] = solver_backend(K.shape[0])
    if out["solver"] == "superlu":   # sized by K; the five-DOF matrix is smaller, but far above both thresholds
        out["solver"] += f" ({superlu_ordering(K.shape[0])})"
    t3 = time.perf_counter()
    # as `shellbody modes` does for a free body: on the DOFs the elements see (five at a director
    # node), its own K without the director spring and M, the 6 rigid modes deflated, 14 elastic by Lanczos
    vals, _ = shell_modes(ops, np.arange(ops.n_dof), modes, "free shell", rigid_body_modes(mesh.nodes))
    out["modes_s"] = time.perf_counter() - t3
    out["first_elastic_hz"] = float(np.sqrt(np.sort(vals)[6]) / (2 * np.pi))
out["peak_rss_gb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2
print(json.dumps(out))
"""


def run(n: int, modes: int, solver: str | None = None) -> dict:
    """``solver``: pardiso, superlu (its ordering by default), superlu-mmd or superlu-metis."""
    backend, _, ordering = (solver or "").partition("-")
    env = dict(os.environ, **({"SHELLBODY_SOLVER": backend} if backend else {}),
               **({"SHELLBODY_ORDERING": ordering} if ordering else {}))
    proc = subprocess.run([sys.executable, "-c", CHILD, str(n), str(modes)], capture_output=True, text=True, env=env)
    if proc.returncode:
        raise SystemExit(f"size {n} failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 25_000, 50_000, 100_000, 200_000, 400_000])
    ap.add_argument("--modal", nargs="+", default=["pardiso:100000", "pardiso:25000", "superlu:25000"],
                    help="solver:elements of the modal runs, solver pardiso, superlu, superlu-mmd or "
                         "superlu-metis (pardiso and metis need the 'fast' extra)")
    ap.add_argument("--out")
    args = ap.parse_args()
    from tqdm import tqdm

    rows = [run(n, 0) for n in tqdm(args.sizes, desc="assembly")]
    modal = [run(int(size), 20, solver) for solver, size in (m.split(":") for m in tqdm(args.modal, desc="modes"))]
    e = np.log([r["elements"] for r in rows])
    slope = np.polyfit(e, np.log([r["stiffness_s"] for r in rows]), 1)[0]
    mem_slope = np.polyfit(e, np.log([r["peak_rss_gb"] for r in rows]), 1)[0]
    lines = [
        f"Machine: {os.cpu_count()} cores. ECSS-MITC3 on a cylinder octant (t = 0.01), one process per size.",
        "",
        "| elements | DOFs | K assembly (s) | M assembly (s) | nnz(K) | peak RSS (GB) |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(f"| {r['elements']} | {r['dofs']} | {r['stiffness_s']:.2f} | {r['mass_s']:.2f} | "
                     f"{r['nnz']} | {r['peak_rss_gb']:.2f} |")
    lines += [
        "",
        f"Log-log slope of K assembly time against elements: {slope:.2f}; of peak memory: {mem_slope:.2f}.",
        "",
        "20 lowest modes (6 rigid) of the free shell as `shellbody modes` solves them: on the DOFs the "
        "elements see (five at a director node), the rigid modes deflated, 14 elastic modes by "
        "shift-invert Lanczos (scipy eigsh); the modes column includes that solve's own K (without the "
        "director spring) and M, after the K + M of the table above:",
        "",
        "| elements | DOFs | solver | K + M assembly (s) | modes: K', M, factorisation + Lanczos (s) | peak RSS (GB) | first elastic f (Hz) |",
        "|---:|---:|---|---:|---:|---:|---:|",
    ] + [f"| {m['elements']} | {m['dofs']} | {m['solver']} | {m['stiffness_s'] + m['mass_s']:.1f} | "
         f"{m['modes_s']:.1f} | {m['peak_rss_gb']:.2f} | {m['first_elastic_hz']:.5g} |" for m in modal]
    publish(lines, args.out)


if __name__ == "__main__":
    main()
