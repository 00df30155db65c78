"""One DEM run of a calibration (a trial), and the append-only table of finished trials.

``run_trial`` is a plain top-level function of plain data, so any ``concurrent.futures``
executor can run it: a spawned local process pool, or a Dask cluster. It never raises: a
failed or diverged run comes back as a row with its status and error message.

``TrialTable`` appends each finished trial to ``trials.csv`` as one line, flushed and synced
at once, so a crash or Ctrl-C loses nothing that finished; reading it back is how a calibration
resumes.
"""

from __future__ import annotations

import csv
import math
import os
import time
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from demcal.atomic import write_atomic
from demcal.errors import parameter_error
from demcal.scenes.registry import get_scene

__all__ = ["TrialSpec", "run_trial", "TrialTable", "Trial"]



@dataclass(frozen=True)
class TrialSpec:
    """What one trial runs: the scene, its fixed options, the parameters and the packing seed."""

    trial: int
    kind: str
    scene: str
    options: dict[str, Any]
    params: dict[str, float]
    seed: int
    threads: int | None
    criteria: tuple[str, ...]
    targets: tuple[str, ...] = ()


@dataclass
class Trial:
    """A finished trial, as in one row of ``trials.csv``."""

    trial: int
    kind: str
    seed: int
    status: str
    wall_time_s: float
    params: dict[str, float]
    criteria: dict[str, float] = field(default_factory=dict)
    error: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "ok" and all(math.isfinite(v) for v in self.criteria.values())

    def key(self) -> tuple[tuple[tuple[str, float], ...], int]:
        """Identity of the run: the same parameters and seed are the same run."""
        return (tuple(sorted((k, round(v, 12)) for k, v in self.params.items())), self.seed)


def _scene_criteria(spec: TrialSpec) -> dict[str, float]:
    kw = dict(spec.options)
    quick = bool(kw.pop("quick", False))
    kw.update(spec.params)
    kw["seed"] = spec.seed
    info = get_scene(spec.scene)
    if info is not None:
        cls = info.load()
        if quick:
            kw = {**cls.QUICK, **kw}
        kw["threads"] = spec.threads
        res = cls(**kw).run(progress=False)
        crit = res.criteria()
    else:
        from demcal.calibrate.config import resolve_function

        if quick:
            kw["quick"] = True
        crit = resolve_function(spec.scene)(**kw)
    return {c: float(crit[c]) if c in crit and crit[c] is not None else math.nan for c in spec.criteria}


def run_trial(spec: TrialSpec) -> Trial:
    """Runs one trial; failures are recorded, never raised."""
    from demcal.errors import SimulationDiverged

    t0 = time.perf_counter()
    status, error, crit = "ok", "", {}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            crit = _scene_criteria(spec)
    except SimulationDiverged as e:
        status, error = "diverged", str(e)
    except Exception as e:  # recorded in the table; the calibration goes on
        status, error = "failed", f"{type(e).__name__}: {e} | {traceback.format_exc(limit=3).splitlines()[-1]}"
    bad = [c for c in spec.targets if not math.isfinite(crit.get(c, math.nan))] if status == "ok" else []
    if bad:
        status, error = "failed", f"target criteria came out NaN: {', '.join(bad)} (e.g. no flank to fit)"
    return Trial(spec.trial, spec.kind, spec.seed, status, time.perf_counter() - t0, dict(spec.params), crit, error)


def _number(s: str) -> float:
    """A number of the table (empty or ``nan``: NaN)."""
    return float(s) if s not in ("", "nan") else math.nan


