"""When may a draw-down stop? The criteria measured at each stopping rule, in one run per case.

A draw-down ends once the bed is still: the discharged mass unchanged by half a particle and the
kinetic energy below ``still_energy`` (1e-4 J/kg), for ``still_time`` (1 s by default). At seed
size the flow stops 2.5-3.4 s after the opening and the runs went on 1.4-2.9 s after that, so the
rule sets up to half the discharge's cost. This runs each case once with the default rule and, through
``DrawDown.run(watch=...)``, measures every criterion at the first moment each shorter
``still_time`` would have stopped it (the same bits as a run with that rule, up to there), then
prints the differences from the default's criteria next to the simulated time each rule saves::

    python benchmarks/drawdown_stop.py --out out/stop --rows 1 2 3 --seeds 0 --scale 1.0 --fill deposit --threads 2
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent))
from drawdown_table3 import ROWS  # noqa: E402

KEYS = ("beta_dd_deg", "phi_dd_deg", "m_dd_kg", "mdot_2s_kg_s", "falling_mass_kg")
RULES = (0.1, 0.25, 0.5, 0.75)


def run_case(row: int, seed: int, scale: float, fill: str, threads: int) -> dict[str, Any]:
    from demcal.scenes import DrawDown

    warnings.simplefilter("ignore")
    mu_r, mu_s = ROWS[row]
    scene = DrawDown(mu_r=mu_r, mu_s=mu_s, mu_r_unit="m", seed=seed, scale=scale, fill=fill, threads=threads)
    seen: dict[float, dict[str, Any]] = {}

    def watch(t: float, still_for: float, measure: Any) -> None:
        for tau in RULES:
            if tau not in seen and still_for >= tau:
                c = measure().criteria()
                seen[tau] = {"t_after_opening_s": t, **{k: c[k] for k in KEYS}}

    t0 = time.perf_counter()
    res = scene.run(progress=False, watch=watch)
    c = res.criteria()
    end = {"t_after_opening_s": c["simulated_time_s"] - c["t_open_s"], **{k: c[k] for k in KEYS}}
    return {"row": row, "seed": seed, "scale": scale, "fill": fill, "wall_s": time.perf_counter() - t0, "default": end,
            "rules": {str(tau): v for tau, v in seen.items()}}


def table(cases: list[dict[str, Any]]) -> str:
    lines = ["| case | still_time (s) | stops after opening (s) | saved (s) | " + " | ".join(f"Δ {k}" for k in KEYS) + " |",
             "|---" * (len(KEYS) + 4) + "|"]
    for c in cases:
        d = c["default"]
        lines.append(f"| row {c['row']} seed {c['seed']} | 1.0 (default) | {d['t_after_opening_s']:.2f} | – | " +
                     " | ".join(f"{d[k]:.3f}" for k in KEYS) + " |")
        for tau, v in sorted(c["rules"].items(), key=lambda kv: float(kv[0])):
            lines.append(f"| | {tau} | {v['t_after_opening_s']:.2f} | {d['t_after_opening_s'] - v['t_after_opening_s']:.2f} | " +
                         " | ".join(f"{v[k] - d[k]:+.3f}" for k in KEYS) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="out/stop")
    ap.add_argument("--rows", nargs="+", type=int, default=[3], choices=[1, 2, 3])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0])
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--fill", default="deposit")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cases = []
    for row in args.rows:
        for seed in args.seeds:
            f = out / f"row{row}_seed{seed}_scale{args.scale:g}_{args.fill}.json"
            if not f.exists():
                f.write_text(json.dumps(run_case(row, seed, args.scale, args.fill, args.threads), indent=2, default=float))
            cases.append(json.loads(f.read_text()))
            print(table(cases[-1:]), flush=True)
    text = table(cases)
    (out / "stop.md").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
