"""The ``demcal`` command line."""

from __future__ import annotations

import argparse
import sys
import time

from demcal import __version__

__all__ = ["main"]


def _verify(args: argparse.Namespace) -> int:
    from demcal.verify import BENCHMARKS, format_table, run_all

    names = args.only or list(BENCHMARKS)
    t0 = time.perf_counter()
    checks = run_all(names)
    print(format_table(checks))
    failed = [c for c in checks if not c.ok]
    print(f"\n{len(checks) - len(failed)} of {len(checks)} checks within tolerance ({time.perf_counter() - t0:.1f} s)")
    return 1 if failed else 0


def _drawdown(args: argparse.Namespace) -> int:
    import warnings
    from pathlib import Path

    from demcal.scenes import DrawDown
    from demcal.vtk import VtkWriter

    from demcal.errors import ParameterError

    kw: dict = dict(mu_r=args.mu_r, mu_s=args.mu_s, rolling=args.rolling, seed=args.seed, threads=args.threads, rig=args.rig,
                    convention=args.convention, mu_r_unit=args.mu_r_unit, fill=args.fill)
    if args.bed_cache is not None:
        kw["bed_cache"] = args.bed_cache
    if args.quick:
        kw.update(DrawDown.QUICK)
    if args.scale is not None:
        kw["scale"] = args.scale
    if args.n_particles is not None:
        kw["n_particles"] = args.n_particles
    if args.t_max is not None:
        kw["t_max"] = args.t_max
    warnings.simplefilter("ignore", demcal_errors().TimeStepWarning)
    try:
        scene = DrawDown(**kw)
    except ParameterError as e:
        print(f"demcal drawdown: error: {e}", file=sys.stderr)
        return 2
    out = Path(args.out)
    vtk = VtkWriter(out / "vtk") if not args.no_vtk else None
    # The scene's warnings are its result's notes: printed once, after the table.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        result = scene.run(progress=not args.no_progress, vtk=vtk)
        scene.write(result, out)
    print(result.table())
    notes = list(result.warnings) + [str(w.message) for w in caught if str(w.message) not in result.warnings]
    for n in dict.fromkeys(notes):
        print(f"note: {n}")
    written = [out / "criteria.json", out / "mass_flow.csv"] + [f for f in (out / "drawdown.png", out / "mass_flow.png") if f.exists()]
    print("wrote " + ", ".join(str(f) for f in written) + (f", {out / 'vtk' / 'particles.pvd'}" if vtk else ""))
    return 0


def _heap(args: argparse.Namespace) -> int:
    import json
    import warnings
    from pathlib import Path

    from demcal.scenes import LiftingCylinder

    warnings.simplefilter("ignore", demcal_errors().TimeStepWarning)
    kw: dict = dict(mu_r=args.mu_r, mu_s=args.mu_s, rolling=args.rolling, seed=args.seed, threads=args.threads)
    if args.n_particles is not None:
        kw["n_particles"] = args.n_particles
    elif args.quick:
        kw.update(LiftingCylinder.QUICK)
    if args.t_max is not None:
        kw["t_max"] = args.t_max
    result = LiftingCylinder(**kw).run(progress=not args.no_progress)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "criteria.json").write_text(json.dumps(result.criteria(), indent=2, default=float))
    print(result.table())
    for w in result.warnings:
        print(f"note: {w}")
    print(f"wrote {out / 'criteria.json'}")
    return 0


def _calibrate(args: argparse.Namespace) -> int:
    from demcal.calibrate import calibrate, load_config
    from demcal.errors import ParameterError

    try:
        cfg = load_config(args.config)
    except ParameterError as e:
        print(f"demcal calibrate: invalid config {args.config}: {e}", file=sys.stderr)
        return 2
    if args.workers is not None:
        from dataclasses import replace

        cfg.executor = replace(cfg.executor, workers=args.workers)
    try:
        calibrate(cfg, args.out, progress=not args.quiet)
    except KeyboardInterrupt:
        return 130
    print(f"wrote {args.out}/trials.csv, best.json, acceptable_region.csv and the plots")
    return 0