class TrialTable:
    """``trials.csv``: one row per finished trial, appended and synced as it finishes.

    Opening an existing table repairs what a crash can leave: a last line without its line end
    (the process died mid-write) or a row that does not parse is moved to ``trials.csv.rejected``
    with a warning, so its trial runs again once and the table stays well formed. A table whose
    parameters differ, or whose criteria columns lack one asked for, belongs to another
    calibration and is refused."""

    FIXED = ["trial", "kind", "seed", "status", "wall_time_s"]

    def __init__(self, path: str | os.PathLike[str], params: list[str], criteria: list[str]) -> None:
        self.path = Path(path)
        self.params = list(params)
        self.criteria = list(criteria)
        self.trials: list[Trial] = []
        self.rejected = 0
        if self.path.exists() and self.path.stat().st_size > 0 and self._read():
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "w", newline="") as f:
            csv.writer(f).writerow(self.header)
            f.flush()
            os.fsync(f.fileno())

    @property
    def header(self) -> list[str]:
        return self.FIXED + self.params + self.criteria + ["misfit", "error"]

    def _parse(self, header: list[str], line: bytes) -> Trial | None:
        """The trial of one complete line, or None if it does not parse."""
        try:
            rows = list(csv.reader([line.decode("utf-8")]))
            if len(rows) != 1 or len(rows[0]) != len(header):
                return None
            d = dict(zip(header, rows[0]))
            return Trial(int(d["trial"]), d["kind"], int(d["seed"]), d["status"], _number(d["wall_time_s"]),
                         {p: float(d[p]) for p in self.params}, {c: _number(d[c]) for c in self.criteria}, d["error"])
        except (ValueError, KeyError, UnicodeDecodeError):
            return None

    def _read(self) -> bool:
        """Reads the table (repairing it, see the class text); False if it holds not even a
        complete header (a crash while it was created), to be started afresh."""
        data = self.path.read_bytes()
        lines = data.splitlines(keepends=True)
        if not lines or not lines[0].endswith(b"\n"):
            self._reject(lines, "a header cut by a crash")
            return False
        header = next(csv.reader([lines[0].decode("utf-8", errors="replace")]))
        ours = self.FIXED + self.params
        got = header[len(self.FIXED):-2] if len(header) >= len(ours) + 2 else []
        if header[:len(ours)] != ours or header[-2:] != ["misfit", "error"] or not set(self.criteria) <= set(got[len(self.params):]):
            raise parameter_error("out", str(self.path), "holds a trial table of another calibration (different parameters or criteria); "
                                  "use a new --out folder")
        self.criteria = got[len(self.params):]  # the table's order (targets may have changed since)
        good, bad = [lines[0]], []
        for line in lines[1:]:
            t = self._parse(header, line) if line.endswith(b"\n") else None
            if t is None:
                bad.append(line)
            else:
                good.append(line)
                self.trials.append(t)
        if bad:
            torn = "" if bad[-1].endswith(b"\n") else " (the last cut by a crash mid-write)"
            self._reject(bad, f"{len(bad)} unreadable line(s){torn}")
            write_atomic(self.path, b"".join(good))
        return True

    def _reject(self, lines: list[bytes], what: str) -> None:
        """Moves `lines` to ``<table>.rejected`` (appended) with a warning."""
        if not lines:
            return
        rej = self.path.with_name(self.path.name + ".rejected")
        with open(rej, "ab") as f:
            for line in lines:
                f.write(line if line.endswith(b"\n") else line + b"\n")
            f.flush()
            os.fsync(f.fileno())
        self.rejected += len(lines)
        warnings.warn(f"{self.path}: {what} moved to {rej}; the trial(s) will run again", RuntimeWarning, stacklevel=3)

    def append(self, t: Trial, misfit: float) -> None:
        row = [t.trial, t.kind, t.seed, t.status, f"{t.wall_time_s:.3f}"] + [repr(t.params[p]) for p in self.params]
        row += [repr(t.criteria.get(c, math.nan)) for c in self.criteria] + [repr(misfit), t.error.replace("\n", " ")]
        with open(self.path, "a", newline="") as f:
            csv.writer(f).writerow(row)
            f.flush()
            os.fsync(f.fileno())
        self.trials.append(t)

    def next_id(self) -> int:
        return max((t.trial for t in self.trials), default=-1) + 1
