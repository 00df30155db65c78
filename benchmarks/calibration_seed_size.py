"""A draw-down calibration from nothing against targets made at a known truth (issue: a
seed-sized calibration in one hour on two cores).

For each truth (μ_r as a length, μ_s):

1. **Targets**: three packings (seeds 100, 101, 102) at the truth, each a full run: the bed rained
   in with the truth's own friction, no shortcut, so the shortcuts the calibration takes are judged
   against the physics they stand in for. Each criterion's target is the mean of the three, its
   sd their spread, floored at the seed's lab scatter (``demcal.scenes.drawdown.LAB_SCATTER``).
   Target runs are not counted in the calibration's time. ``--target-fill deposit`` fills the
   target beds by deposition instead (still in place, at the truth's friction; 3-4x faster): the
   calibration is then judged against the deposited physics, and the deposit's bias against rain
   is the separate table of docs/drawdown.md. Results go to ``OUT/truth<i>-targets-deposit``.
2. **Calibration**: ``demcal.calibrate`` from nothing, two workers, the poured fill with the bed
   cached per packing seed (the fill's friction fixed at the box's middle, each trial's applied
   after loading, then 0.5 s of re-settling), the early noise replicates and the final ones.
3. **Report**: wall time; the full-size-equivalent runs (every trial's and replicate's particle
   steps, a cached bed's fill not counted for the trials that loaded it but counted once when
   built, over one target run's particle steps; at ``--scale`` below 1 the unit is a target run
   at that scale, filled as the targets were); the best point against the truth in resolution steps; whether the truth lies
   in the reported acceptable region and the region's share of the box.

    python benchmarks/calibration_seed_size.py --out out/calib_seed                  # seed size
    python benchmarks/calibration_seed_size.py --out out/calib_quick --scale 0.4     # screening

Finished target runs and calibrations are read back, so the benchmark resumes. Never asserts: it
prints figures (a markdown table, also written to ``OUT/summary.md``).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
import sys
import time
import warnings
from pathlib import Path
from typing import Any

#: Truths (μ_r in m, μ_s): the seed's calibrated row, its second row, and one between.
TRUTHS = [(0.0007, 0.75), (0.0003, 0.65), (0.0005, 0.55)]
CRITERIA = ("beta_dd_deg", "phi_dd_deg", "m_dd_kg", "mdot_2s_kg_s")
PARAMETERS = {"mu_r": {"min": 0.0, "max": 0.001, "resolution": 0.0001}, "mu_s": {"min": 0.4, "max": 0.9, "resolution": 0.05}}
TARGET_SEEDS = (100, 101, 102)


def _scene(scale: float) -> dict[str, Any]:
    return {"rig": "seed", "convention": "seed", "scale": scale}


def target_run(mu_r: float, mu_s: float, seed: int, scale: float, where: str, fill: str = "rain", threads: int = 1) -> dict[str, Any]:
    """One lab stand-in: a full run at the truth (its bed filled in place with the truth's friction)."""
    from demcal.scenes import DrawDown

    path = Path(where)
    if (path / "criteria.json").exists():
        crit: dict[str, Any] = json.loads((path / "criteria.json").read_text())
        return crit
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = DrawDown(mu_r=mu_r, mu_s=mu_s, seed=seed, threads=threads, fill=fill, **_scene(scale))
        res = scene.run(progress=False)
    path.mkdir(parents=True, exist_ok=True)
    crit = res.criteria()
    crit["particle_steps"] = res.n_particles * round(res.simulated_time_s / scene.params.dt)
    (path / "criteria.json").write_text(json.dumps(crit, indent=2, default=float))
    return crit


def targets_for(runs: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    from demcal.scenes.drawdown import LAB_SCATTER

    out = {}
    for k in CRITERIA:
        vals = [r[k] for r in runs]
        mean = statistics.fmean(vals)
        kind, v = LAB_SCATTER.get(k, LAB_SCATTER["mdot_dd_kg_s"]) if k != "mdot_2s_kg_s" else LAB_SCATTER["mdot_dd_kg_s"]
        floor = v if kind == "abs" else v * abs(mean)
        out[k] = {"mean": mean, "std": max(statistics.stdev(vals), floor)}
    return out


def trial_steps(row: dict[str, str], dt: float) -> float:
    """Particle steps a trial computed: a bed loaded from the cache was not filled here."""
    n, t = float(row["n_particles"]) if row.get("n_particles") else math.nan, float(row["simulated_time_s"])
    fill = float(row["fill_time_s"]) if row.get("bed_from_cache") in ("1.0", "True", "1") else 0.0
    return n * (t - fill) / dt


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="out/calib_seed")
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--truths", nargs="+", type=int, default=[0, 1, 2], help="indices into TRUTHS")
    ap.add_argument("--budget", type=int, default=15)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--fill", default="deposit", choices=["pour", "stream", "deposit"],
                    help="the trials' fill on their cached beds; deposit is the fastest")
    ap.add_argument("--target-fill", default="rain", choices=["rain", "pour", "stream", "deposit"],
                    help="the target runs' fill, in place at the truth's friction (rain: the reference physics; "
                         "deposit: 3-4x faster, its bias against rain is in docs/drawdown.md)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    from demcal.calibrate import calibrate
    from demcal.scenes import DrawDown

    dt = DrawDown().params.dt
    rows = []
    for ti in args.truths:
        mu_r, mu_s = TRUTHS[ti]
        tdir = out / f"truth{ti}" if args.target_fill == "rain" else out / f"truth{ti}-targets-{args.target_fill}"
        # One after the other, each on every worker's core (the same bits on any thread count):
        # three runs on two single-thread workers would leave a core idle for the third.
        runs = [target_run(mu_r, mu_s, s, args.scale, str(tdir / "targets" / f"seed{s}"), args.target_fill, args.workers)
                for s in TARGET_SEEDS]
        targets = targets_for(runs)
        unit = statistics.fmean(r["particle_steps"] for r in runs)
        cfg = {"scene": "drawdown", "scene_options": {**_scene(args.scale), "fill": args.fill, "bed_cache": True},
               "parameters": PARAMETERS, "targets": targets, "budget": args.budget, "replicates": 2, "seed": 0,
               "executor": {"kind": "local", "workers": args.workers}}
        cdir = tdir / "calibration"
        t0 = time.perf_counter()
        res = calibrate(cfg, cdir, progress=True)
        wall = time.perf_counter() - t0
        timing = cdir / "wall_time.json"
        if res.runs and not timing.exists():  # a resumed benchmark keeps its first measurement
            timing.write_text(json.dumps({"wall_s": wall}))
        wall = json.loads(timing.read_text())["wall_s"] if timing.exists() else wall
        with open(cdir / "trials.csv", newline="") as f:
            trials = list(csv.DictReader(f))
        steps = sum(trial_steps(r, dt) for r in trials if r["status"] == "ok")
        beds = [json.loads(p.read_text()) for p in (cdir / "beds").glob("bed-*.json")]
        steps += sum(b["n_particles"] * b["fill_time_s"] / dt for b in beds)  # each bed built once
        best = res.best_params
        off = {k: abs(best[k] - v) / PARAMETERS[k]["resolution"] for k, v in (("mu_r", mu_r), ("mu_s", mu_s))}
        with open(cdir / "acceptable_region.csv", newline="") as f:
            region = {(round(float(r["mu_r"]), 9), round(float(r["mu_s"]), 9)) for r in csv.DictReader(f)}
        rows.append({"truth": (mu_r, mu_s), "target_fill": args.target_fill, "targets": targets, "wall_min": wall / 60, "runs": res.runs, "equivalent_runs": steps / unit,
                     "best": best, "steps_off": off, "truth_in_region": (round(mu_r, 9), round(mu_s, 9)) in region,
                     "region_fraction": res.acceptable_region.get("fraction", math.nan), "within_scatter": res.within_scatter})
    lines = [f"Calibration from nothing at scale {args.scale:g} ({args.workers} workers, budget {args.budget}, "
             f"targets filled by {args.target_fill}, trials on cached {args.fill} beds):", "",
             "| truth (μ_r m; μ_s) | wall time | runs | full-size-equivalent runs | best (μ_r; μ_s) | off (steps) | truth in region | region share | best within scatter |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['truth'][0]}; {r['truth'][1]} | {r['wall_min']:.1f} min | {r['runs']} | {r['equivalent_runs']:.1f} | "
                     f"{r['best']['mu_r']:.4g}; {r['best']['mu_s']:.3g} | {r['steps_off']['mu_r']:.0f}; {r['steps_off']['mu_s']:.0f} | "
                     f"{'yes' if r['truth_in_region'] else 'no'} | {100 * r['region_fraction']:.0f} % | {'yes' if r['within_scatter'] else 'no'} |")
    text = "\n".join(lines)
    print(text)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.md").write_text(text + "\n")
    (out / "summary.json").write_text(json.dumps(rows, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
