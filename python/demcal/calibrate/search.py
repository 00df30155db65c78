"""Where to run next: a space-filling start, then Gaussian-process-guided proposals; or the
seed paper's one-step-at-a-time grid search, for comparison.

Misfit: the weighted mean of squared z-scores, Σ w_k ((y_k − μ_k)/σ_k)² / Σ w_k, with μ_k and
σ_k the lab mean and standard deviation of criterion k. "Within the lab scatter" means every
|z_k| ≤ 1.

Surrogate: one scikit-learn Gaussian process per target criterion on the parameters scaled to
[0, 1] (Matérn 5/2 with a length scale per parameter, plus a white-noise term for the packing
noise of DEM criteria; hyper-parameters by maximum likelihood with seeded restarts). Packing
noise is not structure: the length scales cannot fall below two resolution steps of their
parameter, and once replicate packings have been run (:func:`noise_estimate`) each criterion's
white noise is held within a factor of two of its measured standard deviation, so the GP cannot
explain the packing-to-packing spread by wiggles along a parameter. The acceptable region
(:meth:`Surrogate.acceptable`) is the set of grid points consistent with the targets within the
lab scatter plus that noise plus the surrogate's own uncertainty, at 95 % (a χ² test over the
criteria). The
misfit is not Gaussian under independent Gaussian criteria, so its expected improvement is
estimated by Monte Carlo (a fixed set of normal draws, so proposals are reproducible). A batch
is proposed by the kriging believer: each proposal is added to the data at its predicted
criteria before the next is chosen, so one batch spreads out. Proposals lie on the resolution
grid and are never a point already run or running.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, Sequence

import numpy as np

from demcal.calibrate.config import CalibrationConfig, Parameter, Target

__all__ = ["misfit", "z_scores", "within", "unreliable", "criteria_matrix", "noise_estimate", "UNRELIABLE_WHEN", "initial_design", "Surrogate",
           "propose", "GridSearch"]


def z_scores(criteria: dict[str, float], targets: Sequence[Target]) -> np.ndarray:
    return np.array([(criteria.get(t.name, math.nan) - t.mean) / t.std for t in targets])


#: Criteria a run reports as unreliable through a flag of its own: while the flag is set (> 0.5)
#: the named criteria are left out of that run's misfit and out of the surrogates (the draw-down's
#: β_DD when its flank runs from the lower box's wall to the outlet: an angle set by the box).
UNRELIABLE_WHEN = {"beta_geometry_bound": ("beta_dd_deg", "beta_dd_left_deg", "beta_dd_right_deg")}


def unreliable(criteria: dict[str, float]) -> set[str]:
    """The criteria this run's own flags mark as unreliable."""
    out: set[str] = set()
    for flag, names in UNRELIABLE_WHEN.items():
        v = criteria.get(flag)
        if v is not None and math.isfinite(v) and v > 0.5:
            out.update(names)
    return out


def misfit(criteria: dict[str, float], targets: Sequence[Target]) -> float:
    """Weighted mean squared z-score of the targets, those the run marks unreliable left out
    (infinite when none is left or a reliable one is missing)."""
    z = z_scores(criteria, targets)
    skip = unreliable(criteria)
    w = np.array([0.0 if t.name in skip else t.weight for t in targets])
    if np.sum(w) <= 0 or not np.all(np.isfinite(z[w > 0])):
        return math.inf
    return float(np.sum(w[w > 0] * z[w > 0] ** 2) / np.sum(w))


def within(criteria: dict[str, float], targets: Sequence[Target]) -> bool:
    """Every criterion within its lab standard deviation (an unreliable one never is)."""
    z = z_scores(criteria, targets)
    if unreliable(criteria) & {t.name for t in targets}:
        return False
    return bool(np.all(np.isfinite(z)) and np.all(np.abs(z) <= 1.0))


def criteria_matrix(trials: Sequence[Any], targets: Sequence[Target]) -> np.ndarray:
    """The targets' values of finished trials (rows), NaN where a run marks one unreliable."""
    rows = []
    for t in trials:
        skip = unreliable(t.criteria)
        rows.append([math.nan if tg.name in skip else t.criteria[tg.name] for tg in targets])
    return np.array(rows, float).reshape(len(rows), len(targets))


