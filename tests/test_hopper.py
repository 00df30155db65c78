"""A sink under a hopper: the mass it takes is the mass that left (conservation), and the steady
discharge of a flat-bottomed cylindrical hopper matches Beverloo's correlation
W = 0.58 ρ_b √g (D − 1.5 d)^{5/2} within ±20 % at two orifices of 6 and 10 particle diameters."""

from __future__ import annotations

import math

import pytest

from demcal.scenes.hopper import beverloo, hopper_discharge


def test_beverloo_closed_form() -> None:
    assert beverloo(0.024, 0.004, 1500.0) == pytest.approx(0.58 * 1500.0 * math.sqrt(9.81) * 0.018**2.5, rel=1e-12)
    assert beverloo(0.005, 0.004, 1500.0) == 0.0


def test_a_small_hopper_that_feeds_itself_conserves_mass() -> None:
    # The CI-sized version: 1 500 spheres in a 50 mm hopper, an orifice of 6 d, a source above
    # the bed feeding it at 0.1 kg/s: initial + inserted = present + removed.
    r = hopper_discharge(0.024, hopper_radius=0.025, fill_height=0.05, measure=(0.1, 0.35), feed_rate=0.1)
    print(f"small hopper: {r.n_particles} spheres, fed {r.inserted_mass:.4f} kg, rate {r.rate:.4f} kg/s, Beverloo {r.beverloo:.4f} kg/s, "
          f"ρ_b {r.bulk_density:.0f} kg/m³, R² {r.fit_r2:.3f}, {r.wall_time:.1f} s")
    assert r.mass_error < 1e-12
    assert r.removed_mass > 0.0 and r.inserted_mass > 0.02
    assert r.fit_r2 > 0.95, "a steady flow"
    assert 0.4 * r.beverloo < r.rate < 1.6 * r.beverloo


@pytest.mark.slow
@pytest.mark.parametrize("diameters", [6, 10])
def test_hopper_discharge_matches_beverloo(diameters: int) -> None:
    d = 0.004
    r = hopper_discharge(diameters * d, d=d)
    print(f"D = {diameters} d: {r.n_particles} spheres, rate {r.rate:.4f} kg/s, Beverloo {r.beverloo:.4f} kg/s "
          f"(ratio {r.rate / r.beverloo:.3f}), ρ_b {r.bulk_density:.0f} kg/m³, R² {r.fit_r2:.3f}, {r.wall_time:.0f} s")
    assert r.mass_error < 1e-12
    assert r.fit_r2 > 0.98
    assert r.rate == pytest.approx(r.beverloo, rel=0.2)
