"""Can the calibration find parameters it was not told? Recovery from DEM-made targets.

For each known point (mu_r, mu_s): run the draw-down scene there, take its four criteria as the
lab targets with realistic scatter (the seed's lab standard deviations: 1.0 deg for beta_DD,
1.1 deg for phi_DD, and for the masses the seed's relative scatter, 0.4/57.1 of m_DD and
0.5/3.5 of mdot_DD), then calibrate from scratch (GP strategy, budget 15, two workers) and report
how many DEM runs it took until all four criteria were within the scatter, and how far the
recovered parameters lie from the truth. Search runs use the truth run's packing seed (common
random numbers); the truth's own criteria are therefore exactly reproducible at the truth, and
the replicate noise shows how that compares with the scatter.

    python benchmarks/calibration_recovery.py                       # the quick scene, three points
    python benchmarks/calibration_recovery.py --scene-options '{"quick": true, "t_max": 10}'

Prints a table and writes docs-ready Markdown and JSON to --out. Never asserts.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

from demcal.scenes.drawdown import LAB_SCATTER as SEED_STD

POINTS = [(0.0004, 0.5), (0.0010, 0.7), (0.0016, 0.9)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene-options", type=json.loads, default={"quick": True})
    ap.add_argument("--budget", type=int, default=15)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--points", type=json.loads, default=POINTS, help="JSON list of [mu_r, mu_s]")
    ap.add_argument("--out", type=Path, default=Path("out/calibration_recovery"))
    args = ap.parse_args()

    from demcal.calibrate import calibrate
    from demcal.calibrate.trials import TrialSpec, run_trial

    args.out.mkdir(parents=True, exist_ok=True)
    names = list(SEED_STD)
    rows = []
    for k, (mu_r, mu_s) in enumerate(args.points):
        t0 = time.perf_counter()
        truth = run_trial(TrialSpec(-1, "truth", "drawdown", dict(args.scene_options), {"mu_r": mu_r, "mu_s": mu_s}, args.seed, None,
                                    tuple(names), tuple(names)))
        if not truth.ok:
            print(f"truth run at ({mu_r}, {mu_s}) failed: {truth.error}")
            continue
        targets = {}
        for c, (kind, s) in SEED_STD.items():
            v = truth.criteria[c]
            targets[c] = {"mean": v, "std": s if kind == "abs" else abs(v) * s}
        cfg = {
            "scene": "drawdown",
            "scene_options": dict(args.scene_options),
            "parameters": {"mu_r": {"min": 0.0, "max": 0.002, "resolution": 0.0001}, "mu_s": {"min": 0.3, "max": 1.0, "resolution": 0.05}},
            "targets": targets,
            "budget": args.budget,
            "replicates": 0,
            "seed": args.seed,
            "executor": {"kind": "local", "workers": args.workers},
        }
        print(f"\n=== point {k + 1}: truth mu_r = {mu_r}, mu_s = {mu_s}; targets "
              + ", ".join(f"{c} {t['mean']:.4g} ± {t['std']:.3g}" for c, t in targets.items()), flush=True)
        res = calibrate(cfg, args.out / f"point{k + 1}", progress=True)
        rows.append({
            "truth_mu_r": mu_r, "truth_mu_s": mu_s, "runs": res.runs, "runs_to_within": res.runs_to_within,
            "within": res.within_scatter, "found_mu_r": res.best_params.get("mu_r"), "found_mu_s": res.best_params.get("mu_s"),
            "err_mu_r": abs(res.best_params.get("mu_r", math.nan) - mu_r), "err_mu_s": abs(res.best_params.get("mu_s", math.nan) - mu_s),
            "region_points": res.acceptable_region.get("points"), "region_extent": res.acceptable_region.get("extent"),
            "truth_wall_s": truth.wall_time_s, "total_wall_s": time.perf_counter() - t0, "targets": targets,
        })
    lines = ["| truth (μ_r, μ_s) | runs to within scatter | runs used | found (μ_r, μ_s) | |Δμ_r| | |Δμ_s| | acceptable region (grid points; μ_r range; μ_s range) | wall min |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ext = r["region_extent"] or {}
        er = ext.get("mu_r", (math.nan, math.nan))
        es = ext.get("mu_s", (math.nan, math.nan))
        lines.append(f"| ({r['truth_mu_r']}, {r['truth_mu_s']}) | {r['runs_to_within'] or 'not reached'} | {r['runs']} | "
                     f"({r['found_mu_r']:.4g}, {r['found_mu_s']:.3g}) | {r['err_mu_r']:.4g} | {r['err_mu_s']:.3g} | "
                     f"{r['region_points']}; {er[0]:.4g}–{er[1]:.4g}; {es[0]:.3g}–{es[1]:.3g} | {r['total_wall_s'] / 60:.1f} |")
    text = "\n".join(lines)
    print("\n" + text)
    (args.out / "recovery.md").write_text(text + "\n")
    (args.out / "recovery.json").write_text(json.dumps(rows, indent=1, default=float))


if __name__ == "__main__":
    main()
