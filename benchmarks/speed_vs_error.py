"""Speed against error: what the usual speed-up knobs cost in accuracy.

Sweeps, each against its most accurate run (measured in the same invocation, same machine):

  (a) the time step as a fraction of the recommended one (`Simulation.suggest_dt`),
  (b) Young's modulus downwards from a stiff reference (softer particles allow a larger step;
      the step follows the recommendation at each modulus),
  (c) the rolling model (against the seed's C-modified; μ_r converted so that every model
      caps the torque of two equal pellets alike: μ_r(R*) = 2 μ_r(own radius)),

for single contacts (restitution and contact time of an oblique pellet impact on steel) and for
the quick draw-down (the four criteria, marked where the error exceeds the seed's lab scatter).
Every draw-down run is a separate process on one thread; `--workers` run side by side. Results
are appended to `--out/results.json` as they come, so an interrupted sweep resumes.

    python benchmarks/speed_vs_error.py                  # everything, two workers (about 40 min)
    python benchmarks/speed_vs_error.py --only contact   # the single-contact sweeps (seconds)

Writes results.json, table.md and speed_vs_error.png to --out. Never asserts.
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

BASE = dict(youngs_modulus=0.24e6, dt=1.7e-4)  # the seed's pellets and the scene's default step
DT_FRACTIONS = [0.25, 0.5, 1.0, 2.0]
MODULI = [2.4e6, 0.8e6, 0.24e6, 0.08e6]
# μ_r for each model: the own-radius models take the seed's 0.0007, the R* models twice that; B
# (viscous, s/m) the same number as a torque coefficient per unit rolling speed.
ROLLING = {"C-modified": 0.0007, "none": 0.0, "A": 0.0007, "B": 0.0007, "C": 0.0014, "D": 0.0007, "E": 0.0014, "F": 0.0014}
CRITERIA = ["beta_dd_deg", "phi_dd_deg", "m_dd_kg", "mdot_dd_kg_s"]


def recommended_dt(youngs: float, v_impact: float = 2.5) -> float:
    """The recommended step for the seed's smallest pellet (9.5 mm) at `v_impact` (a fall of
    about 0.3 m, the quick scene's), against a pellet and against steel."""
    import demcal

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", demcal.TimeStepWarning)
        sim = demcal.Simulation(1e-9, threads=1)
        p = sim.add_material(density=7860.0, youngs_modulus=youngs, poisson_ratio=0.25)
        s = sim.add_material(density=7850.0, youngs_modulus=math.inf, poisson_ratio=0.3)
        for b in (p, s):
            sim.set_interaction(p, b, restitution=0.75, sliding_friction=0.75)
        sim.add_plane((0, 0, 0), (0, 0, 1), material=s)
        sim.add_particles([[0, 0, 0.1], [0, 0.1, 0.1]], [0.00475, 0.00475], material=p)
        return float(sim.suggest_dt(v_impact)["recommended"])


# ---- single contacts ---------------------------------------------------------------------------
def impact(youngs: float, dt: float) -> dict[str, float]:
    """An oblique impact of a 12 mm pellet on steel at 1 m/s (30° from the normal), with spin."""
    from demcal.verify import _plane_impact

    t0 = time.perf_counter()
    v = (0.5, 0.0, -math.sqrt(3) / 2)
    out = _plane_impact(7860.0, youngs, 0.25, 0.006, v, (0.0, 0.0, 0.0), 0.75, 0.75, dt)
    return {"restitution": float(out.velocity[2] / -v[2]), "contact_time_s": out.contact_time, "tangential_velocity": float(out.velocity[0]),
            "wall_time_s": time.perf_counter() - t0}


