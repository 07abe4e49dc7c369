"""Strain-energy convergence study of the paper's Section 5 (Eq. 93).

For the clamped hyperboloid and the clamped and free cylinder at t/L = 1e-2,
1e-3 and 1e-4, computes e_e = sqrt(|E - E_ref| / E_ref) for MITC3,
ECSS-MITC3, DSG3 and NS-FEM at N = 4 ... 64 on regular and distorted meshes,
fits the slope R of log e_e against log h, and writes a Markdown report and
log-log PNGs.

The reference energy is a Richardson extrapolation of MITC3 and ECSS-MITC3 at
N = 64, 128, 256 on regular meshes (the observed order from the three
levels); the report gives both extrapolations and their spread.
Usage:  python benchmarks/convergence_study.py [--quick] [--out docs]
"""
from __future__ import annotations

import argparse
import json
from collections import Counter
import os
from itertools import product
from pathlib import Path

import numpy as np

from shellbody.analysis.static import solve_static
from shellbody.elements import get_element
from shellbody.elements.options import ElementOptions
from shellbody.material import Section
from shellbody.scene.loader import load_scene, shipped_scene

PROBLEMS = {"hyperboloid_clamped": "membrane", "cylinder_clamped": "membrane", "cylinder_free": "bending"}
THICKNESSES = (1e-2, 1e-3, 1e-4)
ELEMENTS = ("ecss-mitc3", "mitc3", "dsg3", "ns-fem", "mitc3+", "mitc3+-flat", "ecss-mitc3+")
DENSITIES = (4, 8, 16, 32, 64)
MESHES = {"regular": 0.0, "distorted": 0.25}
REFERENCE_DENSITIES = (64, 128, 256)
# Killed by the out-of-memory killer on the 24 GB benchmark machine (PARDISO grew past 24 GB
# on this, the worst-conditioned case); its reference then rests on MITC3 alone.
TOO_LARGE = {"cylinder_free|ecss-mitc3|256|0.0001|regular"}
MODEL = repr(ElementOptions().key())
# Energies cached before static solves refined on F^T F in extended precision carry up to 3.4e-5 of
# round-off at t/L = 1e-4 (docs/static_roundoff_results.md), so they are recomputed.
SOLVE = "F^T F refined in extended precision, Clapeyron's energy"


def model(element: str) -> str:
    """What a cached energy was computed with: one from another element model, formulation or static
    solve is recomputed."""
    return f"{MODEL}|{get_element(element).description}|{SOLVE}"


def strain_energy(problem: str, element: str, N: int, t: float, distortion: float, seed: int = 7) -> float:
    sc = load_scene(shipped_scene(problem), element=element, mesh_density=N,
                    mesh_options={"distortion": distortion, "seed": seed})
    body = next(iter(sc.bodies.values()))
    body.section = Section(body.section.material, t)
    return solve_static(sc).strain_energy


def richardson(e: list[float]) -> tuple[float, float]:
    """Extrapolated value and observed order from three levels with h halving."""
    d1, d2 = e[0] - e[1], e[1] - e[2]
    p = np.log2(d1 / d2) if d1 * d2 > 0 else np.nan
    return e[2] + d2 / (2**p - 1) if np.isfinite(p) else e[2], p


def compute(cache: Path, densities, ref_densities) -> dict:
    from tqdm import tqdm

    data = json.loads(cache.read_text()) if cache.exists() else {}
    jobs = [("study", p, el, N, t, m) for p, t, el, N, m in product(PROBLEMS, THICKNESSES, ELEMENTS, densities, MESHES)]
    jobs += [("reference", p, el, N, t, "regular") for p, t, el, N in
             product(PROBLEMS, THICKNESSES, ("mitc3", "ecss-mitc3"), ref_densities)]
    for kind, p, el, N, t, m in tqdm(jobs, desc="solves"):
        key = f"{p}|{el}|{N}|{t:g}|{m}"
        if data.get(key, {}).get("options") != model(el) and key not in TOO_LARGE:
            data[key] = {"energy": strain_energy(p, el, N, t, MESHES[m]), "options": model(el)}
            cache.write_text(json.dumps(data))
    return {k: v["energy"] for k, v in data.items()
            if isinstance(v, dict) and v.get("options") == model(k.split("|")[1])}


