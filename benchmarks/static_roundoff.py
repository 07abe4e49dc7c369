"""How much of a thin shell's static result is round-off, old code against new in one run
(benchmarks/trees.py).

Thin shells are ill-conditioned (scaled condition numbers 1e12-1e15), so what a static solve
returns can depend on the sparse ordering, on how the stiffness was rounded and on how the energy
was summed.  Per case and tree, solved with SuperLU under both orderings (``SHELLBODY_ORDERING=mmd``
and ``metis``):

- the reported result (strain energy, or the roof's deflection) and its spread between the orderings;
- how far the reported energy is from |G u|^2 / 2 summed in extended precision, G the energy
  operator (K = G^T G): the energy of the displacement the solve returned;
- how far the solution is from that of an independent solve of the same F^T F y = b, through the
  augmented system [[I, F], [F^T, 0]], whose condition is about the square root of F^T F's
  (F the energy operator on the solved DOFs; the new tree's F and b, so the old tree's solution is
  compared with the same problem);
- the static solve's wall time (best of ``--repeat``) and whether it warned.

Usage:  python benchmarks/static_roundoff.py [--old COMMIT] [--repeat 1] [--out FILE]
"""
from __future__ import annotations

import importlib.util
import os
import tempfile
from pathlib import Path

from report import publish
from trees import interleaved, measure, old_and_new

OLD_COMMIT = "3bf7438"
HERE = Path(__file__).resolve().parent
# (scene, element, N, thickness or None for the scene's, thickness scale of the roof with its load x scale^3)
CASES = (("cylinder_free", "mitc3", 32, 1e-4, None), ("cylinder_free", "ecss-mitc3", 32, 1e-4, None),
         ("cylinder_free", "ecss-mitc3", 32, 1e-3, None),
         ("cylinder_free", "mitc3", 64, 1e-4, None), ("cylinder_free", "ecss-mitc3", 64, 1e-4, None),
         ("cylinder_free", "mitc3", 128, 1e-4, None), ("cylinder_free", "ecss-mitc3", 128, 1e-4, None),
         ("scordelis_lo", "ecss-mitc3", 16, None, 1e-5), ("scordelis_lo", "ecss-mitc3", 16, None, 1e-6),
         ("scordelis_lo", "ecss-mitc3", 224, None, None))

# The augmented system's sparse LU grows faster than the solve's (2 s at N = 32, 84 s at 64): above
# this density it is skipped.
INDEPENDENT_MAX_N = 32

JOB = r'''
import json, sys, time, warnings
from pathlib import Path
import numpy as np
import shellbody.analysis.static as static
from shellbody.material import Section
from shellbody.scene.loader import load_scene, shipped_scene
job = json.loads(sys.argv[1])
scene = shipped_scene(job["scene"])
if job["scale"]:
    s = job["scale"]
    text = scene.read_text().replace("thickness = 0.25", f"thickness = {0.25 * s:g}")
    scene = Path(job["folder"]) / f"thin_{s:g}.toml"
    scene.write_text(text.replace("value = [0.0, 0.0, -90.0]", f"value = [0.0, 0.0, {-90.0 * s ** 3:g}]"))
sc = load_scene(scene, element=job["element"], mesh_density=job["N"])
body = next(iter(sc.bodies.values()))
if job["thickness"]:
    body.section = Section(body.section.material, job["thickness"])
solved = {}
plain = static.solve_symmetric
def recorded(A, b, *args, **kwargs):
    solved["y"] = plain(A, b, *args, **kwargs)
    return solved["y"]
static.solve_symmetric = recorded
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    start = time.perf_counter()
    result = static.solve_static(sc)
    seconds = time.perf_counter() - start
solution = result.bodies[body.name]
G = solution.operators.energy_operator(director_spring=False).astype(np.longdouble)
strains = G @ solution.displacement.astype(np.longdouble)
value = result.probes["deflection"] if "deflection" in result.probes else result.strain_energy
np.save(job["y"], solved["y"])
print(json.dumps({"seconds": seconds, "value": float(value), "energy": result.strain_energy,
                  "energy_of_u": float(0.5 * strains @ strains), "warned": len(caught)}))
'''

