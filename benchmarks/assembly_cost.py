"""Assembly of K and M, old code against new in one run (benchmarks/trees.py).

ECSS-MITC3 on the cylinder octant of benchmarks/assembly_scaling.py (t = 0.01), per size the element
operators with K, and M, each timed (best of ``--repeat``, the trees alternating, one process per
measurement), and how far the new matrices are from the old: the largest relative change of
v^T K v and v^T M v over a few fixed random vectors v, and the nonzeros.

Usage:  python benchmarks/assembly_cost.py [--old COMMIT] [--repeat 2] [--sizes 25000 100000] [--out FILE]
"""
from __future__ import annotations

import os
import tempfile

import numpy as np

from report import publish
from trees import interleaved, measure, old_and_new

OLD_COMMIT = "d38d8df"

JOB = r'''
import json, sys, time
import numpy as np
from shellbody.assembly import ShellOperators
from shellbody.elements import ELEMENTS
from shellbody.material import Material, Section
from shellbody.mesh.generators import cylinder_sector
job = json.loads(sys.argv[1])
mesh = cylinder_sector(1.0, 1.0, 90.0, N=int(round(np.sqrt(job["elements"] / 2))))
start = time.perf_counter()
ops = ShellOperators.build(mesh, Section(Material(2.0e11, 0.3, 7800.0), 0.01), ELEMENTS["ecss-mitc3"])
K = ops.stiffness()
built = time.perf_counter()
M = ops.mass_matrix()
done = time.perf_counter()
v = np.random.default_rng(0).standard_normal((K.shape[0], 4))
print(json.dumps({"elements": mesh.n_elements, "seconds": done - start, "stiffness_s": built - start,
                  "mass_s": done - built, "nnz_k": int(K.nnz), "nnz_m": int(M.nnz),
                  "vKv": np.einsum("ij,ij->j", v, K @ v).tolist(), "vMv": np.einsum("ij,ij->j", v, M @ v).tolist()}))
'''


def change(old: list[float], new: list[float]) -> float:
    old, new = np.array(old), np.array(new)
    return float(np.max(np.abs(new - old) / np.abs(old)))


def main() -> None:
    args, trees = old_and_new(__doc__, OLD_COMMIT, 2, lambda ap: ap.add_argument(
        "--sizes", type=int, nargs="+", default=[25_000, 100_000]))
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/assembly_cost.py --old {args.old} --repeat "
             f"{args.repeat}`: old = commit {args.old}, new = this tree; ECSS-MITC3 on a cylinder octant, best of "
             f"{args.repeat} (by K + M).", "",
             "| elements | K old (s) | K new (s) | M old (s) | M new (s) | K + M new / old | nnz K old, new | "
             "nnz M old, new | v^T K v, max relative change | v^T M v, max relative change |",
             "|---:|---:|---:|---:|---:|---:|---|---|---:|---:|"]
    for size in args.sizes:
        best = interleaved(trees, lambda tree, _: measure(tree, JOB, {"elements": size}, tempfile.mkdtemp()),
                           args.repeat)
        old, new = best["old"], best["new"]
        lines.append(f"| {new['elements']} | {old['stiffness_s']:.2f} | {new['stiffness_s']:.2f} | "
                     f"{old['mass_s']:.2f} | {new['mass_s']:.2f} | {new['seconds'] / old['seconds']:.2f} | "
                     f"{old['nnz_k']}, {new['nnz_k']} | {old['nnz_m']}, {new['nnz_m']} | "
                     f"{change(old['vKv'], new['vKv']):.1e} | {change(old['vMv'], new['vMv']):.1e} |")
        print(lines[-1], flush=True)
    publish(lines, args.out, "The cost of assembling K and M: old and new")


if __name__ == "__main__":
    main()