def contact_sweeps() -> list[dict[str, Any]]:
    rows = []
    rec = recommended_dt(BASE["youngs_modulus"], 1.0)
    for f in [0.05] + DT_FRACTIONS + [4.0]:
        rows.append({"sweep": "contact dt", "setting": f"{f:g} x recommended", "dt": f * rec, "youngs_modulus": BASE["youngs_modulus"],
                     **impact(BASE["youngs_modulus"], f * rec)})
    for e in [2.4e7] + MODULI:
        dt = recommended_dt(e, 1.0)
        rows.append({"sweep": "contact E", "setting": f"E = {e:.3g} Pa", "dt": dt, "youngs_modulus": e, **impact(e, dt)})
    for sweep in ("contact dt", "contact E"):
        group = [r for r in rows if r["sweep"] == sweep]
        ref = group[0]
        for r in group:
            r["error_restitution"] = r["restitution"] - ref["restitution"]
            r["error_contact_time_rel"] = r["contact_time_s"] / ref["contact_time_s"] - 1.0
    return rows


# ---- draw-down ---------------------------------------------------------------------------------
def drawdown_case(case: dict[str, Any]) -> dict[str, Any]:
    """One quick draw-down, in its own process, on one thread."""
    import os

    os.environ["DEMCAL_NUM_THREADS"] = "1"
    import demcal
    from demcal.scenes import DrawDown

    warnings.simplefilter("ignore")
    kw = dict(DrawDown.QUICK)
    kw.update(seed=case.get("seed", 0), threads=1, rolling=case["rolling"], mu_r=case["mu_r"], mu_s=0.75,
              youngs_modulus=case["youngs_modulus"], dt=case["dt"])
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        r = DrawDown(**kw).run(progress=False)
        out = {c: getattr(r, c) for c in CRITERIA}
        out.update(ok=True, n_particles=r.n_particles, simulated_time_s=r.simulated_time_s, max_overlap_ratio=r.max_overlap_ratio,
                   particle_steps_per_s=r.particle_steps_per_s)
    except demcal.DemError as e:
        out = {"ok": False, "error": str(e)}
    out["wall_time_s"] = time.perf_counter() - t0
    # The cost: CPU time of the one-thread run, robust against other jobs on the machine.
    out["cpu_time_s"] = time.process_time() - c0
    return {**case, **out}


def drawdown_cases() -> list[dict[str, Any]]:
    rec = recommended_dt(BASE["youngs_modulus"])
    base_fraction = BASE["dt"] / rec
    cases = []
    for f in DT_FRACTIONS:
        cases.append({"sweep": "drawdown dt", "setting": f"{f:g} x recommended", "dt": f * rec, "youngs_modulus": BASE["youngs_modulus"],
                      "rolling": "C-modified", "mu_r": 0.0007})
    for e in MODULI:
        # The same resolution as the default run: its fraction of the recommended step.
        cases.append({"sweep": "drawdown E", "setting": f"E = {e:.3g} Pa", "dt": base_fraction * recommended_dt(e), "youngs_modulus": e,
                      "rolling": "C-modified", "mu_r": 0.0007})
    for key, mu in ROLLING.items():
        cases.append({"sweep": "drawdown rolling", "setting": key, "dt": BASE["dt"], "youngs_modulus": BASE["youngs_modulus"], "rolling": key,
                      "mu_r": mu})
    # The noise floor: the default run repeated with other packing seeds. A granular flow is
    # chaotic, so any change (a step 2 % smaller, round-off) moves the criteria about this much.
    for seed in (0, 1, 2):
        cases.append({"sweep": "drawdown seed", "setting": f"seed {seed}", "dt": BASE["dt"], "youngs_modulus": BASE["youngs_modulus"],
                      "rolling": "C-modified", "mu_r": 0.0007, "seed": seed})
    return cases


def key_of(c: dict[str, Any]) -> str:
    return f'{c["sweep"]}|{c["setting"]}'


def scatter_of(criterion: str, value: float) -> float:
    from demcal.scenes.drawdown import LAB_SCATTER

    kind, s = LAB_SCATTER[criterion]
    return s if kind == "abs" else abs(value) * s


