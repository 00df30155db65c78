"""Two builds of demcal on the peers' benchmark scene, alternated: is B slower than A?

The scene is `peers.py`'s (N spheres of 14 mm falling from one jittered lattice into a box and
settling, rolling model C, Δt = 1e-4 s), run by `peers.py`'s own child, so the two builds step
exactly what the peers' benchmark steps. Each build is a directory holding an installed
``demcal`` (``pip install . --no-deps --target DIR`` on each commit; ``-`` is the installed
one). Rounds alternate A B, B A, A B, ... so a drift of the machine's speed falls on both sides
alike. Printed: every run's loop time, the medians, the ratio of the medians and the median of
each round's B/A, and whether both builds ended with the same bits (a digest of the final
positions and velocities; a build that changes no physics must give the same).

    pip install . --no-deps --target /tmp/build_b           # this commit
    git worktree add /tmp/wt_a OLD && (cd /tmp/wt_a && pip install . --no-deps --target /tmp/build_a)
    python benchmarks/peers_ab.py --a /tmp/build_a --b /tmp/build_b --rounds 5

Never asserts: it prints figures (also written to ``OUT/peers_ab.md``).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import peers  # noqa: E402  (the scene and its child run)


def env_for(site: str) -> dict[str, str]:
    """The environment of a child run of build `site` (``-``: the installed demcal)."""
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    if site != "-":
        env["PYTHONPATH"] = str(Path(site).resolve())
    return env


def digest(work: Path) -> str:
    """A digest of the final state a child wrote (positions and velocities, bit for bit)."""
    d = np.load(work / "final_demcal.npz")
    h = hashlib.sha256()
    for k in ("positions", "velocities", "angular_velocities"):
        h.update(np.ascontiguousarray(d[k]).tobytes())
    return h.hexdigest()[:12]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--a", required=True, help="site directory of build A, the baseline ('-': the installed demcal)")
    ap.add_argument("--b", default="-", help="site directory of build B ('-': the installed demcal)")
    ap.add_argument("--n", type=int, default=10000, help="spheres")
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("out/peers_ab"))
    args = ap.parse_args()
    args.out = args.out.resolve()  # the children run in their own folders
    args.out.mkdir(parents=True, exist_ok=True)
    scene = peers.lattice(args.n, args.seed)
    root = Path(tempfile.mkdtemp(prefix=f"ab{args.n}_", dir=args.out))
    np.savez(root / "scene.npz", positions=scene.positions, height=scene.height)
    loops: dict[str, list[float]] = {"A": [], "B": []}
    digests: dict[str, set[str]] = {"A": set(), "B": set()}
    lines = []
    for rnd in range(args.rounds):
        order = ("A", "B") if rnd % 2 == 0 else ("B", "A")
        for side in order:
            work = root / f"{side}{rnd + 1}"
            work.mkdir()
            r = peers.run_demcal(root / "scene.npz", args.steps, args.threads, work, env_for(args.a if side == "A" else args.b))
            loops[side].append(float(r["loop_s"]))
            digests[side].add(digest(work))
            line = f"round {rnd + 1} {side}: loop {r['loop_s']:.2f} s ({args.n * args.steps / r['loop_s'] / 1e6:.3f} M particle-steps/s)"
            print(line, flush=True)
            lines.append(line)
    ma, mb = statistics.median(loops["A"]), statistics.median(loops["B"])
    paired = statistics.median(b / a for a, b in zip(loops["A"], loops["B"]))
    same = digests["A"] == digests["B"] and len(digests["A"]) == 1
    summary = [
        f"n = {args.n}, {args.steps} steps, {args.threads} thread(s), {args.rounds} rounds alternated (A B, B A, ...)",
        f"A = {args.a}: loop s " + " / ".join(f"{t:.2f}" for t in loops["A"]) + f" (median {ma:.2f})",
        f"B = {args.b}: loop s " + " / ".join(f"{t:.2f}" for t in loops["B"]) + f" (median {mb:.2f})",
        f"B/A: ratio of medians {mb / ma:.3f}, median of the rounds' ratios {paired:.3f}, min/min {min(loops['B']) / min(loops['A']):.3f}",
        "final state: the same bits in every run of both builds" if same else f"final state differs: A {sorted(digests['A'])}, B {sorted(digests['B'])}",
    ]
    text = "\n".join(lines + [""] + summary)
    print("\n" + "\n".join(summary))
    (args.out / "peers_ab.md").write_text(text + "\n")


if __name__ == "__main__":
    main()