def analyse(data: dict, densities, ref_densities) -> dict:
    out = {}
    for p, t in product(PROBLEMS, THICKNESSES):
        keys = {el: [f"{p}|{el}|{N}|{t:g}|regular" for N in ref_densities] for el in ("mitc3", "ecss-mitc3")}
        refs = {el: richardson([data[k] for k in ks]) for el, ks in keys.items() if all(k in data for k in ks)}
        e_ref = float(np.mean([v[0] for v in refs.values()]))
        spread = abs(refs["mitc3"][0] - refs["ecss-mitc3"][0]) / e_ref if len(refs) == 2 else float("nan")
        entry = {"reference": e_ref, "extrapolations": refs, "spread": spread, "errors": {}, "slopes": {}}
        h = 1.0 / np.array(densities)
        for el, m in product(ELEMENTS, MESHES):
            e = np.array([data[f"{p}|{el}|{N}|{t:g}|{m}"] for N in densities])
            err = np.sqrt(np.abs(e - e_ref) / e_ref)
            entry["errors"][f"{el}|{m}"] = err.tolist()
            entry["slopes"][f"{el}|{m}"] = float(np.polyfit(np.log(h), np.log(err), 1)[0])
        out[f"{p}|{t:g}"] = entry
    return out


def plot(results: dict, densities, folder: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = dict(zip(ELEMENTS, ("C3", "C0", "C2", "C1", "C4", "C6", "C5")))
    files = []
    h = 1.0 / np.array(densities)
    for p in PROBLEMS:
        fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), sharey=True)
        for ax, t in zip(axes, THICKNESSES):
            r = results[f"{p}|{t:g}"]
            for el, m in product(ELEMENTS, MESHES):
                ax.loglog(h, r["errors"][f"{el}|{m}"], "-o" if m == "regular" else "--s", color=colours[el], ms=4,
                          label=f"{el} {m} (R={r['slopes'][f'{el}|{m}']:.2f})")
            if np.isfinite(r["spread"]):
                ax.axhline(np.sqrt(r["spread"]), color="0.5", lw=0.8, ls=":", label="reference uncertainty")
            ax.set_title(f"{p}, t/L = {t:g}")
            ax.set_xticks(h, [f"1/{N}" for N in densities])
            ax.minorticks_off()
            ax.set_xlabel("h")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=6.5)
        axes[0].set_ylabel("e_e = sqrt(|E - E_ref| / E_ref)")
        fig.tight_layout()
        path = folder / f"convergence_{p}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(path)
    return files


