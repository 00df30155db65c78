"""A smooth stand-in for the draw-down's criteria, cheap enough to test the calibration machinery
(search, resume, executors) on its own. Trends as in the seed's Table 3: angles rise and masses
fall with mu_r and mu_s. `noise` adds a seed-dependent scatter like a new random packing."""

from __future__ import annotations

import numpy as np


def drawdown_like(mu_r: float = 0.0007, mu_s: float = 0.75, seed: int = 0, noise: float = 0.0, fail_above: float | None = None) -> dict:
    if fail_above is not None and mu_r > fail_above:
        raise RuntimeError(f"toy failure at mu_r = {mu_r}")
    rng = np.random.default_rng(seed)
    e = noise * rng.standard_normal(4)
    return {
        "beta_dd_deg": 18.0 + 9000.0 * mu_r + 12.0 * mu_s ** 1.5 + e[0],
        "phi_dd_deg": 22.0 + 6000.0 * mu_r + 16.0 * np.sqrt(mu_s) + e[1],
        "m_dd_kg": 75.0 - 12000.0 * mu_r - 18.0 * mu_s ** 2 + e[2],
        "mdot_dd_kg_s": 7.0 - 2000.0 * mu_r - 3.0 * mu_s + 0.1 * e[3],
    }


def slow(mu_r: float = 0.0007, mu_s: float = 0.75, seed: int = 0, sleep: float = 30.0) -> dict:
    """The toy after `sleep` seconds: a run that is still going when its calibration is killed."""
    import time

    time.sleep(sleep)
    return drawdown_like(mu_r, mu_s, seed)
