"""Heap angle and residual kinetic energy against mu_r for every rolling model.

A small poured heap (``demcal.scenes.poured_heap``) per model and mu_r, the comparison the seed
paper makes in its Figures 7 and 8 (C against C-modified at equal mu_r). Prints a table, writes
it as Markdown and CSV, and plots angle and residual energy against mu_r (PNG, if matplotlib is
installed). Never asserts on anything: the tests do that.

    python benchmarks/rolling_models.py --n 600 --out out/rolling
"""

from __future__ import annotations

import argparse
import csv
import time
import warnings
from pathlib import Path

import demcal
from demcal.scenes.poured_heap import poured_heap

#: mu_r values per model. B's mu_r is in s/m (viscous), the others are dimensionless.
SWEEP = {
    "none": [0.0],
    "A": [0.02, 0.05, 0.1, 0.2],
    "B": [0.1, 0.5, 1.0],
    "C": [0.02, 0.05, 0.1, 0.2],
    "C-modified": [0.02, 0.05, 0.1, 0.2],
    "D": [0.02, 0.05, 0.1, 0.2],
    "E": [0.02, 0.05, 0.1, 0.2],
    "F": [0.02, 0.05, 0.1, 0.2],
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=600, help="particles per heap")
    ap.add_argument("--models", nargs="+", default=list(SWEEP), choices=list(SWEEP))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sliding-friction", type=float, default=0.5)
    ap.add_argument("--out", type=Path, default=Path("out/rolling"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    warnings.simplefilter("ignore", demcal.TimeStepWarning)
    rows = []
    head = f"{'model':<11} {'mu_r':>6} {'angle':>7} {'height mm':>9} {'fit R2':>6} {'KE end J':>9} {'KE end/pour':>11} {'median v':>9} {'wall s':>7}"
    print(head)
    print("-" * len(head))
    for key in args.models:
        for mu in SWEEP[key]:
            model = None if key == "none" else demcal.rolling.model(key, mu_r=mu)
            t0 = time.perf_counter()
            r = poured_heap(model, n=args.n, seed=args.seed, sliding_friction=args.sliding_friction)
            pour_end = max(e for t, e in r.energy_history[: len(r.energy_history) // 2])
            row = dict(model=key, mu_r=mu, angle_deg=r.angle_deg, height_mm=1e3 * r.height, fit_r2=r.fit_r2,
                       ke_end=r.kinetic_energy, ke_ratio=r.kinetic_energy / pour_end, median_speed=r.median_speed, wall_s=time.perf_counter() - t0)
            rows.append(row)
            print(f"{key:<11} {mu:>6.3g} {r.angle_deg:>7.2f} {row['height_mm']:>9.2f} {r.fit_r2:>6.3f} {r.kinetic_energy:>9.2e} "
                  f"{row['ke_ratio']:>11.2e} {r.median_speed:>9.1e} {row['wall_s']:>7.1f}", flush=True)
    with open(args.out / "rolling_models.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    with open(args.out / "rolling_models.md", "w") as f:
        f.write("| model | mu_r | heap angle (deg) | height (mm) | fit R2 | KE end (J) | KE end / peak KE | median speed (m/s) |\n|---|---|---|---|---|---|---|---|\n")
        for r in rows:
            f.write(f"| {r['model']} | {r['mu_r']:g} | {r['angle_deg']:.2f} | {r['height_mm']:.2f} | {r['fit_r2']:.3f} | {r['ke_end']:.2e} | {r['ke_ratio']:.2e} | {r['median_speed']:.1e} |\n")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: no plot")
        return
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for key in args.models:
        if key in ("none", "B"):
            continue
        pts = [r for r in rows if r["model"] == key]
        a1.plot([r["mu_r"] for r in pts], [r["angle_deg"] for r in pts], "o-", label=key)
        a2.semilogy([r["mu_r"] for r in pts], [r["median_speed"] for r in pts], "o-", label=key)
    a1.set_xlabel("mu_r")
    a1.set_ylabel("heap angle (deg)")
    a1.set_title(f"poured heap, {args.n} spheres, mu_s = {args.sliding_friction}")
    a2.set_xlabel("mu_r")
    a2.set_ylabel("median particle speed after settling (m/s)")
    a1.legend()
    a2.legend()
    fig.tight_layout()
    fig.savefig(args.out / "rolling_models.png", dpi=120)
    print(f"wrote {args.out / 'rolling_models.png'}")


if __name__ == "__main__":
    main()
