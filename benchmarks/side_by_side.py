"""Two builds of demcal timed at the same moment, one per core: A/B comparisons on a shared machine.

On this machine alternating runs of one build spread by ±25 % (the other tenants come and go).
Two runs at the same moment, one pinned to each core, are slowed alike, so their ratio is
steadier. This runs `cpu_ab.py MODEL` (one thread, a dense 10k bed, the process's CPU time)
with build A on one core and build B on the other, then swaps the cores, `--reps` times, and
prints each repetition's times and the ratio B/A (> 1: B slower).

    pip install . --no-deps --target /tmp/build_a     # at one commit
    pip install . --no-deps --target /tmp/build_b     # at the other
    python benchmarks/side_by_side.py /tmp/build_a /tmp/build_b --reps 6 --model C

Needs two cores (Linux CPU affinity). Never asserts: this prints figures.
"""
from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def start(build: Path, core: int, model: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(build))
    return subprocess.Popen([sys.executable, str(HERE / "cpu_ab.py"), model], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=lambda: os.sched_setaffinity(0, {core}))


def cpu_seconds(p: subprocess.Popen, build: Path) -> float:
    out, err = p.communicate()
    m = re.search(r"cpu ([0-9.]+) s", out)
    if p.returncode != 0 or not m:
        raise SystemExit(f"the run of build {build} failed:\n{err[-2000:]}")
    return float(m.group(1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", type=Path, help="directory of build A (pip install --target)")
    ap.add_argument("b", type=Path, help="directory of build B")
    ap.add_argument("--reps", type=int, default=6, help="repetitions (the cores swap each time)")
    ap.add_argument("--model", default="C", help="rolling model of the bed (cpu_ab.py's argument)")
    args = ap.parse_args()
    if len(os.sched_getaffinity(0)) < 2:
        raise SystemExit("side_by_side needs two cores")
    cores = sorted(os.sched_getaffinity(0))[:2]
    for d in (args.a, args.b):
        if not (d / "demcal").is_dir():
            raise SystemExit(f"no demcal package in {d} (build one with pip install . --no-deps --target {d})")
    ratios = []
    print(f"{'rep':>3}  {'A core':>6}  {'A cpu s':>8}  {'B cpu s':>8}  {'B/A':>6}")
    for r in range(args.reps):
        ca, cb = (cores[0], cores[1]) if r % 2 == 0 else (cores[1], cores[0])
        pa, pb = start(args.a, ca, args.model), start(args.b, cb, args.model)
        ta, tb = cpu_seconds(pa, args.a), cpu_seconds(pb, args.b)
        ratios.append(tb / ta)
        print(f"{r + 1:>3}  {ca:>6}  {ta:8.2f}  {tb:8.2f}  {tb / ta:6.3f}", flush=True)
    spread = f", min {min(ratios):.3f}, max {max(ratios):.3f}" if len(ratios) > 1 else ""
    print(f"B/A median {statistics.median(ratios):.3f}{spread}")


if __name__ == "__main__":
    main()