# The new tree's F and b of the same case, and the augmented solve of F^T F y = b.
INDEPENDENT = r'''
import json, sys
import numpy as np
import shellbody.analysis.static as static
from pathlib import Path
from shellbody.material import Section
from shellbody.scene.loader import load_scene, shipped_scene
job = json.loads(sys.argv[1])
scene = Path(job["folder"]) / f"thin_{job['scale']:g}.toml" if job["scale"] else shipped_scene(job["scene"])
sc = load_scene(scene, element=job["element"], mesh_density=job["N"])
body = next(iter(sc.bodies.values()))
if job["thickness"]:
    body.section = Section(body.section.material, job["thickness"])
seen = {}
def recorded(A, b, what, nodes=None, root=None):
    seen.update(F=root, b=b)
    return np.zeros(A.shape[0])
static.solve_symmetric = recorded
static.solve_static(sc)
sys.path.insert(0, job["benchmarks"])
from independent_solve import augmented_solve
y = augmented_solve(seen["F"], seen["b"])
out = {}
for name in job["solutions"]:
    x = np.load(name)
    out[name] = float(np.abs(x - y).max() / np.abs(y).max())
print(json.dumps(out))
'''


def case_label(scene: str, element: str, N: int, thickness: float | None, scale: float | None) -> str:
    if scene == "cylinder_free":
        return f"free cylinder t/L = {thickness:g}, {element}, N = {N}"
    return f"Scordelis-Lo{f' x {scale:g} thick' if scale else ''}, {element}, N = {N}"


def main() -> None:
    args, trees = old_and_new(__doc__, OLD_COMMIT, 1)
    if not importlib.util.find_spec("pymetis"):
        raise SystemExit("static_roundoff.py compares the two orderings: install pymetis (the 'test' extra)")
    folder = tempfile.mkdtemp()
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/static_roundoff.py --old {args.old} "
             f"--repeat {args.repeat}`: old = commit {args.old}, new = this tree; SciPy SuperLU, "
             "`mmd` and `metis` orderings. 'value': the strain energy, or the roof's deflection; 'energy "
             "gap': |E / E_u - 1|, E_u = |G u|^2 / 2 in extended precision; 'from independent': max |y - y_ind| "
             "/ max |y_ind|, y_ind the augmented solve of the new tree's F^T F y = b.", "",
             "| case | tree | value, mmd | value, metis | spread | energy gap (mmd) | from independent (mmd, metis) | "
             "time (s) | warned |", "|---|---|---:|---:|---:|---:|---|---:|---|"]
    for scene, element, N, thickness, scale in CASES:
        job = {"scene": scene, "element": element, "N": N, "thickness": thickness, "scale": scale, "folder": folder}
        results = {}
        for ordering in ("mmd", "metis"):
            def run(tree, name):
                y = os.path.join(folder, f"y_{name}_{ordering}.npy")
                return measure(tree, JOB, {**job, "y": y}, tempfile.mkdtemp(), SHELLBODY_ORDERING=ordering)
            results[ordering] = interleaved(trees, run, args.repeat)
        names = [os.path.join(folder, f"y_{t}_{o}.npy") for t in trees for o in ("mmd", "metis")]
        distance = measure(trees["new"], INDEPENDENT, {**job, "solutions": names, "benchmarks": str(HERE)},
                           tempfile.mkdtemp()) \
            if N <= INDEPENDENT_MAX_N else dict.fromkeys(names, float("nan"))
        for tree in trees:
            mmd, metis = results["mmd"][tree], results["metis"][tree]
            spread = abs(mmd["value"] - metis["value"]) / abs(metis["value"])
            gap = abs(mmd["energy"] / mmd["energy_of_u"] - 1)
            far = ", ".join(f"{distance[os.path.join(folder, f'y_{tree}_{o}.npy')]:.1e}" for o in ("mmd", "metis"))
            lines.append(f"| {case_label(scene, element, N, thickness, scale)} | {tree} | {mmd['value']:.10g} | "
                         f"{metis['value']:.10g} | {spread:.1e} | {gap:.1e} | {far} | "
                         f"{min(mmd['seconds'], metis['seconds']):.2f} | "
                         f"{'yes' if mmd['warned'] or metis['warned'] else 'no'} |")
            print(lines[-1], flush=True)
    publish(lines, args.out, "Round-off in thin shells' static results: old and new")


if __name__ == "__main__":
    main()
