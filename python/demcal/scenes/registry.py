"""The scenes demcal runs by name: one registry read by the command line, the calibration
config and the trials.

Each scene is a class following :class:`Scene`: keyword-only parameters with defaults, a
``QUICK`` dict of the settings of its quick form, a ``CRITERIA`` tuple naming what its result's
``criteria()`` reports, and ``run(progress=...)``. :func:`check_options` checks a mapping of
scene keywords (a config file, ``--set key=value``, a calibration's ``scene_options``) against
the scene's signature and annotations before anything runs, converting what YAML or a command
line gives (``"1e7"``, ``1``) to the type the scene takes.
"""

from __future__ import annotations

import importlib
import inspect
import math
from dataclasses import dataclass
from typing import Any, ClassVar, Mapping, Protocol

from demcal.errors import parameter_error

__all__ = ["Scene", "SceneInfo", "SCENES", "ALIASES", "get_scene", "scene_names", "check_options"]


class SceneResult(Protocol):
    """What a scene's run returns."""

    def criteria(self) -> dict[str, Any]: ...


class Scene(Protocol):
    """A lab-test scene."""

    QUICK: ClassVar[dict[str, Any]]
    CRITERIA: ClassVar[tuple[str, ...]]

    def run(self, progress: bool = ...) -> SceneResult: ...


@dataclass(frozen=True)
class SceneInfo:
    """A registered scene: its command name, its class (imported when first needed) and what it
    is for."""

    name: str
    module: str
    cls_name: str
    summary: str

    def load(self) -> Any:
        """The scene's class."""
        return getattr(importlib.import_module(self.module), self.cls_name)

    @property
    def criteria(self) -> tuple[str, ...]:
        """The names its result's ``criteria()`` reports."""
        return tuple(self.load().CRITERIA)

    @property
    def quick(self) -> dict[str, Any]:
        """The settings of its quick form."""
        return dict(self.load().QUICK)

    def parameters(self) -> dict[str, inspect.Parameter]:
        """Its keyword parameters (and ``quick``), by name."""
        sig = inspect.signature(self.load().__init__)
        return {n: p for n, p in sig.parameters.items() if n != "self"}


SCENES: dict[str, SceneInfo] = {
    "drawdown": SceneInfo("drawdown", "demcal.scenes.drawdown", "DrawDown", "the draw-down test (SPEC §8): four criteria of a bed "
                          "discharged through an outlet"),
    "lifting-cylinder": SceneInfo("lifting-cylinder", "demcal.scenes.lifting", "LiftingCylinder", "a cylinder lifted off a bed: the "
                                  "heap's angle all around"),
}

#: Older names that keep working.
ALIASES = {"heap": "lifting-cylinder"}


def scene_names() -> tuple[str, ...]:
    """Every name a scene answers to (the registered ones, then the aliases)."""
    return tuple(SCENES) + tuple(ALIASES)


def get_scene(name: str) -> SceneInfo | None:
    """The scene registered as `name` (or an alias of it), or None."""
    return SCENES.get(ALIASES.get(name, name))


def _types(annotation: Any) -> list[str]:
    """The simple types an annotation string allows ("float | None" → ["float", "None"])."""
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", str(annotation))
    return [t.strip() for t in text.split("|")]


def _convert(key: str, value: Any, allowed: list[str]) -> Any:
    """`value` as the first of `allowed` it can be, or a ParameterError naming `key`."""
    if value is None and "None" in allowed:
        return None
    for t in allowed:
        if t == "bool" and isinstance(value, bool):
            return value
        if t == "bool" and isinstance(value, str) and value.lower() in ("true", "false"):
            return value.lower() == "true"
        if t == "int" and not isinstance(value, bool):
            if isinstance(value, int):
                return value
            if isinstance(value, float) and value.is_integer():
                return int(value)
            if isinstance(value, str):
                try:
                    return int(value)
                except ValueError:
                    pass
        if t == "float" and not isinstance(value, bool):
            if isinstance(value, (int, float)):
                return float(value)
            if isinstance(value, str):
                try:
                    return float(value)  # YAML 1.1 reads 1e7 (no dot) as a string
                except ValueError:
                    pass
        if t in ("str", "Path") and isinstance(value, str):
            return value
    known = [t for t in allowed if t in ("bool", "int", "float", "str", "Path", "None")]
    if len(known) < len(allowed):
        return value  # a richer type (a rig, a PSD): the scene checks it
    names = {"Path": "a path", "str": "a string", "float": "a number", "int": "an integer", "bool": "true or false", "None": "null"}
    raise parameter_error(key, value, "must be " + " or ".join(dict.fromkeys(names[t] for t in known)))


def check_options(scene: str, options: Mapping[str, Any], where: str = "") -> dict[str, Any]:
    """`options` checked against the keywords of `scene` and converted to their types: an
    unknown key, or a value of the wrong type, raises :class:`demcal.ParameterError` naming
    ``where`` + the key. ``quick: true`` is accepted by every scene."""
    info = get_scene(scene)
    if info is None:
        raise parameter_error("scene", scene, f"must be one of {', '.join(scene_names())}")
    params = info.parameters()
    out: dict[str, Any] = {}
    for key, value in options.items():
        name = f"{where}{key}"
        if key not in params:
            valid = ", ".join(sorted(params))
            raise parameter_error(name, value, f"is not a keyword of the {info.name} scene (valid: {valid})")
        annotation = params[key].annotation
        v = _convert(name, value, _types(annotation)) if annotation is not inspect.Parameter.empty else value
        if isinstance(v, float) and not math.isfinite(v):
            raise parameter_error(name, value, "must be finite")
        out[key] = v
    return out