def noise_estimate(trials: Sequence[Any], targets: Sequence[Target], names: Sequence[str]) -> dict[str, tuple[float, int]]:
    """Each target criterion's packing noise: the pooled standard deviation of the finished runs
    that share a parameter point (replicate packings), with its degrees of freedom. Criteria no
    point has two reliable values of are left out."""
    groups: dict[tuple[float, ...], list[Any]] = {}
    for t in trials:
        if t.ok:
            groups.setdefault(tuple(round(float(t.params[n]), 12) for n in names), []).append(t)
    out: dict[str, tuple[float, int]] = {}
    for tg in targets:
        ss, dof = 0.0, 0
        for g in groups.values():
            v = [t.criteria[tg.name] for t in g if tg.name not in unreliable(t.criteria) and math.isfinite(t.criteria.get(tg.name, math.nan))]
            if len(v) >= 2:
                ss += float(np.sum((np.array(v) - np.mean(v)) ** 2))
                dof += len(v) - 1
        if dof > 0:
            out[tg.name] = (math.sqrt(ss / dof), dof)
    return out


def to_unit(x: np.ndarray, params: Sequence[Parameter]) -> np.ndarray:
    lo = np.array([p.min for p in params])
    hi = np.array([p.max for p in params])
    out: np.ndarray = (np.atleast_2d(x) - lo) / (hi - lo)
    return out


def from_unit(u: np.ndarray, params: Sequence[Parameter]) -> np.ndarray:
    lo = np.array([p.min for p in params])
    hi = np.array([p.max for p in params])
    out: np.ndarray = lo + np.atleast_2d(u) * (hi - lo)
    return out


def snap(x: np.ndarray, params: Sequence[Parameter]) -> tuple[float, ...]:
    return tuple(p.snap(float(v)) for p, v in zip(params, x))


def initial_design(cfg: CalibrationConfig, n: int) -> list[tuple[float, ...]]:
    """n distinct points of a scrambled Latin hypercube (scipy.stats.qmc, optimised for
    centred discrepancy), snapped to the resolution grid; seeded by the config's seed."""
    from scipy.stats import qmc

    d = len(cfg.parameters)
    out: list[tuple[float, ...]] = []
    rng_seed = cfg.seed
    total = math.prod(p.n_steps + 1 for p in cfg.parameters)
    n = min(n, total)
    while len(out) < n:
        lhs = qmc.LatinHypercube(d=d, seed=rng_seed, optimization="random-cd")
        for u in lhs.random(max(n, 2)):
            pt = snap(from_unit(u, cfg.parameters)[0], cfg.parameters)
            if pt not in out:
                out.append(pt)
            if len(out) == n:
                break
        rng_seed += 1000
    return out


def candidates(cfg: CalibrationConfig, limit: int = 20000) -> np.ndarray:
    """Every point of the resolution grid if there are at most `limit`, else a Sobol sample of it."""
    grids = [p.grid() for p in cfg.parameters]
    total = math.prod(len(g) for g in grids)
    if total <= limit:
        mesh = np.meshgrid(*grids, indexing="ij")
        return np.column_stack([m.ravel() for m in mesh])
    from scipy.stats import qmc

    u = qmc.Sobol(d=len(grids), scramble=True, seed=cfg.seed).random_base2(int(math.log2(limit)))
    pts = {snap(x, cfg.parameters) for x in from_unit(u, cfg.parameters)}
    return np.array(sorted(pts))


