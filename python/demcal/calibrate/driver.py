"""The calibration loop: propose, run on an executor, record, stop, replicate, report."""

from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from pathlib import Path
from typing import Any, Callable

import numpy as np

from demcal.calibrate.config import CalibrationConfig, load_config
from demcal.calibrate.provenance import bind_table
from demcal.calibrate.search import GridSearch, criteria_matrix, initial_design, misfit, noise_estimate, propose, within
from demcal.calibrate.trials import Trial, TrialSpec, TrialTable, run_trial

__all__ = ["calibrate", "make_executor"]


def make_executor(cfg: CalibrationConfig) -> tuple[Executor, Callable[[], None], int | None]:
    """The executor the config asks for, a function that shuts it down, and the engine threads
    each trial should use (None: the engine's default)."""
    spec = cfg.executor
    if spec.kind == "local":
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # Spawned, not forked: the parent may hold engine threads (rayon) and a fork would copy
        # their locks mid-use.
        ex = ProcessPoolExecutor(max_workers=spec.workers, mp_context=multiprocessing.get_context("spawn"),
                                 initializer=exit_with_parent, initargs=(os.getpid(),))
        return ex, lambda: ex.shutdown(wait=False, cancel_futures=True), max(1, (os.cpu_count() or 1) // spec.workers)
    try:
        from distributed import Client, LocalCluster
    except ImportError as e:  # pragma: no cover - depends on the optional extra
        from demcal.errors import parameter_error

        raise parameter_error("executor.kind", "dask", "needs the optional extra: pip install demcal[cluster]") from e
    if spec.address:
        client = Client(spec.address)
        threads: int | None = None
        cluster = None
    else:
        cluster = LocalCluster(n_workers=spec.workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
        threads = max(1, (os.cpu_count() or 1) // spec.workers)

    def close() -> None:
        client.close()
        if cluster is not None:
            cluster.close()

    return client.get_executor(), close, threads


def exit_with_parent(parent: int) -> None:
    """A pool worker's initializer: the worker exits once its calibration process is gone (a
    SIGKILLed ``demcal calibrate`` leaves no orphan running trials nobody will record)."""
    import threading

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.25)
        os._exit(1)

    threading.Thread(target=watch, name="demcal-parent-watch", daemon=True).start()


class _Live:
    """The live table: one line per finished trial with done / running / failed, best, ETA."""

    def __init__(self, cfg: CalibrationConfig, enabled: bool) -> None:
        self.cfg, self.enabled, self.t0 = cfg, enabled, time.perf_counter()
        if enabled:
            names = " ".join(f"{n:>10}" for n in cfg.names)
            print(f"{'trial':>5} {'kind':>9} {'status':>8} {names} {'misfit':>9} {'best':>9}  done/run/failed  ETA", flush=True)

    def line(self, t: Trial, m: float, best: float, done: int, running: int, failed: int, remaining: int, workers: int, wall: list[float]) -> None:
        if not self.enabled:
            return
        per = float(np.mean(wall)) if wall else math.nan
        eta = per * math.ceil(remaining / max(workers, 1)) if remaining > 0 else 0.0
        eta_s = f"{eta / 60:.1f} min" if math.isfinite(eta) else "?"
        vals = " ".join(f"{t.params[n]:>10.5g}" for n in self.cfg.names)
        print(f"{t.trial:>5} {t.kind:>9} {t.status:>8} {vals} {m:>9.3g} {best:>9.3g}  {done:>4}/{running}/{failed}  {eta_s}", flush=True)


def _tuple(cfg: CalibrationConfig, params: dict[str, float]) -> tuple[float, ...]:
    return tuple(round(float(params[n]), 12) for n in cfg.names)


def calibrate(config: str | os.PathLike[str] | dict[str, Any] | CalibrationConfig, out: str | os.PathLike[str],
              executor: Executor | None = None, progress: bool = True, on_trial: Callable[[Trial], None] | None = None,
              threads: int | None = None, new: bool = False) -> Any:
    """Finds the parameters whose criteria match the lab targets; see ``docs/calibration.md``.

    Every finished run is appended to ``out/trials.csv`` at once; calling again with the same
    config and folder resumes without repeating a finished run. ``executor`` may be any
    ``concurrent.futures.Executor`` (default: the config's); ``on_trial`` is called after each
    recorded trial. Returns a :class:`~demcal.calibrate.report.CalibrationResult` and writes
    ``best.json``, ``acceptable_region.csv`` and the plots.
    """
    from demcal.calibrate.report import write_report

    cfg = config if isinstance(config, CalibrationConfig) else load_config(config)
    out, notes = bind_table(cfg, Path(out), new=new)
    table = TrialTable(out / "trials.csv", cfg.names, cfg.columns())
    if table.rejected:
        notes.append(f"{table.rejected} unreadable line(s) of trials.csv (a crash mid-write) were moved to trials.csv.rejected and run again")
    for n in notes:
        print(f"note: {n}", file=sys.stderr, flush=True)
    close: Callable[[], None] = lambda: None  # noqa: E731
    if executor is None:
        executor, close, auto_threads = make_executor(cfg)
        threads = threads if threads is not None else auto_threads
    workers = cfg.executor.workers
    live = _Live(cfg, progress)
    targets = cfg.targets
    criteria = tuple(cfg.columns())
    running: dict[Future[Trial], TrialSpec] = {}
    next_id = [table.next_id()]

    options = dict(cfg.scene_options)
    if options.get("bed_cache") is True:  # the filled beds are kept next to trials.csv
        options["bed_cache"] = str(out / "beds")

    def spec_for(pt: tuple[float, ...], kind: str, seed: int) -> TrialSpec:
        s = TrialSpec(next_id[0], kind, cfg.scene, dict(options), dict(zip(cfg.names, pt)), seed, threads, criteria,
                      tuple(t.name for t in targets))
        next_id[0] += 1
        return s

    def known() -> set[tuple[tuple[float, ...], int]]:
        k = {(_tuple(cfg, t.params), t.seed) for t in table.trials}
        k |= {(_tuple(cfg, s.params), s.seed) for s in running.values()}
        return k

    def search_trials() -> list[Trial]:
        return [t for t in table.trials if t.kind != "replicate"]

    def best_trial() -> Trial | None:
        ok = [t for t in search_trials() if t.ok]
        return min(ok, key=lambda t: misfit(t.criteria, targets)) if ok else None

    search_budget = cfg.budget - cfg.replicates - cfg.noise_replicates
    d = len(cfg.parameters)
    n_init = min(search_budget, cfg.initial_points or max(2 * d + 2, workers))
    grid = GridSearch(cfg) if cfg.strategy == "grid" else None
    design = initial_design(cfg, n_init) if grid is None else []

    def proposals(n: int) -> list[tuple[float, ...]]:
        seen = {p for p, s in known() if s == cfg.seed}
        if grid is not None:
            results = {_tuple(cfg, t.params): (misfit(t.criteria, targets) if t.ok else math.inf) for t in search_trials()}
            if any(_tuple(cfg, s.params) not in results for s in running.values() if s.kind != "replicate"):
                return []  # the grid moves only on complete batches
            return [p for p in grid.next_batch(results) if p not in seen][:n]
        todo = [p for p in design if p not in seen]
        if todo:
            return todo[:n]
        ok = [t for t in search_trials() if t.ok]
        if len(ok) < 2:
            more = initial_design(cfg, len(design) + n)  # failures so far: keep filling the space
            return [p for p in more if p not in seen][:n]
        data = [t for t in table.trials if t.ok]  # replicates are data too
        x = np.array([[t.params[nm] for nm in cfg.names] for t in data])
        y = criteria_matrix(data, targets)
        best = min(misfit(t.criteria, targets) for t in ok)
        pending = [_tuple(cfg, s.params) for s in running.values() if s.kind != "replicate"]
        return propose(cfg, x, y, best, seen, n, pending=pending, noise=noise_estimate(table.trials, targets, cfg.names))

    def record(f: Future[Trial], s: TrialSpec) -> Trial:
        try:
            t: Trial = f.result()
        except Exception as e:  # a worker died: recorded like a failed run
            t = Trial(s.trial, s.kind, s.seed, "failed", math.nan, dict(s.params), {}, f"{type(e).__name__}: {e}")
        m = misfit(t.criteria, targets) if t.ok else math.inf
        table.append(t, m)
        b = best_trial()
        walls = [x.wall_time_s for x in table.trials if math.isfinite(x.wall_time_s)]
        done = len(search_trials())
        failed = sum(1 for x in table.trials if not x.ok)
        remaining = max(0, search_budget - done - sum(1 for q in running.values() if q.kind != "replicate")) + cfg.replicates
        live.line(t, m, misfit(b.criteria, targets) if b else math.inf, len(table.trials), len(running), failed, remaining, workers, walls)
        if on_trial is not None:
            on_trial(t)
        return t

    def drain(block: bool) -> None:
        if not running:
            return
        finished, _ = wait(list(running), return_when=FIRST_COMPLETED, timeout=None if block else 0)
        for f in sorted(finished, key=lambda f: running[f].trial):
            s = running.pop(f)
            record(f, s)

    # The noise early: extra packings of the first design point, queued with the start.
    early = [(design[0], cfg.seed + r) for r in range(1, cfg.noise_replicates + 1)] if design else []

    try:
        # Search: keep every worker busy until a trial lies within the lab scatter, the grid
        # search ends, or the budget is spent.
        while True:
            b = best_trial()
            # Stop once a run lies within the lab scatter, but not before the space-filling
            # start is complete: the surrogate's acceptable region needs it.
            if b is not None and within(b.criteria, targets) and len(search_trials()) >= len(design):
                break
            n_search = len(search_trials()) + sum(1 for s in running.values() if s.kind != "replicate")
            room = min(workers - len(running), search_budget - n_search)
            if room > 0:
                for pt in proposals(room):
                    s = spec_for(pt, "search" if pt not in design else "design", cfg.seed)
                    running[executor.submit(run_trial, s)] = s
            if early and design[0] in {_tuple(cfg, s.params) for s in running.values()} | {_tuple(cfg, t.params) for t in table.trials}:
                for pt, seed in early:
                    if (pt, seed) not in known():
                        s = spec_for(pt, "replicate", seed)
                        running[executor.submit(run_trial, s)] = s
                early = []
            if not running:
                break
            drain(block=True)
        while running:
            drain(block=True)
        # Replicates at the best point with other packings: the noise of the criteria.
        b = best_trial()
        if b is not None and cfg.replicates:
            pt = _tuple(cfg, b.params)
            for r in range(1, cfg.replicates + 1):
                if (pt, cfg.seed + r) not in known():
                    s = spec_for(pt, "replicate", cfg.seed + r)
                    running[executor.submit(run_trial, s)] = s
            while running:
                drain(block=True)
    except KeyboardInterrupt:
        for f in running:
            f.cancel()
        close()
        print(f"\ninterrupted: {len(table.trials)} finished trials are in {table.path}; run the same command to resume", file=sys.stderr)
        raise
    close()
    return write_report(cfg, table, out, progress=progress, notes=notes)
