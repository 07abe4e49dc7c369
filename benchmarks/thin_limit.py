"""Where each element stops converging as the shell thins, on a fixed mesh.

The free cylinder of the convergence study is bending-dominated: with the load fixed, its strain
energy grows as t^-3, so t^3 E(t) tends to a constant (the Kirchhoff limit).  For each element,
t^3 E at N = 16 over the same quantity of the locking-free reference (the mean of MITC3 and
ECSS-MITC3 at N = 64, t/L = 1e-4) shows when the element locks (the ratio falls) or grows too
soft (it rises).  Usage:  python benchmarks/thin_limit.py [--N 16] [--out FILE]
"""
from __future__ import annotations

import argparse
import os

from convergence_study import ELEMENTS, strain_energy
from report import publish, table

from shellbody.errors import ShellbodyError

PROBLEM = "cylinder_free"
THICKNESSES = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
REFERENCE = (64, 1e-4)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--N", type=int, default=16)
    ap.add_argument("--out")
    args = ap.parse_args()
    N_ref, t_ref = REFERENCE
    reference = sum(strain_energy(PROBLEM, el, N_ref, t_ref, 0.0) for el in ("mitc3", "ecss-mitc3")) / 2 * t_ref**3
    rows = []
    for el in ELEMENTS:
        cells = []
        for t in THICKNESSES:
            try:
                cells.append(f"{strain_energy(PROBLEM, el, args.N, t, 0.0) * t**3 / reference:.3f}")
            except ShellbodyError:   # the static solve refuses a matrix too ill-conditioned to trust
                cells.append("refused")
        rows.append([el, *cells])
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/thin_limit.py --N {args.N}`: {PROBLEM}, regular "
             f"mesh N = {args.N}, t^3 E(t) over that of the reference (mean of MITC3 and ECSS-MITC3 at N = {N_ref}, "
             f"t/L = {t_ref:g}); 1 is converged, below 1 locks, above 1 is too soft; 'refused': the static solve "
             "refused the stiffness as too ill-conditioned (scaled condition number above 1e15).", "",
             *table(["element", *(f"t/L = {t:g}" for t in THICKNESSES)], rows)]
    publish(lines, args.out, "Thin limit: results")


if __name__ == "__main__":
    main()