def with_errors(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Errors of every criterion against the sweep's reference: the first setting (smallest
    step, stiffest particles, C-modified), in units of the lab scatter too."""
    for sweep in ("drawdown dt", "drawdown E", "drawdown rolling", "drawdown seed"):
        group = [r for r in rows if r["sweep"] == sweep and r.get("ok")]
        if not group:
            continue
        ref = group[0]
        for r in group:
            worst = 0.0
            for c in CRITERIA:
                err = r[c] - ref[c]
                r[f"error_{c}"] = err
                z = abs(err) / scatter_of(c, ref[c])
                r[f"z_{c}"] = z
                worst = max(worst, z)
            r["worst_z"] = worst
            r["within_scatter"] = worst <= 1.0
            r["speedup"] = ref["cpu_time_s"] / r["cpu_time_s"]
    return rows


def recommendations(rows: list[dict[str, Any]]) -> list[str]:
    """The cheapest setting of each sweep whose every criterion is within the tolerance: the lab
    scatter, or twice the replicate spread of the scene where that is larger (two single runs of
    a chaotic flow differ by that much whatever the settings)."""
    seeds = [r for r in rows if r["sweep"] == "drawdown seed" and r.get("ok")]
    noise = {c: float(np.std([r[c] for r in seeds], ddof=1)) if len(seeds) > 1 else 0.0 for c in CRITERIA}
    out = []
    for sweep in ("drawdown dt", "drawdown E", "drawdown rolling"):
        group = [r for r in rows if r["sweep"] == sweep and r.get("ok")]
        if not group:
            continue
        ref = group[0]
        tol = {c: max(scatter_of(c, ref[c]), 2.0 * noise[c]) for c in CRITERIA}
        ok = [r for r in group if all(abs(r[c] - ref[c]) <= tol[c] for c in CRITERIA)]
        best = min(ok, key=lambda r: r["cpu_time_s"])
        out.append(f"{sweep}: within max(lab scatter, 2 x replicate spread) on every criterion: "
                   f"{', '.join(r['setting'] for r in ok)}; the cheapest is {best['setting']} ({best['cpu_time_s']:.0f} CPU s, "
                   f"{best['speedup']:.2f}x faster than the reference)")
    return out


def table(rows: list[dict[str, Any]]) -> str:
    lines = ["| sweep | setting | dt (s) | CPU (s) | speed-up | β_DD (°) | φ_DD (°) | m_DD (kg) | ṁ_DD (kg/s) | worst error / scatter |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if not r["sweep"].startswith("drawdown"):
            continue
        if not r.get("ok"):
            lines.append(f'| {r["sweep"]} | {r["setting"]} | {r["dt"]:.3g} | {r["cpu_time_s"]:.0f} | | failed: {r.get("error", "")} | | | | |')
            continue

        def cell(c: str, fmt: str) -> str:
            mark = " **✗**" if r.get(f"z_{c}", 0.0) > 1.0 else ""
            return f"{r[c]:{fmt}} ({r.get(f'error_{c}', 0.0):+{fmt}}){mark}"

        lines.append(f'| {r["sweep"]} | {r["setting"]} | {r["dt"]:.3g} | {r["cpu_time_s"]:.0f} | {r.get("speedup", 1.0):.2f} | '
                     f'{cell("beta_dd_deg", ".2f")} | {cell("phi_dd_deg", ".2f")} | {cell("m_dd_kg", ".3f")} | {cell("mdot_dd_kg_s", ".2f")} | '
                     f'{r.get("worst_z", 0.0):.2f} |')
    seeds = [r for r in rows if r["sweep"] == "drawdown seed" and r.get("ok")]
    if len(seeds) > 1:
        lines += ["", "Replicate spread (packing seeds 0, 1, 2 at the default settings), one standard deviation: " +
                  ", ".join(f"{c} {np.std([r[c] for r in seeds], ddof=1):.3f}" for c in CRITERIA) + "."]
    lines += ["", "| sweep | setting | dt (s) | restitution (error) | contact time (s) (relative error) |", "|---|---|---|---|---|"]
    for r in rows:
        if r["sweep"].startswith("contact"):
            lines.append(f'| {r["sweep"]} | {r["setting"]} | {r["dt"]:.3g} | {r["restitution"]:.4f} ({r["error_restitution"]:+.4f}) | '
                         f'{r["contact_time_s"]:.3e} ({100 * r["error_contact_time_rel"]:+.1f} %) |')
    return "\n".join(lines)


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    ax = axes[0]
    for sweep, marker in (("drawdown dt", "o"), ("drawdown E", "s"), ("drawdown rolling", "^"), ("drawdown seed", "x")):
        g = [r for r in rows if r["sweep"] == sweep and r.get("ok")]
        if not g:
            continue
        ax.plot([r["cpu_time_s"] for r in g], [max(r["worst_z"], 1e-3) for r in g], marker, ls="-" if sweep in ("drawdown dt", "drawdown E") else "",
                label=sweep.replace("drawdown ", ""))
        for r in g:
            ax.annotate(r["setting"].replace(" x recommended", "×").replace("E = ", ""), (r["cpu_time_s"], max(r["worst_z"], 1e-3)), fontsize=7,
                        xytext=(3, 3), textcoords="offset points")
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label="lab scatter")
    ax.set(xlabel="CPU time (s, one thread)", ylabel="worst criterion error / lab scatter", yscale="log",
           title="quick draw-down: speed against error")
    ax.legend(fontsize=8)
    for ax, sweep, xkey, xlabel in ((axes[1], "contact dt", "dt", "Δt (s)"), (axes[2], "contact E", "youngs_modulus", "E (Pa)")):
        g = [r for r in rows if r["sweep"] == sweep]
        if not g:
            continue
        x = [r[xkey] for r in g]
        ax.plot(x, [abs(r["error_restitution"]) + 1e-7 for r in g], "o-", label="|Δ restitution|")
        ax.plot(x, [abs(r["error_contact_time_rel"]) + 1e-7 for r in g], "s-", label="|Δ contact time| / contact time")
        ax.set(xscale="log", yscale="log", xlabel=xlabel, title=f"single contact: {sweep.split()[1]} sweep")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=["contact", "drawdown"], default=None)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("out/speed_vs_error"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    store = args.out / "results.json"
    done: dict[str, dict[str, Any]] = {key_of(r): r for r in json.loads(store.read_text())} if store.exists() else {}

    def save() -> None:
        store.write_text(json.dumps(list(done.values()), indent=1))

    if args.only in (None, "contact"):
        for r in contact_sweeps():
            done[key_of(r)] = r
        save()
    if args.only in (None, "drawdown"):
        todo = [c for c in drawdown_cases() if key_of(c) not in done]
        print(f"{len(todo)} draw-down runs to do, {args.workers} at a time")
        with ProcessPoolExecutor(args.workers) as pool:
            futures = [pool.submit(drawdown_case, c) for c in todo]
            for f in as_completed(futures):
                r = f.result()
                done[key_of(r)] = r
                save()
                print(f'{r["sweep"]:18s} {r["setting"]:22s} {r["cpu_time_s"]:7.1f} CPU s  ' +
                      ("  ".join(f"{c}={r[c]:.3f}" for c in CRITERIA) if r.get("ok") else r.get("error", "")), flush=True)
    order = {key_of(c): k for k, c in enumerate(drawdown_cases())}
    rows = sorted(done.values(), key=lambda r: (not r["sweep"].startswith("drawdown"), order.get(key_of(r), 0)))
    contact = [r for r in rows if r["sweep"].startswith("contact")]
    rows = with_errors([r for r in rows if r["sweep"].startswith("drawdown")]) + contact
    text = table(rows)
    recs = recommendations(rows)
    (args.out / "table.md").write_text(text + "\n\n" + "\n".join(f"- {r}" for r in recs) + "\n")
    store.write_text(json.dumps(rows, indent=1))
    print(text)
    print("\n".join(recs))
    try:
        plot(rows, args.out / "speed_vs_error.png")
    except ImportError:
        print("matplotlib missing: no plot")


if __name__ == "__main__":
    main()
