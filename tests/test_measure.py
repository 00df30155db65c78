"""The angle-of-repose extractor on synthetic heaps and craters of known angle, and the PSD."""

from __future__ import annotations

import math

import numpy as np
import pytest

import demcal
from demcal import measure
from demcal.psd import PSD, SEED_PELLETS


def synthetic_heap(angle_deg: float, seed: int, crater: bool = False, strays: int = 5, height: float = 0.3):
    """Polydisperse spheres (10–17 mm, the seed's PSD) whose tops trace a heap (or crater) of the
    given flank angle and height (0.3 m: about 20 surface bins per flank at 40°), with a rounded apex (radius 0.05 m), a floor layer beyond
    the toe, a random interior below the surface, and `strays` spheres floating above."""
    rng = np.random.default_rng(seed)
    t = math.tan(math.radians(angle_deg))
    h, rho, half = height, 0.05, 0.5

    def surface(x):
        s = np.maximum(h - t * np.abs(x), 0.0) if not crater else np.minimum(t * np.abs(x), h)
        if not crater:
            # Round the apex: a circle of radius rho tangent to both flanks.
            a = math.atan(t)
            xc = rho * math.sin(a)
            zc = h - rho / math.cos(a)
            cap = zc + np.sqrt(np.maximum(rho**2 - x**2, 0.0))
            s = np.where(np.abs(x) < xc, cap, s)
        return s + 0.012

    xs = np.arange(-half, half, 0.004)
    d = SEED_PELLETS.sample(len(xs), seed=seed)
    r = d / 2
    top = surface(xs) + rng.uniform(-0.002, 0.002, len(xs))
    pos = [np.column_stack([xs, rng.uniform(-0.03, 0.03, len(xs)), top - r])]
    rad = [r]
    # Interior: spheres whose tops lie at least one radius below the surface.
    n_in = 6000
    xi = rng.uniform(-half, half, n_in)
    di = SEED_PELLETS.sample(n_in, seed=seed + 1) / 2
    zi = rng.uniform(0, 1, n_in) * (surface(xi) - 2 * di)
    ok = zi > 0
    pos.append(np.column_stack([xi[ok], rng.uniform(-0.03, 0.03, ok.sum()), zi[ok] + di[ok]]))
    rad.append(di[ok])
    xsr = rng.uniform(-0.45, 0.45, strays)
    pos.append(np.column_stack([xsr, np.zeros(strays), surface(xsr) + 0.08]))
    rad.append(np.full(strays, 0.007))
    return np.concatenate(pos), np.concatenate(rad)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("angle", [20.0, 25.0, 30.0, 35.0, 40.0])
@pytest.mark.parametrize("kind", ["heap", "crater"])
def test_extractor_recovers_known_angles(angle, kind, seed):
    pos, rad = synthetic_heap(angle, seed=100 * seed + int(angle), crater=kind == "crater")
    prof = measure.surface_profile(pos, rad, bin_width=0.014, x_range=(-0.5, 0.5))
    assert prof.strays >= 3, "floating spheres are detected"
    left, right = measure.flank_angles(prof, kind=kind)
    for f in (left, right):
        assert f.ok, f
        assert f.angle_deg == pytest.approx(angle, abs=0.5), (f.side, f.angle_deg)


def test_mass_in_region_and_flow_rate():
    pos = np.array([[0, 0, 0.1], [0, 0, 0.3], [0.6, 0, 0.1]])
    assert measure.mass_in_region(pos, np.array([1.0, 2.0, 4.0]), (-0.5, -1, 0), (0.5, 1, 0.2)) == 1.0
    t = np.linspace(0, 10, 101)
    m = np.clip(3.5 * (t - 2.0), 0, 50.0)  # 3.5 kg/s from t = 2 s until 50 kg
    rate, _, r2 = measure.flow_rate(t, m)
    assert rate == pytest.approx(3.5, rel=1e-9) and r2 > 0.999999


def test_psd_conversion_sampling_and_report():
    p = SEED_PELLETS
    assert sum(p.mass_fractions) == pytest.approx(1.0)
    np.testing.assert_allclose(p.mass_fractions, [0.12, 0.28, 0.39, 0.13, 0.08], rtol=1e-12)
    # Number and mass fractions convert through d³.
    q = PSD.by_number(dict(zip(p.diameters, p.number_fractions)))
    np.testing.assert_allclose(q.mass_fractions, p.mass_fractions, rtol=1e-12)
    d = p.sample(32370, seed=3)
    assert len(d) == 32370 and set(np.unique(d)) == set(p.diameters)
    counts = np.array([np.sum(d == x) for x in p.diameters]) / len(d)
    np.testing.assert_allclose(counts, p.number_fractions, atol=1 / len(d))
    np.testing.assert_array_equal(d, p.sample(32370, seed=3))
    assert (p.quantile(0.1), p.quantile(0.5), p.quantile(0.9)) == (0.010, 0.014, 0.015)
    rep = p.report(d)
    assert "d10/d50/d90" in rep and "39.00" in rep
    spread = PSD.by_mass({0.01: 50, 0.02: 50}, spread=0.1).sample(1000, seed=1)
    assert spread.min() >= 0.009 and spread.max() <= 0.022


@pytest.mark.parametrize("table, name", [({0.01: 50, 0.02: 40}, "fractions"), ({-0.01: 50, 0.02: 50}, "diameter"), ({0.01: -10, 0.02: 110}, "fraction"), ({}, "table")])
def test_psd_bad_input(table, name):
    with pytest.raises(demcal.ParameterError) as e:
        PSD.by_mass(table)
    assert e.value.parameter == name
