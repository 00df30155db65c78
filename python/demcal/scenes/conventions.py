"""How a scene reads the seed's rolling friction, shared by every scene.

The seed gives μ_r = 0.0007 and calls it a coefficient, but only a length (the torque arm, m)
gives the heaps and flows it reports (``docs/drawdown.md``): the ``seed`` convention reads μ_r
as a length, ``per-radius`` as the dimensionless coefficient of the rolling models. One
function builds a scene's rolling model under a convention, so the draw-down and the lifting
cylinder read the same number the same way.
"""

from __future__ import annotations

from typing import Any

import demcal.rolling
from demcal.errors import parameter_error

__all__ = ["CONVENTIONS", "mu_r_unit_of", "rolling_model"]

#: The readings of μ_r a scene can take.
CONVENTIONS: dict[str, dict[str, Any]] = {"seed": {"mu_r_unit": "m"}, "per-radius": {"mu_r_unit": "1"}}


def mu_r_unit_of(convention: str, mu_r_unit: str | None) -> str:
    """The unit μ_r is read in: `mu_r_unit` if given, else the convention's."""
    if convention not in CONVENTIONS:
        raise parameter_error("convention", convention, f"valid: {', '.join(CONVENTIONS)}")
    return str(CONVENTIONS[convention]["mu_r_unit"]) if mu_r_unit is None else mu_r_unit


def rolling_model(key: str, mu_r: float, unit: str, eta_r: float, j_n: float) -> Any:
    """The rolling model `key` with μ_r read in `unit` (None for ``none``); C and C-modified
    take the seed's η_r and J_n. B's μ_r is a viscous coefficient, so its readings are s/m
    (per radius) or s (a length)."""
    if key == "none":
        return None
    params: dict[str, Any] = {"mu_r": mu_r}
    if key == "B":
        unit = {"1": "s/m", "m": "s"}.get(unit, unit)
    if unit not in ("1", "s/m"):
        params["mu_r_unit"] = unit
    if key in ("C", "C-modified"):
        params.update(eta_r=eta_r, j_n=j_n)
    return demcal.rolling.model(key, **params)
