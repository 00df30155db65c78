"""The ``demcal`` command line."""

from __future__ import annotations

from types import ModuleType

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from demcal import __version__
from demcal.scenes.drawdown import FILLS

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


class CliError(Exception):
    """A bad command line: printed as one line, exit status 2."""


def _scene_options(args: argparse.Namespace, scene: str, flags: tuple[str, ...]) -> dict[str, Any]:
    """The scene's keywords from ``--config FILE``, then the named flags given (`flags`: the
    scene keywords that have an option of the same name), then each ``--set key=value``:
    checked against the scene's signature, with its types, before anything runs."""
    from demcal.scenes.registry import check_options

    kw: dict[str, Any] = {}
    if args.config is not None:
        kw.update(_read_scene_config(args.config, scene))
    for key in flags:
        v = getattr(args, key, None)
        if v is not None and v is not False:
            kw[key] = v
    for item in args.set or []:
        key, eq, text = item.partition("=")
        if not eq or not key.strip():
            raise CliError(f"--set {item!r}: must be key=value (a scene keyword, e.g. --set youngs_modulus=1e7)")
        kw[key.strip()] = _yaml_value(text)
    return check_options(scene, kw, where="")


def _yaml_value(text: str) -> Any:
    """A ``--set`` value as YAML reads it (numbers, true/false, lists, mappings), else the text."""
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def _read_scene_config(path: str, scene: str) -> dict[str, Any]:
    """A scene config file: a YAML mapping of the scene's keywords (the schema of a
    calibration's ``scene_options``; an optional ``scene:`` key must name this scene)."""
    import yaml

    from demcal.scenes.registry import get_scene

    p = Path(path)
    if not p.is_file():
        raise CliError(f"--config {path}: no such file")
    try:
        raw = yaml.safe_load(p.read_text())
    except yaml.YAMLError as e:
        raise CliError(f"--config {path}: not valid YAML ({str(e).splitlines()[0]})") from e
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise CliError(f"--config {path}: must be a mapping of scene keywords, got {type(raw).__name__}")
    named = raw.pop("scene", None)
    if named is not None and get_scene(str(named)) is not get_scene(scene):
        raise CliError(f"--config {path}: scene = {named}, but this command runs {scene}")
    rig = raw.get("rig")
    if isinstance(rig, str) and rig.endswith((".yaml", ".yml")) and not Path(rig).is_absolute():
        raw["rig"] = str((p.parent / rig).resolve())
    return raw


def _out_folder(path: str) -> Path:
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {path}: is a file, must be a folder (it is created if missing)")
    return out


_DRAWDOWN_FLAGS = ("mu_r", "mu_s", "rolling", "rig", "convention", "mu_r_unit", "n_particles", "scale", "seed", "t_max", "quick",
                   "fill", "bed_cache", "threads")
_LIFTING_FLAGS = ("mu_r", "mu_s", "rolling", "n_particles", "seed", "t_max", "quick", "threads")


def _drawdown(args: argparse.Namespace) -> int:
    import warnings

    from demcal.scenes import DrawDown
    from demcal.vtk import VtkWriter

    kw = _scene_options(args, "drawdown", _DRAWDOWN_FLAGS)
    out = _out_folder(args.out)
    if not args.vtk_every > 0:
        raise CliError(f"--vtk-every {args.vtk_every}: must be > 0 (simulated seconds between frames)")
    warnings.simplefilter("ignore", demcal_errors().TimeStepWarning)
    scene = DrawDown(**kw)
    vtk = VtkWriter(out / "vtk") if not args.no_vtk else None
    # The scene's warnings are its result's notes: printed once, after the table.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        result = scene.run(progress=not args.no_progress, vtk=vtk, vtk_every=args.vtk_every)
        scene.write(result, out)
    print(result.table())
    notes = list(result.warnings) + [str(w.message) for w in caught if str(w.message) not in result.warnings]
    for n in dict.fromkeys(notes):
        print(f"note: {n}")
    written = [out / "criteria.json", out / "mass_flow.csv"] + [f for f in (out / "drawdown.png", out / "mass_flow.png") if f.exists()]
    print("wrote " + ", ".join(str(f) for f in written) + (f", {out / 'vtk' / 'particles.pvd'}" if vtk else ""))
    return 0


