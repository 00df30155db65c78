"""Two builds of demcal on the peers' benchmark scene, counted in instructions: where is B's extra work?

Wall time on a shared machine scatters by a few per cent from run to run (see `peers_ab.py`),
which hides a change of one or two per cent. Instructions do not scatter: each build runs the
scene (`peers.py`'s, model C, one thread) under valgrind's callgrind, uninstrumented through
`--settle` steps (the fall), then counted over the next `--steps` (the settled bed, where the
peers' benchmark spends most of its time). Printed: each build's total, the ratio B/A, and the
functions whose counts differ most (inlined code counts in the function it was inlined into).

    pip install . --no-deps --target /tmp/build_b           # this commit
    python benchmarks/instructions_ab.py --a /tmp/build_a --b /tmp/build_b

Needs valgrind (``apt-get install -y valgrind``). About two minutes per build at the defaults.
Instructions are not time (a cache miss costs more than an add); this says where extra work
is, `peers_ab.py` what it costs. Never asserts: it prints figures.
"""

from __future__ import annotations

import argparse
import collections
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import peers  # noqa: E402  (the scene)
from peers_ab import env_for  # noqa: E402

# One line of `callgrind_annotate --auto=no`: count (percent) file:function [object].
LINE = re.compile(r"\s*([\d,]+) \([^)]*\)\s+(\S*?):(.*?)( \[.*\])?\s*$")


def child(scene_file: Path, settle: int, steps: int, ready: Path, go: Path) -> None:
    """Settles the scene, says so in `ready` (its pid), waits for `go`, steps `steps`."""
    sim = peers.demcal_scene(scene_file, 1)
    sim.step(settle)
    ready.write_text(str(os.getpid()))
    while not go.exists():
        time.sleep(0.05)
    sim.step(steps)


def count(site: str, scene_file: Path, args: argparse.Namespace, work: Path) -> collections.Counter[str]:
    """Instructions per function of `steps` settled steps of build `site`."""
    ready, go, out = work / "ready", work / "go", work / "callgrind.out"
    python = os.path.realpath(sys.executable)  # the interpreter itself, not a shim script
    cmd = ["valgrind", "--tool=callgrind", "--instr-atstart=no", f"--callgrind-out-file={out}",
           python, __file__, "--_child", str(scene_file), "--settle", str(args.settle), "--steps", str(args.steps),
           "--_ready", str(ready), "--_go", str(go)]
    proc = subprocess.Popen(cmd, env=env_for(site), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    while not ready.exists():
        if proc.poll() is not None:
            raise RuntimeError(f"the child of {site} ended early:\n{proc.stderr.read()[-2000:] if proc.stderr else ''}")
        time.sleep(0.2)
    subprocess.run(["callgrind_control", "-i", "on", ready.read_text()], check=True, capture_output=True)
    go.touch()
    _, err = proc.communicate()
    if proc.returncode != 0:
        raise RuntimeError(f"the child of {site} failed:\n{err[-2000:]}")
    text = subprocess.run(["callgrind_annotate", "--auto=no", "--threshold=100", str(out)], check=True,
                          capture_output=True, text=True).stdout
    per: collections.Counter[str] = collections.Counter()
    for line in text.splitlines():
        m = LINE.match(line)
        if m and "PROGRAM TOTALS" not in line:
            per[m.group(3)] += int(m.group(1).replace(",", ""))
    return per


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--a", help="site directory of build A, the baseline ('-': the installed demcal)")
    ap.add_argument("--b", default="-", help="site directory of build B ('-': the installed demcal)")
    ap.add_argument("--n", type=int, default=10000, help="spheres")
    ap.add_argument("--settle", type=int, default=10000, help="steps run before counting (uninstrumented)")
    ap.add_argument("--steps", type=int, default=300, help="steps counted")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--top", type=int, default=8, help="functions listed")
    ap.add_argument("--_child", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--_ready", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--_go", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args._child:
        child(args._child, args.settle, args.steps, args._ready, args._go)
        return
    if not args.a:
        ap.error("--a is required")
    root = Path(tempfile.mkdtemp(prefix=f"instr{args.n}_"))
    scene = peers.lattice(args.n, args.seed)
    np.savez(root / "scene.npz", positions=scene.positions, height=scene.height)
    counts = {}
    for side, site in (("A", args.a), ("B", args.b)):
        (root / side).mkdir()
        counts[side] = count(site, root / "scene.npz", args, root / side)
    a, b = counts["A"], counts["B"]
    ta, tb = sum(a.values()), sum(b.values())
    print(f"n = {args.n}, {args.steps} steps counted after {args.settle}, 1 thread")
    print(f"A = {args.a}: {ta / 1e6:.1f} M instructions")
    print(f"B = {args.b}: {tb / 1e6:.1f} M instructions")
    print(f"B/A: {tb / ta:.4f}")
    print("largest differences (M instructions, A, B, B - A):")
    for k in sorted(set(a) | set(b), key=lambda k: -abs(b[k] - a[k]))[: args.top]:
        print(f"  {a[k] / 1e6:9.1f} {b[k] / 1e6:9.1f} {(b[k] - a[k]) / 1e6:+8.1f}  {k[:110]}")


if __name__ == "__main__":
    main()
