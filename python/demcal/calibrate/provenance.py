"""A calibration's table bound to its config: nothing mixed on resume, nothing overwritten.

``trials.csv`` holds runs, and a run's criteria depend on the scene, every scene option (the
material, the rig, the particle count, whether beds are cached), the parameter bounds and
resolution (they place the design points), the packing seed and the engine's results version
(:func:`demcal.fingerprint.results_version`). Those inputs and their
:func:`~demcal.fingerprint.fingerprint` are written to ``fingerprint.json`` when a table is
started; resuming a folder whose fingerprint differs is refused with a one-line diff of what
changed, and ``new=True`` (``demcal calibrate --new``) starts a fresh table beside it, in
``<out>-<fingerprint>``, which is itself resumed by the same command.

What does not change a run may change on resume: the targets, the budget, the replicates, the
executor, the strategy. ``config.json`` then keeps the config in use, the earlier one is kept as
``config.<k>.json``, and the report says what changed.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from demcal.atomic import write_atomic
from demcal.calibrate.config import CalibrationConfig
from demcal.errors import parameter_error
from demcal.fingerprint import canonical, fingerprint, results_version

__all__ = ["run_inputs", "bind_table", "describe_changes", "FINGERPRINT_FILE"]

FINGERPRINT_FILE = "fingerprint.json"


def run_inputs(cfg: CalibrationConfig) -> dict[str, Any]:
    """Everything that changes the result of a run of this calibration (see the module text)."""
    options = dict(cfg.scene_options)
    if "bed_cache" in options:  # whether beds are cached changes the runs; where they are kept does not
        options["bed_cache"] = options["bed_cache"] not in (None, False)
    return {
        "scene": cfg.scene,
        "scene_options": options,
        "parameters": {p.name: {"min": p.min, "max": p.max, "resolution": p.resolution} for p in cfg.parameters},
        "seed": cfg.seed,
        "results": results_version(),
    }


def _flat(obj: Any, prefix: str = "") -> dict[str, str]:
    if isinstance(obj, dict) and obj:
        out: dict[str, str] = {}
        for k in sorted(obj):
            out.update(_flat(obj[k], f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix or "(all)": canonical(obj)}


def describe_changes(old: Any, new: Any, limit: int = 4) -> str:
    """What differs between two plain-data trees, on one line: ``a.b 300 → 200; c (none) → 1``."""
    a, b = _flat(old), _flat(new)
    keys = sorted(set(a) | set(b))
    diffs = [f"{k} {a.get(k, '(none)')} → {b.get(k, '(none)')}" for k in keys if a.get(k) != b.get(k)]
    more = f"; and {len(diffs) - limit} more" if len(diffs) > limit else ""
    return "; ".join(diffs[:limit]) + more if diffs else "nothing"


def _has_runs(trials: Path) -> bool:
    """Whether a trial table holds anything beyond its header (a torn row counts)."""
    if not trials.exists():
        return False
    with open(trials, "rb") as f:
        return len([ln for ln in f.read().splitlines() if ln.strip()]) > 1


def bind_table(cfg: CalibrationConfig, out: Path, new: bool = False) -> tuple[Path, list[str]]:
    """The folder whose ``trials.csv`` this calibration uses (`out`, or with `new` a sibling for
    a changed config), after binding it to the config; and the notes for the report (what
    changed on resume). Raises a ParameterError naming ``out`` when the folder holds the runs of
    another config and `new` is not set."""
    inputs = run_inputs(cfg)
    fp = fingerprint(inputs)
    out.mkdir(parents=True, exist_ok=True)
    stamp = out / FINGERPRINT_FILE
    beside = out.parent / f"{out.name}-{fp[:8]}"
    if stamp.exists():
        try:
            old = json.loads(stamp.read_text())
            old_fp, old_inputs = old["fingerprint"], old["inputs"]
        except (ValueError, KeyError, TypeError) as e:
            raise parameter_error("out", str(out), f"its {FINGERPRINT_FILE} is unreadable ({e}); use --new or another --out") from e
        if old_fp != fp:
            if new:
                return bind_table(cfg, beside, new=False)
            raise parameter_error("out", str(out), f"holds the trials of another config ({describe_changes(old_inputs, inputs)}); "
                                  f"resume with that config, or pass --new to start a fresh table beside it in {beside}")
    elif _has_runs(out / "trials.csv"):
        if new:
            return bind_table(cfg, beside, new=False)
        raise parameter_error("out", str(out), f"holds a trial table without a {FINGERPRINT_FILE} (an older demcal), so its runs cannot be "
                              f"checked against this config; pass --new to start a fresh table beside it in {beside}, or use another --out")
    else:
        write_atomic(stamp, json.dumps({"fingerprint": fp, "inputs": inputs}, indent=2, sort_keys=True) + "\n")
    return out, _keep_config(cfg, out)


def _keep_config(cfg: CalibrationConfig, out: Path) -> list[str]:
    """Writes ``config.json``; an earlier, different one is kept as ``config.<k>.json`` and the
    change is returned as a note."""
    path = out / "config.json"
    now = cfg.as_dict()
    notes = []
    if path.exists():
        try:
            before = json.loads(path.read_text())
        except ValueError:
            before = None
        if before is not None and canonical(before) == canonical(now):
            return []
        k = 1
        while (out / f"config.{k}.json").exists():
            k += 1
        os.replace(path, out / f"config.{k}.json")
        what = describe_changes(before, now) if before is not None else "the earlier config.json was unreadable"
        notes.append(f"the config changed on resume ({what}); the runs are unchanged by it, the earlier config is kept in config.{k}.json")
    write_atomic(path, json.dumps(now, indent=2) + "\n")
    return notes