def _lifting_cylinder(args: argparse.Namespace) -> int:
    import json
    import warnings

    from demcal.scenes import LiftingCylinder

    from demcal.scenes.pictures import lifting_cylinder_picture
    from demcal.vtk import VtkWriter

    kw = _scene_options(args, "lifting-cylinder", _LIFTING_FLAGS)
    out = _out_folder(args.out)
    if not args.vtk_every > 0:
        raise CliError(f"--vtk-every {args.vtk_every}: must be > 0 (simulated seconds between frames)")
    warnings.simplefilter("ignore", demcal_errors().TimeStepWarning)
    scene = LiftingCylinder(**kw)
    vtk = VtkWriter(out / "vtk") if not args.no_vtk else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the notes are printed once, below
        result = scene.run(progress=not args.no_progress, vtk=vtk, vtk_every=args.vtk_every)
    out.mkdir(parents=True, exist_ok=True)
    (out / "criteria.json").write_text(json.dumps(result.criteria(), indent=2, default=float))
    picture = lifting_cylinder_picture(scene, result, out)
    print(result.table())
    for w in dict.fromkeys(result.warnings):
        print(f"note: {w}")
    print(f"wrote {out / 'criteria.json'}, {picture}" + (f", {out / 'vtk' / 'particles.pvd'}" if vtk else ""))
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
        res = calibrate(cfg, args.out, progress=not args.quiet, new=args.new)
    except KeyboardInterrupt:
        return 130
    except ParameterError as e:  # e.g. --out holds the runs of another config
        print(f"demcal calibrate: error: {e}", file=sys.stderr)
        return 2
    from pathlib import Path

    out = Path(res.out)
    if res.runs > 0 and res.failed == res.runs:
        why = _first_error(out / "trials.csv")
        print(f"demcal calibrate: error: every one of the {res.runs} runs failed; the first: {why} (the runs are in {out / 'trials.csv'})",
              file=sys.stderr)
        return 1
    names = ["trials.csv", "best.json", "acceptable_region.csv"]
    written = [str(out / n) for n in names if (out / n).exists()] + list(res.plots)
    print("wrote " + ", ".join(written))
    return 0


def _first_error(trials: Path) -> str:
    """The error column of the first failed row of a trials table."""
    import csv

    try:
        with trials.open() as f:
            for row in csv.DictReader(f):
                if row.get("status") != "ok" and row.get("error"):
                    return str(row["error"])
    except OSError:
        pass
    return "(no error recorded)"


