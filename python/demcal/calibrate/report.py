"""What a calibration found: best.json, the acceptable region, the noise estimate, and plots."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from demcal.calibrate.config import CalibrationConfig
from demcal.calibrate.search import Surrogate, candidates, criteria_matrix, misfit, noise_estimate, within, z_scores
from demcal.calibrate.trials import Trial, TrialTable

__all__ = ["CalibrationResult", "write_report"]


@dataclass
class CalibrationResult:
    """The outcome; ``best.json`` holds the same."""

    best_params: dict[str, float]
    best_criteria: dict[str, float]
    best_misfit: float
    best_z: dict[str, float]
    within_scatter: bool
    runs: int
    failed: int
    runs_to_within: int | None
    acceptable_region: dict[str, Any]
    noise: dict[str, float]
    wall_time_s: float
    out: str
    plots: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    """What the calibration should say besides its numbers (a config changed on resume, a
    repaired table)."""

    def table(self) -> str:
        lines = ["best parameters: " + ", ".join(f"{k} = {v:.6g}" for k, v in self.best_params.items())]
        lines.append(f"{'criterion':<16} {'DEM':>10} {'z':>7} {'noise sd':>9}")
        for k, v in self.best_criteria.items():
            if k in self.best_z:
                lines.append(f"{k:<16} {v:>10.4g} {self.best_z[k]:>7.2f} {self.noise.get(k, math.nan):>9.3g}")
        verdict = "all within the lab scatter" if self.within_scatter else "NOT all within the lab scatter"
        lines.append(f"misfit {self.best_misfit:.3g} ({verdict}); {self.runs} runs ({self.failed} failed)"
                     + (f", within the scatter after {self.runs_to_within}" if self.runs_to_within else ""))
        reg = self.acceptable_region
        if reg.get("points"):
            ext = ", ".join(f"{k} in [{a:.6g}, {b:.6g}]" for k, (a, b) in reg["extent"].items())
            lines.append(f"acceptable region (consistent with the targets within scatter plus noise, predicted or run): {reg['points']} grid points "
                         f"({100 * reg.get('fraction', math.nan):.1f} % of the box), {ext}")
        else:
            lines.append("acceptable region: empty on the grid (no parameter set is predicted consistent with the targets)")
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


def _region(cfg: CalibrationConfig, model: Surrogate | None, runs_within: list[Trial]) -> tuple[dict[str, Any], np.ndarray, np.ndarray]:
    """Grid points consistent with the targets within the lab scatter plus the packing noise and
    the surrogate's uncertainty (:meth:`Surrogate.acceptable`), together with the runs measured
    within the scatter."""
    if model is None:
        return {"points": 0, "extent": {}, "fraction": 0.0}, np.zeros((0, len(cfg.parameters))), np.zeros(0, bool)
    cand = candidates(cfg, limit=40000)
    ok = model.acceptable(cand)
    for t in runs_within:
        ok |= np.all(np.abs(cand - np.array([t.params[n] for n in cfg.names])) < 1e-12, axis=1)
    pts = cand[ok]
    extent = {p.name: (float(pts[:, k].min()), float(pts[:, k].max())) for k, p in enumerate(cfg.parameters)} if len(pts) else {}
    return {"points": int(ok.sum()), "fraction": float(ok.mean()), "extent": extent,
            "runs_within": len(runs_within),
            "note": "grid points whose GP-predicted criteria are consistent with the targets at 95 % (chi-square over the criteria; "
                    "variance = lab sd^2 + packing noise^2 + GP uncertainty^2), and the runs measured within the lab scatter"}, cand, ok


def write_report(cfg: CalibrationConfig, table: TrialTable, out: Path, progress: bool = True, notes: list[str] | None = None) -> CalibrationResult:
    targets = cfg.targets
    search = [t for t in table.trials if t.kind != "replicate"]
    ok = [t for t in search if t.ok]
    failed = sum(1 for t in table.trials if not t.ok)
    if not ok:
        res = CalibrationResult({}, {}, math.inf, {}, False, len(table.trials), failed, None, {"points": 0, "extent": {}}, {},
                                float(sum(t.wall_time_s for t in table.trials if math.isfinite(t.wall_time_s))), str(out),
                                notes=list(notes or []))
        (out / "best.json").write_text(json.dumps(asdict(res), indent=2, default=float))
        return res
    best = min(ok, key=lambda t: misfit(t.criteria, targets))
    runs_to = next((k + 1 for k, t in enumerate(sorted(search, key=lambda t: t.trial)) if t.ok and within(t.criteria, targets)), None)
    measured = noise_estimate(table.trials, targets, cfg.names)  # pooled over every replicated point
    noise = {k: sd for k, (sd, _) in measured.items()}
    model = None
    if len(ok) >= 3:
        data = [t for t in table.trials if t.ok]
        x = np.array([[t.params[n] for n in cfg.names] for t in data])
        y = criteria_matrix(data, targets)
        model = Surrogate(cfg, x, y, measured)
    region, cand, acc = _region(cfg, model, [t for t in ok if within(t.criteria, targets)])
    with open(out / "acceptable_region.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cfg.names + [f"predicted_{t.name}" for t in targets])
        if model is not None and acc.any():
            mu, _ = model.predict(cand[acc])
            for p, m in zip(cand[acc], mu):
                w.writerow([repr(float(v)) for v in p] + [f"{v:.6g}" for v in m])
    z = z_scores(best.criteria, targets)
    res = CalibrationResult(
        best_params=dict(best.params), best_criteria={k: v for k, v in best.criteria.items() if math.isfinite(v)},
        best_misfit=misfit(best.criteria, targets), best_z={t.name: float(v) for t, v in zip(targets, z)},
        within_scatter=within(best.criteria, targets), runs=len(table.trials), failed=failed, runs_to_within=runs_to,
        acceptable_region=region, noise=noise, wall_time_s=float(sum(t.wall_time_s for t in table.trials if math.isfinite(t.wall_time_s))),
        out=str(out), notes=list(notes or []))
    res.plots = _plots(cfg, table, out, model, best)
    (out / "best.json").write_text(json.dumps(asdict(res), indent=2, default=float))
    if progress:
        print(res.table(), flush=True)
    return res


def _plots(cfg: CalibrationConfig, table: TrialTable, out: Path, model: Surrogate | None, best: Trial) -> list[str]:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    targets, names = cfg.targets, cfg.names
    trials = sorted(table.trials, key=lambda t: t.trial)
    ok = [t for t in trials if t.ok]
    written = []
    # Each criterion against each parameter, the lab band, and the GP through the best point.
    fig, axes = plt.subplots(len(targets), len(names), figsize=(3.6 * len(names), 2.6 * len(targets)), squeeze=False)
    for i, tg in enumerate(targets):
        for j, p in enumerate(cfg.parameters):
            ax = axes[i][j]
            ax.axhspan(tg.mean - tg.std, tg.mean + tg.std, color="tab:green", alpha=0.2, label="lab mean ± sd")
            ax.axhline(tg.mean, color="tab:green", lw=1)
            xs = [t.params[p.name] for t in ok]
            ys = [t.criteria[tg.name] for t in ok]
            ax.scatter(xs, ys, s=14, c="k", zorder=3, label="DEM runs")
            if model is not None:
                line = np.tile([best.params[n] for n in names], (200, 1)).astype(float)
                line[:, j] = np.linspace(p.min, p.max, 200)
                mu, sd = model.predict(line)
                ax.plot(line[:, j], mu[:, i], color="tab:blue", lw=1.2, label="GP through best")
                ax.fill_between(line[:, j], mu[:, i] - sd[:, i], mu[:, i] + sd[:, i], color="tab:blue", alpha=0.15)
            ax.set_xlabel(p.name)
            ax.set_ylabel(tg.name)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "criteria_vs_parameters.png", dpi=110)
    plt.close(fig)
    written.append(str(out / "criteria_vs_parameters.png"))
    # Misfit map over the first two parameters (mu_s across, mu_r up when both are present).
    if len(names) >= 2 and model is not None:
        ix = names.index("mu_s") if "mu_s" in names else 0
        iy = names.index("mu_r") if "mu_r" in names else (1 if ix == 0 else 0)
        px, py = cfg.parameters[ix], cfg.parameters[iy]
        gx, gy = np.meshgrid(np.linspace(px.min, px.max, 80), np.linspace(py.min, py.max, 80))
        pts = np.tile([best.params[n] for n in names], (gx.size, 1)).astype(float)
        pts[:, ix], pts[:, iy] = gx.ravel(), gy.ravel()
        mf = model.predicted_misfit(pts).reshape(gx.shape)
        acc = model.acceptable(pts).reshape(gx.shape)
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
        cs = ax.contourf(gx, gy, np.log10(np.maximum(mf, 1e-3)), levels=20, cmap="viridis")
        fig.colorbar(cs, label="log10 predicted misfit")
        if acc.any() and not acc.all():
            ax.contour(gx, gy, acc.astype(float), levels=[0.5], colors="w", linewidths=1.5)
        ax.scatter([t.params[px.name] for t in ok], [t.params[py.name] for t in ok], c="r", s=16, label="DEM runs")
        bad = [t for t in trials if not t.ok]
        if bad:
            ax.scatter([t.params[px.name] for t in bad], [t.params[py.name] for t in bad], marker="x", c="k", label="failed")
        ax.scatter([best.params[px.name]], [best.params[py.name]], marker="*", s=180, c="w", edgecolors="k", label="best")
        ax.set_xlabel(px.name)
        ax.set_ylabel(py.name)
        ax.set_title("misfit (white line: acceptable region)")
        ax.legend(fontsize=7, loc="upper right")
        fig.tight_layout()
        fig.savefig(out / "misfit_map.png", dpi=110)
        plt.close(fig)
        written.append(str(out / "misfit_map.png"))
    # Convergence: each run's misfit and the best so far.
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    m = [misfit(t.criteria, targets) if t.ok else math.nan for t in trials if t.kind != "replicate"]
    ax.semilogy(range(1, len(m) + 1), m, "o", ms=4, label="run")
    ax.semilogy(range(1, len(m) + 1), np.fmin.accumulate(np.where(np.isnan(m), np.inf, m)), "-", label="best so far")
    ax.axhline(1.0, color="tab:green", ls="--", lw=1, label="misfit 1 (one sd on average)")
    ax.set_xlabel("DEM run")
    ax.set_ylabel("misfit")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "convergence.png", dpi=110)
    plt.close(fig)
    written.append(str(out / "convergence.png"))
    return written
