"""Rolling-resistance models (SPEC §5): pick one with :func:`model`, list them with
:func:`available`.

>>> import demcal
>>> sim = demcal.Simulation(1e-5)
>>> m = sim.add_material(density=7860, youngs_modulus=2.4e5, poisson_ratio=0.25)
>>> sim.set_interaction(m, m, restitution=0.75, sliding_friction=0.75,
...                     rolling=demcal.rolling.model("C-modified", mu_r=0.0007))

Units: μ_r is dimensionless except for model ``B`` (viscous), where it is in s/m. Models
``A``, ``B``, ``C``, ``E`` and ``F`` scale the cap with R* (R/2 for equal spheres), as LIGGGHTS,
LAMMPS and EDEM Type C do; ``C-modified`` and ``D`` use each particle's own radius R, so for
equal spheres the same μ_r gives twice the torque. See ``docs/rolling_models.md``.

``mu_r_unit="m"`` (``"s"`` for ``B``) reads μ_r as a length, the torque arm itself, as the seed
paper's group-D equation has it: the cap becomes μ_r F_N in every model (the product μ_r·R of
the default reading is replaced by μ_r), so ``model("C-modified", mu_r=0.0007, mu_r_unit="m")``
caps each pellet's torque at 0.7 mm × F_N whatever its size.
"""

from __future__ import annotations

from typing import Any

from demcal._core import RollingModel, rolling_model, rolling_registry

__all__ = ["RollingModel", "model", "available", "KEYS"]

#: The model keys, in documentation order.
KEYS: tuple[str, ...] = tuple(m["key"] for m in rolling_registry())


def model(key: str, **params: Any) -> RollingModel:
    """A rolling model to pass as ``rolling=`` to :meth:`demcal.Simulation.set_interaction`.

    ``key`` is one of :data:`KEYS`; ``params`` are the model's coefficients (``mu_r`` and, where
    the model has them, ``eta_r``, ``j_n``, ``stiffness`` = ``"seed" | "ai2011" | "iwashita"``,
    ``k_roll``, ``gamma_roll``, and ``mu_r_unit`` = ``"1" | "m"``, ``"s/m" | "s"`` for ``B``).
    Anything else raises :class:`demcal.ParameterError` listing the
    valid choices.
    """
    return rolling_model(key, params)


def available() -> dict[str, dict[str, Any]]:
    """Every model: ``{key: {"group": ..., "params": {name: {"unit", "default", "doc"}}}}``."""
    out: dict[str, dict[str, Any]] = {}
    for m in rolling_registry():
        out[m["key"]] = {
            "group": m["group"],
            "params": {p["name"]: {"unit": p["unit"], "default": p["default"], "doc": p["doc"]} for p in m["params"]},
        }
    return out
