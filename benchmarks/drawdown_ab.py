"""A/B of two builds of the engine, or of two settings, on the main job: the draw-down from a
cached bed.

Each build is a directory holding an installed ``demcal`` (e.g. an unpacked wheel of each
commit; without ``--a``/``--b`` the installed one). Settings are scene keywords as JSON
(``--a-kw``/``--b-kw``). The runs alternate A, B, A, B, ... on the same machine in the same
session, each in its own process, from a cached bed (built by each side's first run, not
counted, so every run times the same discharge; the two sides share it when their settings
give the same bed); the medians and their ratio are printed with every round, as the machine
is shared and noisy.

    maturin build --release -o /tmp/wa   # on each commit, then: pip install --target DIR wheel
    python benchmarks/drawdown_ab.py --a /tmp/site_old --b /tmp/site_new --rounds 3
    python benchmarks/drawdown_ab.py --a ... --b ... --scale 1.0 --t-max 14 --rounds 2   # seed size, 4 s of discharge
    python benchmarks/drawdown_ab.py --a-kw '{"skin_steps": null}' --b-kw '{"skin_steps": 10}' --scale 1.0 --t-max 6.9

Prints, per run: wall time of the run (the bed from the cache, then the discharge), the
discharge's particle-steps per second, and a digest of the criteria (the two builds must give
the same bits: a differing digest is reported).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

RUN = """
import json, sys, time, hashlib
import demcal
from demcal.scenes.drawdown import DrawDown
kw = json.loads(sys.argv[1])
t = time.perf_counter()
r = DrawDown(**kw).run(progress=False)
wall = time.perf_counter() - t
c = {k: v for k, v in r.criteria().items() if not ("wall" in k or "per_s" in k or "fill_time" in k or "cache" in k)}
print(json.dumps({"wall_s": wall, "rate": r.discharge_particle_steps_per_s, "from_cache": r.bed_from_cache,
                  "digest": hashlib.sha256(json.dumps(c, sort_keys=True).encode()).hexdigest()[:12], "engine": demcal.__file__}))
"""


def run(site: Path | None, kw: dict[str, object]) -> dict[str, object]:
    env = dict(os.environ) if site is None else dict(os.environ, PYTHONPATH=str(site))
    out = subprocess.run([sys.executable, "-c", RUN, json.dumps(kw)], env=env, capture_output=True, text=True, check=True)
    result: dict[str, object] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--a", type=Path, default=None, help="site directory of build A, the baseline (default: the installed demcal)")
    ap.add_argument("--b", type=Path, default=None, help="site directory of build B (default: the installed demcal)")
    ap.add_argument("--a-kw", type=json.loads, default={}, help="scene keywords of A, as JSON")
    ap.add_argument("--b-kw", type=json.loads, default={}, help="scene keywords of B, as JSON")
    ap.add_argument("--threads", type=int, default=None, help="engine threads of every run (default: the engine's)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--scale", type=float, default=0.4, help="rig scale (0.4 = the quick scene, 1.0 = seed size)")
    ap.add_argument("--rolling", default="C-modified")
    ap.add_argument("--bed-cache", type=Path, default=None, help="folder of cached beds (default: a new temporary one)")
    ap.add_argument("--t-max", type=float, default=None, help="end every run at this simulated time, s (a part of the discharge: "
                    "the seed-sized run to the end takes half an hour a build here)")
    args = ap.parse_args()
    beds = args.bed_cache or Path(tempfile.mkdtemp(prefix="ab_beds_"))
    scene: dict[str, object] = {"quick": True} if args.scale == 0.4 else {"scale": args.scale}
    kw: dict[str, object] = dict(scene, fill="pour", bed_cache=str(beds), rolling=args.rolling)
    if args.t_max is not None:
        kw["t_max"] = args.t_max
    if args.threads is not None:
        kw["threads"] = args.threads
    side = {"A": (args.a, {**kw, **args.a_kw}), "B": (args.b, {**kw, **args.b_kw})}
    print(f"draw-down scale {args.scale}, rolling {args.rolling}, t_max {args.t_max or 'the scene default'}, beds in {beds}; "
          f"A {args.a or 'installed'} {args.a_kw}, B {args.b or 'installed'} {args.b_kw}", flush=True)
    for name, (site, skw) in side.items():
        first = run(site, skw)
        print(f"bed for {name}: {first['wall_s']:.1f} s (not counted{', from the cache' if first['from_cache'] else ''})", flush=True)
    times: dict[str, list[float]] = {"A": [], "B": []}
    rates: dict[str, list[float]] = {"A": [], "B": []}
    digests: dict[str, set[object]] = {"A": set(), "B": set()}
    for k in range(args.rounds):
        for name, (site, skw) in side.items():
            r = run(site, skw)
            times[name].append(float(r["wall_s"]))  # type: ignore[arg-type]
            rates[name].append(float(r["rate"]))  # type: ignore[arg-type]
            digests[name].add(r["digest"])
            print(f"round {k + 1} {name}: {r['wall_s']:.1f} s, discharge {float(r['rate']) / 1e6:.3f} M particle-steps/s, "  # type: ignore[arg-type]
                  f"bed from cache {r['from_cache']}, criteria {r['digest']}", flush=True)
    ma, mb = statistics.median(times["A"]), statistics.median(times["B"])
    ra, rb = statistics.median(rates["A"]), statistics.median(rates["B"])
    print(f"median wall: A {ma:.1f} s, B {mb:.1f} s: A/B = {ma / mb:.3f}")
    print(f"median discharge rate: A {ra / 1e6:.3f}, B {rb / 1e6:.3f} M particle-steps/s: B/A = {rb / ra:.3f}")
    same = digests["A"] == digests["B"] and len(digests["A"]) == 1
    print("criteria: the same bits in every run" if same else f"criteria differ: A {sorted(map(str, digests['A']))}, B {sorted(map(str, digests['B']))}")


if __name__ == "__main__":
    main()
