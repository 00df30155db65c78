"""The seed's Table 3 rows on demcal's draw-down, one factor at a time (docs/drawdown.md).

Each case is a reading (rig, μ_r unit, normal model, density) and a Table 3 row (μ_r; μ_s) with
a packing seed. Cases run in parallel worker processes (one engine thread each: two single-thread
runs use two cores better than one two-thread run), each writing ``criteria.json``,
``drawdown.png`` and ``mass_flow.csv`` to ``OUT/<reading>/<row>/seed<k>/``; a case already
finished there is not run again, so the study resumes. ``--summary`` prints the table of means
and spreads next to the seed's simulation and the lab, with the agreement test of the issue:
a cell agrees when our mean lies within 2 sqrt(σ_seed² + σ_ours²/3) of the seed's.

    python benchmarks/drawdown_table3.py --out docs/results/table3 --readings seed-length \\
        magdeburg-closed-length --rows 1 2 3 --seeds 0 --workers 2
    python benchmarks/drawdown_table3.py --out docs/results/table3 --summary

Never asserts: it prints figures.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

#: The seed's Table 3 rows: (μ_r as printed, μ_s), its simulated criteria (mean, sd) and the lab.
ROWS = {1: (0.0, 0.50), 2: (0.0003, 0.65), 3: (0.0007, 0.75)}
SEED_SIM = {
    "beta_dd_deg": {1: (22.6, 0.4), 2: (25.7, 0.9), 3: (28.6, 0.8)},
    "phi_dd_deg": {1: (16.6, 0.7), 2: (20.4, 2.6), 3: (36.8, 0.6)},
    "m_dd_kg": {1: (67.6, 0.5), 2: (59.3, 0.6), 3: (55.6, 1.1)},
    "mdot_dd_kg_s": {1: (4.5, 0.8), 2: (4.0, 0.8), 3: (3.1, 1.0)},
}
LAB = {"beta_dd_deg": (28.5, 1.0), "phi_dd_deg": (35.5, 1.1), "m_dd_kg": (57.1, 0.4), "mdot_dd_kg_s": (3.5, 0.5)}

#: The readings: DrawDown keywords (μ_r and μ_s come from the row).
READINGS: dict[str, dict[str, Any]] = {
    "seed-ratio": dict(rig="seed"),
    "seed-length": dict(rig="seed", mu_r_unit="m"),
    "magdeburg-length": dict(rig="magdeburg", mu_r_unit="m"),
    "magdeburg-closed-length": dict(rig="magdeburg-closed", mu_r_unit="m"),
    "seed-filled-length": dict(rig="seed-filled", mu_r_unit="m"),
    "seed-length-rho3800": dict(rig="seed", mu_r_unit="m", density=3800.0),
    # The fill shortcuts (docs/drawdown.md, "Filling"): poured instead of rained; poured with the
    # friction of row 2 whatever the row, the bed cached per packing seed and reused by every row
    # (the row's friction then, and a 0.5 s re-settle).
    "seed-length-pour": dict(rig="seed", mu_r_unit="m", fill="pour"),
    # Poured three times as fast (each pellet lands at about 1.6 m/s instead of 0.8 m/s).
    "seed-length-pour-fast": dict(rig="seed", mu_r_unit="m", fill="pour", fill_speed=1.5),
    # The pour timed by each layer's fall at 1.5 m/s (the `stream` fill).
    "seed-length-stream": dict(rig="seed", mu_r_unit="m", fill="stream"),
    # The bed placed at rest by sequential deposition with rolling, then settled (`deposit`).
    "seed-length-deposit": dict(rig="seed", mu_r_unit="m", fill="deposit"),
    "seed-length-cached": dict(rig="seed", mu_r_unit="m", fill="pour", fill_mu_s=0.65, fill_mu_r=0.0003, bed_cache=True),
    # The study's remaining factors, one at a time against `seed-length-deposit` (the deposit
    # makes a seed-sized run a few minutes): Hooke's linear spring (its stiffness matched to
    # Hertz's peak overlap at 2 m/s), a pellet's density, and the other rigs.
    "seed-length-deposit-hooke": dict(rig="seed", mu_r_unit="m", fill="deposit", normal="hooke"),
    "seed-length-deposit-rho3800": dict(rig="seed", mu_r_unit="m", fill="deposit", density=3800.0),
    "seed-filled-length-deposit": dict(rig="seed-filled", mu_r_unit="m", fill="deposit"),
    "magdeburg-length-deposit": dict(rig="magdeburg", mu_r_unit="m", fill="deposit"),
    # Speed against error at seed size: the time step 1.5 and 2 times the scene's 1.7e-4 s
    # (docs/speed_vs_error.md measured it on the quick scene only).
    "seed-length-deposit-dt1.5x": dict(rig="seed", mu_r_unit="m", fill="deposit", dt=2.55e-4),
    "seed-length-deposit-dt2x": dict(rig="seed", mu_r_unit="m", fill="deposit", dt=3.4e-4),
}


def case_dir(out: Path, reading: str, row: int, seed: int, scale: float) -> Path:
    tag = "" if scale == 1.0 else f"_scale{scale:g}"
    return out / f"{reading}{tag}" / f"row{row}" / f"seed{seed}"


def run_case(reading: str, row: int, seed: int, scale: float, out: str) -> dict[str, Any]:
    from demcal.scenes import DrawDown

    warnings.simplefilter("ignore")
    mu_r, mu_s = ROWS[row]
    where = case_dir(Path(out), reading, row, seed, scale)
    kw = dict(READINGS[reading])
    if kw.get("bed_cache"):
        kw["bed_cache"] = Path(out) / "beds"
    scene = DrawDown(mu_r=mu_r, mu_s=mu_s, seed=seed, threads=1, scale=scale, **kw)
    t0 = time.perf_counter()
    result = scene.run(progress=False)
    scene.write(result, where)
    crit = result.criteria()
    crit["command_wall_s"] = time.perf_counter() - t0
    (where / "criteria.json").write_text(json.dumps(crit, indent=2, default=float))
    return {"reading": reading, "row": row, "seed": seed, "dir": str(where), **{k: crit[k] for k in (
        "beta_dd_deg", "phi_dd_deg", "m_dd_kg", "mdot_dd_kg_s", "mdot_2s_kg_s", "falling_mass_kg", "beta_geometry_bound", "wall_time_s")}}


BIAS_KEYS = ("beta_dd_deg", "phi_dd_deg", "m_dd_kg", "mdot_2s_kg_s", "falling_mass_kg")


def bias(out: Path, base: str) -> str:
    """Each reading's mean minus the `base` reading's, per row and criterion, next to the
    replicate spread (the pooled standard deviation of one packing, from both readings' seeds):
    a shortcut's bias is inside the spread when |difference| <= the pooled sd."""
    def runs(name: str, row: int) -> list[dict[str, Any]]:
        return [json.loads(f.read_text()) for f in sorted((out / name / f"row{row}").glob("seed*/criteria.json"))]

    lines = [f"Bias against `{base}` (difference of means; pooled replicate sd in brackets; * outside it):", "",
             "| reading | row | n | " + " | ".join(BIAS_KEYS) + " | fill + settle (simulated s) | wall time |", "|---" * (len(BIAS_KEYS) + 5) + "|"]
    names = sorted(p.name for p in out.iterdir() if p.is_dir() and p.name != base and any((p / f"row{r}").exists() for r in (1, 2, 3)))
    for name in [base] + [n for n in names if n != base]:
        for row in (1, 2, 3):
            a, b = runs(name, row), runs(base, row)
            if not a or not b:
                continue
            cells = []
            for k in BIAS_KEYS:
                va, vb = [r[k] for r in a], [r[k] for r in b]
                dof = len(va) + len(vb) - 2
                pooled = math.sqrt(((len(va) - 1) * (statistics.variance(va) if len(va) > 1 else 0) +
                                    (len(vb) - 1) * (statistics.variance(vb) if len(vb) > 1 else 0)) / dof) if dof > 0 else math.nan
                if name == base:
                    cells.append(f"{statistics.fmean(va):.2f} ({pooled:.2f})")
                    continue
                d = statistics.fmean(va) - statistics.fmean(vb)
                cells.append(f"{d:+.2f} ({pooled:.2f}){'*' if math.isfinite(pooled) and abs(d) > pooled else ''}")
            fill = statistics.fmean([r.get("fill_time_s", math.nan) for r in a])
            wall = statistics.fmean([r["wall_time_s"] for r in a])
            lines.append(f"| {name}{' (means)' if name == base else ''} | {row} | {len(a)} | " + " | ".join(cells) + f" | {fill:.2f} | {wall:.0f} s |")
    return "\n".join(lines)


def summary(out: Path) -> str:
    """The table of every finished reading: means ± spreads of the packings next to the seed."""
    lines = ["| reading | row (μ_r; μ_s) | n | β_DD ours / seed | φ_DD ours / seed | m_DD ours / seed | ṁ_DD slope / first 2 s / falling kg | "
             "β bound | wall time |", "|---|---|---|---|---|---|---|---|---|"]
    score: dict[str, list[int]] = {}
    for rdir in sorted(p for p in out.iterdir() if p.is_dir()):
        for row in (1, 2, 3):
            runs = [json.loads(f.read_text()) for f in sorted((rdir / f"row{row}").glob("seed*/criteria.json"))]
            if not runs:
                continue
            cells = []
            for k in ("beta_dd_deg", "phi_dd_deg", "m_dd_kg"):
                vals = [r[k] for r in runs]
                mean = statistics.fmean(vals)
                sd = statistics.stdev(vals) if len(vals) > 1 else math.nan
                s_mean, s_sd = SEED_SIM[k][row]
                tol = 2 * math.sqrt(s_sd**2 + (sd if math.isfinite(sd) else 0.0) ** 2 / 3)
                ok = abs(mean - s_mean) <= tol
                score.setdefault(rdir.name, [0, 0])
                score[rdir.name][0] += int(ok)
                score[rdir.name][1] += 1
                spread = f" ± {sd:.1f}" if math.isfinite(sd) else ""
                cells.append(f"{mean:.1f}{spread} / {s_mean} {'✓' if ok else '✗'}")
            flows = " / ".join(f"{statistics.fmean([r[k] for r in runs]):.1f}" for k in ("mdot_dd_kg_s", "mdot_2s_kg_s", "falling_mass_kg"))
            bound = sum(bool(r.get("beta_geometry_bound")) for r in runs)
            wall = statistics.fmean([r["wall_time_s"] for r in runs])
            mu_r, mu_s = ROWS[row]
            lines.append(f"| {rdir.name} | {row} ({mu_r}; {mu_s}) | {len(runs)} | {cells[0]} | {cells[1]} | {cells[2]} | {flows} | "
                         f"{bound}/{len(runs)} | {wall / 60:.1f} min |")
    lines.append("")
    lines.append("Agreeing cells of β, φ, m_DD per reading: " + ", ".join(f"{k} {a}/{b}" for k, (a, b) in score.items()))
    lines.append(f"Lab: β {LAB['beta_dd_deg']}, φ {LAB['phi_dd_deg']}, m_DD {LAB['m_dd_kg']}, ṁ_DD {LAB['mdot_dd_kg_s']} (mean, sd).")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="out/table3")
    ap.add_argument("--readings", nargs="+", default=["seed-length"], choices=sorted(READINGS))
    ap.add_argument("--rows", nargs="+", type=int, default=[1, 2, 3], choices=[1, 2, 3])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0])
    ap.add_argument("--scale", type=float, default=1.0, help="screen at a reduced scale (the geometry flag says whether the heap is free)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--summary", action="store_true", help="print the table of what has finished and stop")
    ap.add_argument("--bias", metavar="BASE", help="print each reading's difference from the reading BASE (a folder under --out) and stop")
    args = ap.parse_args(argv)
    out = Path(args.out)
    if args.summary:
        print(summary(out))
        return 0
    if args.bias:
        print(bias(out, args.bias))
        return 0
    cases = [(r, row, s) for r in args.readings for row in args.rows for s in args.seeds
             if not (case_dir(out, r, row, s, args.scale) / "criteria.json").exists()]
    print(f"{len(cases)} case(s) to run", flush=True)
    with ProcessPoolExecutor(args.workers) as pool:
        futs = {pool.submit(run_case, r, row, s, args.scale, str(out)): (r, row, s) for r, row, s in cases}
        for f in as_completed(futs):
            try:
                print(json.dumps(f.result(), default=float), flush=True)
            except Exception as e:  # one failed case does not stop the study
                print(f"{futs[f]} failed: {type(e).__name__}: {e}", file=sys.stderr, flush=True)
    print(summary(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
