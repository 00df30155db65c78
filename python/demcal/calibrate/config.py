"""The calibration config: read from YAML (or a dict), checked completely before any run.

Every problem is reported with the offending key spelled as a path (``targets.beta_dd_deg.std``)
and the value, as a :class:`demcal.ParameterError`.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from demcal.errors import parameter_error
from demcal.scenes.registry import check_options, get_scene, scene_names

__all__ = ["CalibrationConfig", "Parameter", "Target", "ExecutorSpec", "load_config", "SCENES", "scene_criteria"]

TOP_KEYS = {"scene", "scene_options", "parameters", "targets", "budget", "replicates", "noise_replicates", "seed", "executor", "strategy",
            "start", "initial_points"}


#: The built-in scenes' names (aliases included), from :mod:`demcal.scenes.registry`.
SCENES = scene_names()


def scene_criteria(scene: str) -> list[str] | None:
    """The criteria a scene reports, or None for a user function (any name it returns)."""
    info = get_scene(scene)
    return None if info is None else list(info.criteria)


def resolve_function(spec: str) -> Callable[..., dict[str, float]]:
    """``"package.module:function"`` → the function (a user scene returning a dict of criteria)."""
    mod, _, name = spec.partition(":")
    try:
        f = getattr(importlib.import_module(mod), name)
    except (ImportError, AttributeError) as e:
        raise parameter_error("scene", spec, f"cannot import the scene function ({e}); use drawdown, lifting-cylinder or 'module:function'") from e
    if not callable(f):
        raise parameter_error("scene", spec, "is not callable")
    fn: Callable[..., dict[str, float]] = f
    return fn


def scene_keywords(scene: str) -> set[str] | None:
    """Keyword arguments a scene accepts (None: a user function taking **kwargs)."""
    info = get_scene(scene)
    if info is not None:
        return set(info.parameters())
    f = resolve_function(scene)
    sig = inspect.signature(f)
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in sig.parameters.values()):
        return None
    return set(sig.parameters)


@dataclass(frozen=True)
class Parameter:
    """A parameter to find: bounds and the resolution it is worth knowing to."""

    name: str
    min: float
    max: float
    resolution: float

    def snap(self, x: float) -> float:
        """The nearest point of the resolution grid inside the bounds."""
        k = round((x - self.min) / self.resolution)
        k = max(0, min(k, self.n_steps))
        return float(round(self.min + k * self.resolution, 12))

    @property
    def n_steps(self) -> int:
        return int(math.floor((self.max - self.min) / self.resolution + 1e-9))

    def grid(self) -> list[float]:
        return [float(round(self.min + k * self.resolution, 12)) for k in range(self.n_steps + 1)]


@dataclass(frozen=True)
class Target:
    """A lab criterion: mean, standard deviation (its scatter) and weight in the misfit."""

    name: str
    mean: float
    std: float
    weight: float = 1.0


@dataclass(frozen=True)
class ExecutorSpec:
    kind: str = "local"
    workers: int = 2
    address: str | None = None


@dataclass
class CalibrationConfig:
    """A checked calibration config (see ``docs/calibration.md``)."""

    scene: str
    scene_options: dict[str, Any]
    parameters: list[Parameter]
    targets: list[Target]
    budget: int = 24
    replicates: int = 2
    seed: int = 0
    executor: ExecutorSpec = field(default_factory=ExecutorSpec)
    strategy: str = "gp"
    start: dict[str, float] | None = None
    initial_points: int | None = None
    noise_replicates: int = 0
    """Extra packings of the first design point, run with the start: the criteria's noise, early."""

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.parameters]

    def columns(self) -> list[str]:
        """Criteria columns of the trial table: the targets first, then the scene's others."""
        known = scene_criteria(self.scene) or []
        t = [x.name for x in self.targets]
        return t + [c for c in known if c not in t]

    def as_dict(self) -> dict[str, Any]:
        return {
            "scene": self.scene,
            "scene_options": self.scene_options,
            "parameters": {p.name: {"min": p.min, "max": p.max, "resolution": p.resolution} for p in self.parameters},
            "targets": {t.name: {"mean": t.mean, "std": t.std, "weight": t.weight} for t in self.targets},
            "budget": self.budget,
            "replicates": self.replicates,
            "noise_replicates": self.noise_replicates,
            "seed": self.seed,
            "executor": {"kind": self.executor.kind, "workers": self.executor.workers, "address": self.executor.address},
            "strategy": self.strategy,
            "start": self.start,
            "initial_points": self.initial_points,
        }


