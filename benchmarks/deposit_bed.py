"""The deposited bed against the rain's: its height after the settle, for a number of parts.

A bed placed by sequential deposition starts at rest with no load on its contacts; let go whole,
it sinks onto itself at once and packs denser than a rained bed (whose layers arrive one after
another onto a bed already carrying the ones before). Built in parts, each deposited onto the
bed as it is and given a pause to take its weight, it does not. This fills the draw-down's
upper box with each setting and prints the settled bed's top (the 99th percentile of the
particles' tops one box-width tenth in from the walls, above the plates), the largest overlap
before the opening and the simulated and wall time::

    python benchmarks/deposit_bed.py --parts 1:0 4:0.2 8:0.1 16:0.05 --threads 1 [--rain]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np


def bed(parts: int, pause: float, scale: float, seed: int, threads: int, rain: bool = False) -> str:
    from demcal.scenes import DrawDown
    from demcal.scenes.fill import deposit_fill, rain_fill, settle

    warnings.simplefilter("ignore")
    s = DrawDown(mu_r=0.0007, mu_s=0.75, mu_r_unit="m", threads=threads, seed=seed, scale=scale)
    t0 = time.perf_counter()
    sim = s.build("fill")
    rig = s.rig
    d = s.psd.sample(s.n_particles, seed=seed)
    wu, du, zf = rig.upper.width / 2, rig.upper.depth / 2, rig.plate_top
    worst = [0.0]

    def look() -> None:
        c, r = sim.contacts(), sim.radii
        if len(c["overlap"]):
            rm = np.minimum(r[c["i"]], np.where(c["j"] >= 0, r[np.maximum(c["j"], 0)], np.inf))
            worst[0] = max(worst[0], float((c["overlap"] / rm).max()))

    lo, hi = (-wu, -du, zf), (wu, du, zf + rig.upper.height)
    if rain:
        rain_fill(sim, d, s.material, lo, hi, seed=seed, on_batch=look)
    else:
        deposit_fill(sim, d, s.material, lo, hi, seed=seed, chunks=parts, pause=pause, on_chunk=look)
    filled = sim.time
    ok = settle(sim, 3.0, on_check=look)
    x, r = sim.positions, sim.radii
    core = np.abs(x[:, 0]) < 0.8 * wu
    top = float(np.quantile((x[:, 2] + r)[core], 0.99)) - zf
    what = "rain" if rain else f"{parts} part(s), pause {pause} s"
    return (f"| {what} | {top:.3f} | {worst[0]:.2f} | {filled:.2f} + {sim.time - filled:.2f}{'' if ok else ' (not settled)'} | "
            f"{time.perf_counter() - t0:.0f} s |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--parts", nargs="+", default=["1:0", "16:0.05"], help="parts:pause pairs")
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rain", action="store_true", help="the rain fill too, for reference (slow: 16 s simulated at seed size)")
    args = ap.parse_args(argv)
    print("| fill | bed top above the plates (m) | largest overlap (radii) | fill + settle (simulated s) | wall time |")
    print("|---|---|---|---|---|")
    for spec in args.parts:
        n, p = spec.split(":")
        print(bed(int(n), float(p), args.scale, args.seed, args.threads), flush=True)
    if args.rain:
        print(bed(1, 0.0, args.scale, args.seed, args.threads, rain=True), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