def report(results: dict, densities, ref_densities, figures: list[Path]) -> str:
    lines = [f"Machine: {os.cpu_count()} cores. Regenerate with `python benchmarks/convergence_study.py "
             f"--references {','.join(map(str, ref_densities))}`. Element model (ElementOptions: drilling, "
             f"shear stabilisation, nodal directors, strain transfer): {MODEL}.", ""]
    lines += ["## Reference energies", "",
              f"Richardson extrapolation of regular meshes at N = {', '.join(map(str, ref_densities))}; "
              "p is the observed order of the energy error. E_ref is the mean of the two extrapolations; "
              "their relative spread bounds how well E_ref is known, so an error e_e below sqrt(spread) "
              "(the last column but one) is not resolved by this reference.", "",
              "| problem | t/L | E_ref | MITC3 extrapolation (p) | ECSS extrapolation (p) | spread | "
              "e_e floor | scaled t^k E_ref |",
              "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for key, r in results.items():
        p, t = key.split("|")
        k = 1 if PROBLEMS[p] == "membrane" else 3
        ext = [f"{r['extrapolations'][el][0]:.6e} ({r['extrapolations'][el][1]:.2f})"
               if el in r["extrapolations"] else "not run (memory)" for el in ("mitc3", "ecss-mitc3")]
        lines.append(f"| {p} | {t} | {r['reference']:.6e} | {ext[0]} | {ext[1]} | "
                     f"{r['spread']:.1e} | {np.sqrt(r['spread']):.3f} | t^{k} E = {float(t) ** k * r['reference']:.5e} |")
    lines += ["", "## Error e_e and fitted slope R", ""]
    for key, r in results.items():
        p, t = key.split("|")
        lines += [f"### {p}, t/L = {t}", "",
                  "| element | mesh | " + " | ".join(f"N={N}" for N in densities) + " | R |",
                  "|---|---|" + "---:|" * (len(densities) + 1)]
        for el, m in product(ELEMENTS, MESHES):
            err = r["errors"][f"{el}|{m}"]
            lines.append(f"| {el} | {m} | " + " | ".join(f"{v:.3e}" for v in err) +
                         f" | {r['slopes'][f'{el}|{m}']:.2f} |")
        lines.append("")
    lines += ["## Does the paper's claim hold?", "",
              "Claim: ECSS-MITC3 has the smallest error at every N, and is less sensitive to thickness "
              "and to mesh distortion.", ""]
    for m in MESHES:
        lowest = sum(int(np.argmin([r["errors"][f"{el}|{m}"][i] for el in ELEMENTS]) == 0)
                     for r in results.values() for i in range(len(densities)))
        total = len(results) * len(densities)
        lines.append(f"- {m} meshes: ECSS-MITC3 has the lowest error in {lowest} of {total} (problem, t, N) cases.")
    for m in MESHES:
        wins = Counter(ELEMENTS[int(np.argmin([r["errors"][f"{el}|{m}"][i] for el in ELEMENTS]))]
                       for r in results.values() for i in range(len(densities)))
        lines.append(f"- {m} meshes, the lowest error by element: " +
                     ", ".join(f"{el} {wins[el]}" for el in ELEMENTS) + ".")
        curved = sum(int(r["errors"][f"mitc3+|{m}"][i] < r["errors"][f"mitc3+-flat|{m}"][i])
                     for r in results.values() for i in range(len(densities)))
        lines.append(f"- {m} meshes: the curved MITC3+ below mitc3+-flat in {curved} of "
                     f"{len(results) * len(densities)} cases.")
    for m in MESHES:
        for other in ELEMENTS[1:]:
            below = sum(int(r["errors"][f"ecss-mitc3|{m}"][i] < r["errors"][f"{other}|{m}"][i])
                        for r in results.values() for i in range(len(densities)))
            lines.append(f"- {m} meshes: ECSS-MITC3 below {other} in {below} of {len(results) * len(densities)} cases.")
    for key, r in results.items():
        losers = [f"N={N}" for i, N in enumerate(densities)
                  if np.argmin([r["errors"][f"{el}|regular"][i] for el in ELEMENTS]) != 0]
        if losers:
            best = {N: ELEMENTS[int(np.argmin([r["errors"][f"{el}|regular"][i] for el in ELEMENTS]))]
                    for i, N in enumerate(densities) if f"N={N}" in losers}
            lines.append(f"- {key.replace('|', ', t/L = ')}: not lowest (regular) at " +
                         ", ".join(f"N={N} ({el} is)" for N, el in best.items()))
    lines += ["", "Figures:", ""] + [f"![{f.stem}](figures/{f.name})" for f in figures]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="N up to 16, references from 16, 32, 64 (a smoke run)")
    ap.add_argument("--out", default="docs", help="folder for convergence_results.md and figures/")
    ap.add_argument("--cache", default="benchmarks/out/convergence_energies.json")
    ap.add_argument("--references", default=",".join(map(str, REFERENCE_DENSITIES)),
                    help="the three mesh densities of the Richardson reference")
    args = ap.parse_args()
    densities = DENSITIES[:3] if args.quick else DENSITIES
    ref_densities = (16, 32, 64) if args.quick else tuple(int(n) for n in args.references.split(","))
    cache = Path(args.cache)
    cache.parent.mkdir(parents=True, exist_ok=True)
    data = compute(cache, densities, ref_densities)
    results = analyse(data, densities, ref_densities)
    out = Path(args.out)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    figures = plot(results, densities, out / "figures")
    text = report(results, densities, ref_densities, figures)
    (out / "convergence_results.md").write_text("# Convergence study: results\n\n" + text)
    print(text)


if __name__ == "__main__":
    main()