class Surrogate:
    """One Gaussian process per target criterion, fitted on the finished trials."""

    def __init__(self, cfg: CalibrationConfig, x: np.ndarray, y: np.ndarray, noise: dict[str, tuple[float, int]] | None = None) -> None:
        """`noise`: measured packing noise per criterion (:func:`noise_estimate`); a criterion
        without it has its white noise fitted freely."""
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

        self.cfg = cfg
        self.targets = cfg.targets
        u = to_unit(x, cfg.parameters)
        # The finest structure a GP may fit: two resolution steps of each parameter.
        floor = [max(0.03, 2.0 * p.resolution / (p.max - p.min)) for p in cfg.parameters]
        self.models: list[Any] = []
        self.noise_sd = np.zeros(len(self.targets))
        for k, t in enumerate(self.targets):
            rows = np.isfinite(y[:, k])  # runs that mark this criterion unreliable are left out
            if rows.sum() < 2:
                # Nothing to learn from (e.g. beta_DD geometry-bound in every run so far): the
                # criterion is left out of the predictions (predicted on target, no spread).
                self.models.append(None)
                continue
            scale = float(np.std(y[rows, k])) if rows.sum() > 1 else 0.0
            scale = scale if scale > 0 else 1.0
            measured = (noise or {}).get(t.name)
            if measured is not None and measured[0] > 0:
                v = min(max((measured[0] / scale) ** 2, 1e-6), 1.0)
                white = WhiteKernel(v, "fixed")
            else:
                white = WhiteKernel(1e-2, (1e-6, 1.0))
            kernel = ConstantKernel(1.0, (1e-3, 1e3)) * Matern(length_scale=[max(0.3, f) for f in floor],
                                                               length_scale_bounds=[(f, 10.0) for f in floor], nu=2.5) + white
            gp = GaussianProcessRegressor(kernel=kernel, normalize_y=True, n_restarts_optimizer=4, random_state=cfg.seed)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                gp.fit(u[rows], y[rows, k])
            self.models.append(gp)
            self.noise_sd[k] = math.sqrt(float(gp.kernel_.k2.noise_level)) * scale
        self._u, self._y = u, y

    def predict(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean and standard deviation of each criterion at points x (rows): arrays (n, n_targets)."""
        u = to_unit(x, self.cfg.parameters)
        mus, sds = [], []
        for gp, t in zip(self.models, self.targets):
            if gp is None:
                m, s = np.full(len(u), t.mean), np.zeros(len(u))
            else:
                m, s = gp.predict(u, return_std=True)
            mus.append(m)
            sds.append(s)
        return np.column_stack(mus), np.column_stack(sds)

    def modelled(self) -> np.ndarray:
        """Which targets have a model (and a weight): the ones the region is tested on."""
        return np.array([gp is not None and t.weight > 0 for gp, t in zip(self.models, self.targets)])

    def believer(self, x_new: np.ndarray) -> "Surrogate":
        """The same kernels refitted (no re-optimisation) with `x_new` added at its predicted means."""
        from sklearn.gaussian_process import GaussianProcessRegressor

        mu, _ = self.predict(x_new)
        out = object.__new__(Surrogate)
        out.cfg, out.targets, out.noise_sd = self.cfg, self.targets, self.noise_sd
        out._u = np.vstack([self._u, to_unit(x_new, self.cfg.parameters)])
        out._y = np.vstack([self._y, mu])
        out.models = []
        for k, gp in enumerate(self.models):
            if gp is None:
                out.models.append(None)
                continue
            g = GaussianProcessRegressor(kernel=gp.kernel_, normalize_y=True, optimizer=None)
            rows = np.isfinite(out._y[:, k])
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                g.fit(out._u[rows], out._y[rows, k])
            out.models.append(g)
        return out

    def misfit_samples(self, x: np.ndarray, draws: np.ndarray) -> np.ndarray:
        """Misfit at x for each normal draw (draws: (S, n_targets)) → (n, S)."""
        mu, sd = self.predict(x)
        t_mean = np.array([t.mean for t in self.targets])
        t_std = np.array([t.std for t in self.targets])
        w = np.array([t.weight for t in self.targets])
        y = mu[:, None, :] + sd[:, None, :] * draws[None, :, :]
        z = (y - t_mean) / t_std
        out: np.ndarray = np.einsum("nsk,k->ns", z * z, w) / w.sum()
        return out

    def predicted_misfit(self, x: np.ndarray) -> np.ndarray:
        mu, _ = self.predict(x)
        return np.array([misfit(dict(zip([t.name for t in self.targets], row)), self.targets) for row in mu])

    def consistency(self, x: np.ndarray) -> np.ndarray:
        """Σ_k (μ_k − T_k)² / (σ_k² + s_k²(x)) over the weighted targets at points x: μ_k the GP's
        mean, T_k and σ_k the target's mean and lab sd, s_k the GP's predictive sd (its own
        uncertainty plus the packing noise of one run)."""
        mu, sd = self.predict(x)
        t_mean = np.array([t.mean for t in self.targets])
        t_std = np.array([t.std for t in self.targets])
        d2 = (mu - t_mean) ** 2 / (t_std**2 + sd**2)
        out: np.ndarray = np.sum(d2[:, self.modelled()], axis=1)
        return out

    def acceptable(self, x: np.ndarray, level: float = 0.95) -> np.ndarray:
        """Points consistent with the targets within scatter plus noise: :meth:`consistency` below
        the χ² quantile `level` for as many degrees of freedom as weighted targets."""
        from scipy.stats import chi2

        k = int(self.modelled().sum())
        if k == 0:
            return np.zeros(len(np.atleast_2d(x)), bool)
        return self.consistency(x) <= float(chi2.ppf(level, k))


def propose(cfg: CalibrationConfig, x: np.ndarray, y: np.ndarray, best: float, exclude: set[tuple[float, ...]], n: int,
            pending: Sequence[tuple[float, ...]] = (), noise: dict[str, tuple[float, int]] | None = None) -> list[tuple[float, ...]]:
    """n new grid points by expected improvement of the misfit over the best finished one
    (kriging believer for a batch and for the `pending` points still running); `noise` as for
    :class:`Surrogate`."""
    cand = candidates(cfg)
    keep = np.array([tuple(float(v) for v in c) not in exclude for c in cand])
    cand = cand[keep]
    if len(cand) == 0:
        return []
    model = Surrogate(cfg, x, y, noise)
    if len(pending):
        model = model.believer(np.array(pending, dtype=float))
    draws = np.random.default_rng(cfg.seed).standard_normal((256, len(cfg.targets)))
    out: list[tuple[float, ...]] = []
    for _ in range(min(n, len(cand))):
        m = model.misfit_samples(cand, draws)
        ei = np.maximum(best - m, 0.0).mean(axis=1)
        if ei.max() <= 1e-12 * max(best, 1e-12):
            k = int(np.argmin(m.mean(axis=1)))  # nothing to gain in expectation: exploit the mean
        else:
            k = int(np.argmax(ei))
        pt = tuple(float(v) for v in cand[k])
        out.append(pt)
        cand = np.delete(cand, k, axis=0)
        if len(cand) == 0:
            break
        model = model.believer(np.array([pt]))
    return out


class GridSearch:
    """The seed's trial and error, made systematic: from a start point, try one resolution step
    up and down in each parameter (a batch), move to the best neighbour if it lowers the misfit,
    stop when no neighbour does (a local minimum on the grid) or the budget is spent."""

    def __init__(self, cfg: CalibrationConfig) -> None:
        self.cfg = cfg
        start = cfg.start or {p.name: 0.5 * (p.min + p.max) for p in cfg.parameters}
        self.centre = tuple(p.snap(start[p.name]) for p in cfg.parameters)
        self.centre_misfit = math.inf
        self.done = False

    def neighbours(self) -> list[tuple[float, ...]]:
        out = []
        for k, p in enumerate(self.cfg.parameters):
            for s in (-1, 1):
                v = p.snap(self.centre[k] + s * p.resolution)
                if v != self.centre[k]:
                    pt = list(self.centre)
                    pt[k] = v
                    out.append(tuple(pt))
        return out

    def next_batch(self, results: dict[tuple[float, ...], float]) -> list[tuple[float, ...]]:
        """Points to run next given the misfits known so far (empty: finished)."""
        if self.centre not in results:
            return [self.centre]
        self.centre_misfit = results[self.centre]
        nb = self.neighbours()
        todo = [p for p in nb if p not in results]
        if todo:
            return todo
        best = min(nb, key=lambda p: results[p], default=None)
        if best is not None and results[best] < self.centre_misfit:
            self.centre = best
            return self.next_batch(results)
        self.done = True
        return []
