"""The cost of reducing a shell, old code against new in one run (benchmarks/trees.py).

The shell of the double pendulum (models/double_pendulum_accuracy.toml, ECSS-MITC3) at densities
from 128 to 16 384 triangles, reduced from a cold cache to a Craig-Bampton basis (2 and 10
fixed-interface modes) and to 5 free modes; per reduction the wall time (best of ``--repeat``, the
trees alternating), the sparse factorisations made (SciPy SuperLU calls), and how far the new
reduced body is from the old one: the largest relative change of its eigenvalues and of its
residual flexibility (Frobenius norm).

Usage:  python benchmarks/reduction_cost.py [--old COMMIT] [--repeat 2] [--out FILE]
"""
from __future__ import annotations

import importlib.util
import os
import tempfile

import numpy as np

from report import publish
from trees import interleaved, measure, old_and_new

OLD_COMMIT = "5c7f8fe"
SCALES = ({"N": 1.0, "M": 1.0}, {"N": 8.0, "M": 1.0}, {"N": 16.0, "M": 2.0}, {"N": 32.0, "M": 4.0})
BASES = (("craig-bampton", 2), ("craig-bampton", 10), ("free", 5))

JOB = r'''
import dataclasses, json, sys, time
import numpy as np
import scipy.sparse.linalg as sla
job = json.loads(sys.argv[1])
calls = [0]
plain = sla.splu
def counted(*a, **k):
    calls[0] += 1
    return plain(*a, **k)
sla.splu = counted
from shellbody.analysis.build import reduce_body
from shellbody.scene.loader import load_scene, shipped_scene
body = load_scene(shipped_scene("double_pendulum_accuracy"), density_scale=job["scale"]).bodies["shell"]
start = time.perf_counter()
red = reduce_body(body, job["modes"], job["basis"])
seconds = time.perf_counter() - start
print(json.dumps({"seconds": seconds, "factorisations": calls[0], "triangles": body.mesh.n_elements,
                  "omega2": red.omega2.tolist(), "residual": float(np.linalg.norm(red.residual))}))
'''


def main() -> None:
    args, trees = old_and_new(__doc__, OLD_COMMIT, 2)
    ordering = ("pymetis installed: a tree that has the METIS ordering uses it from its METIS_MIN_SIZE DOFs, "
                "older trees the minimum degree" if importlib.util.find_spec("pymetis") else "minimum-degree ordering")
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/reduction_cost.py --old {args.old} "
             f"--repeat {args.repeat}`: old = "
             f"commit {args.old}, new = this tree; the double pendulum's shell (ECSS-MITC3), cold cache, best of "
             f"{args.repeat}, SciPy SuperLU ({ordering}).", "",
             "| triangles | basis, modes | old (s) | new (s) | new / old | factorisations old, new | "
             "eigenvalues, max relative change | residual flexibility, relative change |",
             "|---:|---|---:|---:|---:|---|---:|---:|"]
    for scale in SCALES:
        for basis, modes in BASES:
            job = {"scale": scale, "basis": basis, "modes": modes}
            best = interleaved(trees, lambda tree, _: measure(tree, JOB, job, tempfile.mkdtemp()), args.repeat)
            old, new = best["old"], best["new"]
            w_old, w_new = np.array(old["omega2"]), np.array(new["omega2"])
            eig = float(np.max(np.abs(w_new - w_old) / np.abs(w_old)))
            res = abs(new["residual"] - old["residual"]) / old["residual"] if old["residual"] else 0.0
            lines.append(f"| {new['triangles']} | {basis}, {modes} | {old['seconds']:.2f} | {new['seconds']:.2f} | "
                         f"{new['seconds'] / old['seconds']:.2f} | {old['factorisations']}, {new['factorisations']} | "
                         f"{eig:.1e} | {res:.1e} |")
            print(lines[-1], flush=True)
    publish(lines, args.out, "The cost of a reduction: old and new")


if __name__ == "__main__":
    main()