def demcal_errors() -> ModuleType:  # imported lazily so `demcal --version` stays instant
    from demcal import errors

    return errors


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="demcal", description="Fast, verified DEM for calibrating bulk materials.")
    parser.add_argument("--version", action="version", version=f"demcal {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("verify", help="run the single-contact verification benchmarks (Chung & Ooi 2011) and print the table")
    p.add_argument("--only", nargs="+", metavar="NAME", help="benchmarks to run (default: all)")
    p.set_defaults(func=_verify)
    # What every scene command takes: its keywords from a file and from --set, and the run's outputs.
    scene_common = argparse.ArgumentParser(add_help=False)
    scene_common.add_argument("--config", default=None, metavar="FILE", help="YAML file of the scene's keywords (the schema of a "
                              "calibration's scene_options), applied first")
    scene_common.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="set any scene keyword (e.g. "
                              "--set youngs_modulus=1e7 --set dt=1e-4), applied last; repeatable")
    scene_common.add_argument("--mu-r", type=float, default=None, help="rolling friction (default 0.0007, the seed's calibrated value)")
    scene_common.add_argument("--mu-s", type=float, default=None, help="sliding friction (default 0.75)")
    scene_common.add_argument("--rolling", default=None, help="rolling model key (default C-modified; demcal.rolling.available())")
    scene_common.add_argument("--n-particles", type=int, default=None, help="particle count")
    scene_common.add_argument("--seed", type=int, default=None, help="random seed of the PSD sampling and filling (default 0)")
    scene_common.add_argument("--t-max", type=float, default=None, help="longest simulated time, s")
    scene_common.add_argument("--threads", type=int, default=None, help="engine threads (default all cores)")
    scene_common.add_argument("--no-progress", action="store_true", help="no progress bar")
    d = sub.add_parser("drawdown", parents=[scene_common], help="run the draw-down test (SPEC §8) and measure its four criteria")
    d.add_argument("--rig", default=None, help="rig: a preset (seed, magdeburg, magdeburg-closed, seed-filled) or a YAML file "
                   "(docs/drawdown.md; default seed)")
    d.add_argument("--convention", default=None, choices=["seed", "per-radius"],
                   help="how mu_r is read: seed = a length, cap mu_r F_N (default; the seed's reading, docs/drawdown.md), "
                   "per-radius = dimensionless, cap mu_r R F_N")
    d.add_argument("--mu-r-unit", default=None, choices=["1", "m", "s/m", "s"],
                   help="what mu_r is, overriding the convention: 1 = per radius (cap mu_r R F_N), m = a length (cap mu_r F_N)")
    d.add_argument("--scale", type=float, default=None, help="shrink the box width and heights (default 1, seed-sized)")
    d.add_argument("--quick", action="store_true", help="a scaled scene (scale 0.4, about 5200 particles) for a first look")
    d.add_argument("--fill", default=None, choices=list(FILLS), help="how the upper box is filled: rain (two layers at a time, "
                   "each left to rest; default), pour (a continuous stream, about 3x less simulated time), stream (the pour "
                   "timed by each layer's fall, at 1.5 m/s) or deposit (the bed placed at rest by sequential deposition, "
                   "then settled: the fastest)")
    d.add_argument("--bed-cache", default=None, metavar="DIR", help="keep the filled, settled bed in DIR and reuse it on the next run "
                   "with the same rig, PSD, material, fill and seed (see docs/drawdown.md)")
    d.add_argument("--out", default="out/drawdown", help="output folder (default out/drawdown)")
    d.add_argument("--no-vtk", action="store_true", help="skip the ParaView output")
    d.add_argument("--vtk-every", type=float, default=0.5, help="simulated seconds between ParaView frames (default 0.5)")
    d.set_defaults(func=_drawdown)
    h = sub.add_parser("lifting-cylinder", aliases=["heap"], parents=[scene_common],
                       help="run the lifting-cylinder test and measure the heap angle all around ('heap' is the old name)")
    h.add_argument("--quick", action="store_true", help="1500 particles, the smallest heap that forms in the default cylinder")
    h.add_argument("--out", default="out/lifting-cylinder", help="output folder (default out/lifting-cylinder)")
    h.add_argument("--no-vtk", action="store_true", help="skip the ParaView output")
    h.add_argument("--vtk-every", type=float, default=0.5, help="simulated seconds between ParaView frames (default 0.5)")
    h.set_defaults(func=_lifting_cylinder)
    c = sub.add_parser("calibrate", help="find contact parameters (e.g. mu_r, mu_s) that match lab criteria (docs/calibration.md)")
    c.add_argument("--config", required=True, help="YAML config: scene, parameters, targets, budget, executor")
    c.add_argument("--out", default="out/calibration", help="output folder; an existing trials.csv there is resumed")
    c.add_argument("--workers", type=int, default=None, help="override the executor's worker count")
    c.add_argument("--quiet", action="store_true", help="no live table")
    c.add_argument("--new", action="store_true", help="if --out holds the runs of another config, start a fresh table beside it "
                   "(OUT-<fingerprint>) instead of refusing")
    c.set_defaults(func=_calibrate)
    args = parser.parse_args(argv)
    if getattr(args, "only", None):
        from demcal.verify import BENCHMARKS

        unknown = [n for n in args.only if n not in BENCHMARKS]
        if unknown:
            parser.error(f"--only: unknown benchmark(s) {', '.join(unknown)}; valid: {', '.join(BENCHMARKS)}")
    from demcal.errors import ParameterError

    try:
        result: int = args.func(args)
    except (ParameterError, CliError) as e:
        print(f"demcal {args.command}: error: {e}", file=sys.stderr)
        return 2
    return result


if __name__ == "__main__":
    sys.exit(main())
