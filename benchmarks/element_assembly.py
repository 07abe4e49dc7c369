"""Stiffness assembly time of every element on one plate (best of --repeat, one process).

Usage:  python benchmarks/element_assembly.py [--N 100] [--repeat 3] [--out FILE]
"""
from __future__ import annotations

import argparse
import os
import time

from report import publish

from shellbody.assembly import ShellOperators
from shellbody.elements import ELEMENTS
from shellbody.material import Material, Section
from shellbody.mesh.generators import rectangular_plate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--N", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out")
    args = ap.parse_args()
    mesh = rectangular_plate(1.0, 1.0, args.N, args.N)
    section = Section(Material(2.1e11, 0.3), 0.01)
    lines = [f"Machine: {os.cpu_count()} cores. `python benchmarks/element_assembly.py --N {args.N}`: "
             f"{mesh.n_elements} triangles, best of {args.repeat}.", "",
             "| element | stiffness (s) | nonzeros |", "|---|---:|---:|"]
    for name, element in ELEMENTS.items():
        best, nnz = float("inf"), 0
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            K = ShellOperators.build(mesh, section, element).stiffness()
            best, nnz = min(best, time.perf_counter() - t0), K.nnz
        lines.append(f"| {name} | {best:.2f} | {nnz} |")
    publish(lines, args.out, "Element assembly")


if __name__ == "__main__":
    main()
