"""Adhesion between particles, and between particles and walls: pick a model with :func:`model`,
list them with :func:`available`. See ``docs/cohesion.md`` for the laws, units and conversions.

>>> import demcal
>>> sim = demcal.Simulation(1e-5)
>>> m = sim.add_material(density=2500, youngs_modulus=1e7, poisson_ratio=0.25)
>>> sim.set_interaction(m, m, restitution=0.5, sliding_friction=0.5,
...                     cohesion=demcal.cohesion.model("jkr", work=0.1))

Models and their one parameter:

- ``sjkr`` (LIGGGHTS ``cohesion sjkr``): F = k A while the spheres overlap, ``energy_density`` k
  in J/m³ (LIGGGHTS' ``cohesionEnergyDensity``), A the area of the circle where the spheres'
  surfaces meet, π (S² − d²)(d² − D²)/(4d²) with S = R_i + R_j, D = R_i − R_j, d the distance of
  the centres (π δ (2R − δ) on a wall).
- ``sjkr2`` (LIGGGHTS ``cohesion sjkr2``): the same with A = 2π δ (2R*).
- ``jkr`` (Johnson–Kendall–Roberts; LAMMPS ``granular ... jkr``): ``work`` of adhesion W in J/m²
  (W = 2γ for two like surfaces of surface energy γ). Replaces the Hertz law; the contact forms
  on touching and holds until stretched to −δ_c = −(3/4)(π² W² R*/E*²)^{1/3}; the largest pull it
  holds is F_c = (3/2) π W R*. Needs ``normal="hertz"``.
"""

from __future__ import annotations

from typing import Any

from demcal._core import CohesionModel, cohesion_model, cohesion_registry, jkr_closed_forms

__all__ = ["CohesionModel", "model", "available", "jkr", "KEYS"]

#: The model keys, in documentation order.
KEYS: tuple[str, ...] = ("none",) + tuple(m["key"] for m in cohesion_registry())


def model(key: str, **params: Any) -> CohesionModel:
    """An adhesion model to pass as ``cohesion=`` to :meth:`demcal.Simulation.set_interaction`.

    ``key`` is one of :data:`KEYS`; ``params`` its one coefficient (``energy_density`` in J/m³ for
    ``sjkr`` and ``sjkr2``, ``work`` in J/m² for ``jkr``). Anything else raises
    :class:`demcal.ParameterError` naming the valid choice.
    """
    return cohesion_model(key, params)


def available() -> dict[str, dict[str, Any]]:
    """Every model: ``{key: {"params": {name: {"unit", "doc"}}}}``."""
    out: dict[str, dict[str, Any]] = {"none": {"params": {}}}
    for m in cohesion_registry():
        out[m["key"]] = {"params": {m["param"]: {"unit": m["unit"], "doc": m["doc"]}}}
    return out


def jkr(work: float, radius: float, youngs: float, force: float | None = None) -> dict[str, float]:
    """The JKR closed forms of a contact of work of adhesion ``work`` (J/m²), effective radius
    ``radius`` (R*, m) and effective modulus ``youngs`` (E* = 1/((1−ν₁²)/E₁ + (1−ν₂²)/E₂), Pa):
    ``pull_off_force`` F_c (N), ``separation`` δ_c (m), ``rupture_radius`` and ``touch_radius``
    (the contact radius at −δ_c and at δ = 0, m), ``formation_loss`` (the energy a contact loses
    when it forms, J); with ``force`` (N, ≥ −F_c) also the ``contact_radius`` and ``overlap`` at
    which a load-controlled contact carries it (e.g. ``force = m g`` for a sphere resting on a
    plane)."""
    return jkr_closed_forms(work, radius, youngs, force)