def _number(key: str, v: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise parameter_error(key, v, "must be a finite number")
    if positive and v <= 0:
        raise parameter_error(key, v, "must be > 0")
    if nonneg and v < 0:
        raise parameter_error(key, v, "must be >= 0")
    return float(v)


def _integer(key: str, v: Any, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise parameter_error(key, v, f"must be an integer >= {lo}")
    return v


def _mapping(key: str, v: Any) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise parameter_error(key, v, "must be a mapping")
    return v


def _unknown(key: str, got: dict[str, Any], allowed: set[str]) -> None:
    extra = sorted(set(got) - allowed)
    if extra:
        where = f"{key}.{extra[0]}" if key else extra[0]
        raise parameter_error(where, got[extra[0]], f"unknown key; valid: {', '.join(sorted(allowed))}")


def _bed_cache_options(options: dict[str, Any], params: list[Parameter]) -> None:
    """Checks ``bed_cache`` (true: ``OUT/beds``, or a folder) and, when it is on, fixes the
    fill's friction so that every trial can reuse the bed: each calibrated friction that has no
    ``fill_*`` value is filled at the middle of its range, snapped to its resolution."""
    cache = options.get("bed_cache")
    if cache is None or cache is False:
        options.pop("bed_cache", None)
        return
    if not (cache is True or isinstance(cache, str)):
        raise parameter_error("scene_options.bed_cache", cache, "must be true (a beds folder in the output folder) or a folder path")
    by_name = {p.name: p for p in params}
    for name in ("mu_s", "mu_r"):
        if name in by_name and f"fill_{name}" not in options:
            p = by_name[name]
            options[f"fill_{name}"] = p.snap(0.5 * (p.min + p.max))


def load_config(source: str | os.PathLike[str] | dict[str, Any]) -> CalibrationConfig:
    """Reads and checks a config (a YAML file path or an already-parsed mapping)."""
    if isinstance(source, dict):
        raw = source
    else:
        import yaml

        path = Path(source)
        if not path.exists():
            raise parameter_error("config", str(path), "file not found")
        try:
            raw = yaml.safe_load(path.read_text())
        except yaml.YAMLError as e:
            raise parameter_error("config", str(path), f"is not valid YAML: {e}") from e
    raw = _mapping("config", raw)
    _unknown("", raw, TOP_KEYS)
    for k in ("scene", "parameters", "targets"):
        if k not in raw:
            raise parameter_error(k, None, "is required")
    scene = raw["scene"]
    if not isinstance(scene, str) or (scene not in SCENES and ":" not in scene):
        raise parameter_error("scene", scene, f"must be one of {', '.join(SCENES)} or 'module:function'")
    accepted = scene_keywords(scene)
    options = dict(_mapping("scene_options", raw.get("scene_options") or {}))
    if accepted is not None:
        _unknown("scene_options", options, accepted - {"seed", "threads"})
    if get_scene(scene) is not None:
        # Types checked (and YAML's strings such as 1e7 read as numbers) before anything runs;
        # bed_cache is the calibration's own (checked below).
        typed = check_options(scene, {k: v for k, v in options.items() if k != "bed_cache"}, where="scene_options.")
        options = {**typed, **({"bed_cache": options["bed_cache"]} if "bed_cache" in options else {})}
    if scene == "drawdown" and "rig" in options:
        from demcal.scenes.rig import Rig

        # Checked before anything runs; kept as plain data (STL paths made absolute) so every
        # trial builds the same rig wherever it runs.
        rig_source = options["rig"]
        if isinstance(rig_source, str) and rig_source.endswith((".yaml", ".yml")) and not isinstance(source, dict):
            rig_source = str((Path(source).parent / rig_source).resolve()) if not Path(rig_source).is_absolute() else rig_source
        options["rig"] = Rig.from_dict(rig_source, where="scene_options.rig").to_dict()
    params_raw = _mapping("parameters", raw["parameters"])
    if not params_raw:
        raise parameter_error("parameters", params_raw, "must name at least one parameter")
    params = []
    for name, spec in params_raw.items():
        key = f"parameters.{name}"
        if accepted is not None and name not in accepted:
            raise parameter_error(key, spec, f"is not a keyword of scene {scene}; valid: {', '.join(sorted(accepted - {'quick', 'seed', 'threads'}))}")
        if name in options:
            raise parameter_error(key, spec, "is also fixed in scene_options; give it in one place")
        spec = _mapping(key, spec)
        _unknown(key, spec, {"min", "max", "resolution"})
        for k in ("min", "max", "resolution"):
            if k not in spec:
                raise parameter_error(f"{key}.{k}", None, "is required")
        lo = _number(f"{key}.min", spec["min"])
        hi = _number(f"{key}.max", spec["max"])
        res = _number(f"{key}.resolution", spec["resolution"], positive=True)
        if hi <= lo:
            raise parameter_error(f"{key}.max", hi, f"must be greater than min = {lo}")
        if res > hi - lo:
            raise parameter_error(f"{key}.resolution", res, f"is coarser than the range {hi - lo}")
        params.append(Parameter(name, lo, hi, res))
    if scene == "drawdown":
        _bed_cache_options(options, params)
    targets_raw = _mapping("targets", raw["targets"])
    if not targets_raw:
        raise parameter_error("targets", targets_raw, "must name at least one criterion")
    known = scene_criteria(scene)
    targets = []
    for name, spec in targets_raw.items():
        key = f"targets.{name}"
        if known is not None and name not in known:
            raise parameter_error(key, spec, f"is not a criterion of scene {scene}; valid: {', '.join(known)}")
        spec = _mapping(key, spec)
        _unknown(key, spec, {"mean", "std", "weight"})
        for k in ("mean", "std"):
            if k not in spec:
                raise parameter_error(f"{key}.{k}", None, "is required")
        targets.append(Target(name, _number(f"{key}.mean", spec["mean"]), _number(f"{key}.std", spec["std"], positive=True),
                              _number(f"{key}.weight", spec.get("weight", 1.0), nonneg=True)))
    if sum(t.weight for t in targets) <= 0:
        raise parameter_error("targets", "weights", "at least one weight must be > 0")
    budget = _integer("budget", raw.get("budget", 24), 1)
    replicates = _integer("replicates", raw.get("replicates", 2), 0)
    if replicates >= budget:
        raise parameter_error("replicates", replicates, f"must be below the budget ({budget})")
    # The early noise estimate: three extra packings (three degrees of freedom) when the budget
    # leaves nine search runs beside them.
    noise_replicates = _integer("noise_replicates", raw.get("noise_replicates", 3 if budget - replicates >= 12 else 0), 0)
    if replicates + noise_replicates >= budget:
        raise parameter_error("noise_replicates", noise_replicates, f"with replicates = {replicates} must be below the budget ({budget})")
    seed = _integer("seed", raw.get("seed", 0), 0)
    ex_raw = _mapping("executor", raw.get("executor") or {"kind": "local"})
    _unknown("executor", ex_raw, {"kind", "workers", "address"})
    kind = ex_raw.get("kind", "local")
    if kind not in ("local", "dask"):
        raise parameter_error("executor.kind", kind, "must be local or dask")
    workers = _integer("executor.workers", ex_raw.get("workers", 2), 1)
    address = ex_raw.get("address")
    if address is not None and not isinstance(address, str):
        raise parameter_error("executor.address", address, "must be a scheduler address such as tcp://host:8786")
    if kind == "local" and address is not None:
        raise parameter_error("executor.address", address, "only for kind: dask")
    if kind == "dask" and importlib.util.find_spec("distributed") is None:
        # Refused here, before the output folder is written, not when the first batch starts.
        raise parameter_error("executor.kind", kind, "needs the optional extra: pip install demcal[cluster]")
    strategy = raw.get("strategy", "gp")
    if strategy not in ("gp", "grid"):
        raise parameter_error("strategy", strategy, "must be gp (surrogate-guided) or grid (the seed's trial and error)")
    start = raw.get("start")
    if start is not None:
        start = _mapping("start", start)
        _unknown("start", start, {p.name for p in params})
        for p in params:
            v = _number(f"start.{p.name}", start.get(p.name, 0.5 * (p.min + p.max)))
            if not p.min <= v <= p.max:
                raise parameter_error(f"start.{p.name}", v, f"must lie in [{p.min}, {p.max}]")
            start[p.name] = v
    init = raw.get("initial_points")
    if init is not None:
        init = _integer("initial_points", init, 1)
    return CalibrationConfig(scene=scene, scene_options=options, parameters=params, targets=targets, budget=budget,
                             replicates=replicates, seed=seed, executor=ExecutorSpec(kind, workers, address), strategy=strategy,
                             start=start, initial_points=init, noise_replicates=noise_replicates)