def demcal_errors():  # imported lazily so `demcal --version` stays instant
    from demcal import errors

    return errors


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="demcal", description="Fast, verified DEM for calibrating bulk materials.")
    parser.add_argument("--version", action="version", version=f"demcal {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("verify", help="run the single-contact verification benchmarks (Chung & Ooi 2011) and print the table")
    p.add_argument("--only", nargs="+", metavar="NAME", help="benchmarks to run (default: all)")
    p.set_defaults(func=_verify)
    d = sub.add_parser("drawdown", help="run the draw-down test (SPEC §8) and measure its four criteria")
    d.add_argument("--mu-r", type=float, default=0.0007, help="rolling friction (default 0.0007 m, the seed's calibrated value)")
    d.add_argument("--mu-s", type=float, default=0.75, help="sliding friction (default 0.75)")
    d.add_argument("--rolling", default="C-modified", help="rolling model key (default C-modified)")
    d.add_argument("--rig", default="seed", help="rig: a preset (seed, magdeburg, magdeburg-closed, seed-filled) or a YAML file "
                   "(docs/drawdown.md; default seed)")
    d.add_argument("--convention", default="seed", choices=["seed", "per-radius"],
                   help="how mu_r is read: seed = a length, cap mu_r F_N (default; the seed's reading, docs/drawdown.md), "
                   "per-radius = dimensionless, cap mu_r R F_N")
    d.add_argument("--mu-r-unit", default=None, choices=["1", "m", "s/m", "s"],
                   help="what mu_r is, overriding the convention: 1 = per radius (cap mu_r R F_N), m = a length (cap mu_r F_N)")
    d.add_argument("--n-particles", type=int, default=None, help="particle count (default: the rig's fill, 32370 for seed, x scale^2)")
    d.add_argument("--scale", type=float, default=None, help="shrink the box width and heights (default 1, seed-sized)")
    d.add_argument("--seed", type=int, default=0, help="random seed of the PSD sampling and filling")
    d.add_argument("--t-max", type=float, default=None, help="longest simulated time, s (default 40)")
    d.add_argument("--quick", action="store_true", help="a scaled scene (scale 0.4, about 5200 particles) for a first look")
    d.add_argument("--fill", default="rain", choices=["rain", "pour"], help="how the upper box is filled: rain (two layers at a time, "
                   "each left to rest; default) or pour (a continuous stream, about 3x less simulated time)")
    d.add_argument("--bed-cache", default=None, metavar="DIR", help="keep the filled, settled bed in DIR and reuse it on the next run "
                   "with the same rig, PSD, material, fill and seed (see docs/drawdown.md)")
    d.add_argument("--threads", type=int, default=None, help="engine threads (default all cores)")
    d.add_argument("--out", default="out/drawdown", help="output folder (default out/drawdown)")
    d.add_argument("--no-vtk", action="store_true", help="skip the ParaView output")
    d.add_argument("--no-progress", action="store_true", help="no progress bar")
    d.set_defaults(func=_drawdown)
    h = sub.add_parser("heap", help="run the lifting-cylinder heap test and measure the heap angle all around")
    h.add_argument("--mu-r", type=float, default=0.0007)
    h.add_argument("--mu-s", type=float, default=0.75)
    h.add_argument("--rolling", default="C-modified")
    h.add_argument("--n-particles", type=int, default=None, help="particle count (default 2000)")
    h.add_argument("--seed", type=int, default=0)
    h.add_argument("--t-max", type=float, default=None)
    h.add_argument("--quick", action="store_true", help="800 particles")
    h.add_argument("--threads", type=int, default=None)
    h.add_argument("--out", default="out/heap")
    h.add_argument("--no-progress", action="store_true")
    h.set_defaults(func=_heap)
    c = sub.add_parser("calibrate", help="find contact parameters (e.g. mu_r, mu_s) that match lab criteria (docs/calibration.md)")
    c.add_argument("--config", required=True, help="YAML config: scene, parameters, targets, budget, executor")
    c.add_argument("--out", default="out/calibration", help="output folder; an existing trials.csv there is resumed")
    c.add_argument("--workers", type=int, default=None, help="override the executor's worker count")
    c.add_argument("--quiet", action="store_true", help="no live table")
    c.set_defaults(func=_calibrate)
    args = parser.parse_args(argv)
    if getattr(args, "only", None):
        from demcal.verify import BENCHMARKS

        unknown = [n for n in args.only if n not in BENCHMARKS]
        if unknown:
            parser.error(f"--only: unknown benchmark(s) {', '.join(unknown)}; valid: {', '.join(BENCHMARKS)}")
    result: int = args.func(args)
    return result


if __name__ == "__main__":
    sys.exit(main())
