"""Fast fills and cached beds: the pour's bed is a random packing like the rain's, the bed cache's
key follows every input of the fill (a changed input rebuilds the bed), a bed loaded from the
cache gives the same bits as one never saved, an unreadable bed is rebuilt, and a calibration
resumes on its cached bed."""

from __future__ import annotations

import csv
import functools
import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import demcal
from demcal.calibrate import calibrate, load_config
from demcal.fingerprint import canonical, fingerprint
from demcal.psd import PSD
from demcal.scenes import DrawDown
from demcal.scenes.bed_cache import BedCache
from demcal.scenes.fill import deposit_fill, pour_fill, rain_fill, settle

# A 300-sphere draw-down (the calibration tests' TINY) with the fill's friction fixed.
TINY = dict(scale=0.3, n_particles=300, t_max=3.0, settle_time=0.4, convention="per-radius", fill="pour", fill_mu_s=0.5, fill_mu_r=0.0,
            seed=4, threads=1)
SAME_BITS = ("beta_dd_deg", "phi_dd_deg", "m_dd_kg", "mdot_dd_kg_s", "falling_mass_kg", "max_overlap_ratio")


def same_bits(a, b) -> None:
    ka, kb = a.criteria(), b.criteria()
    for k in SAME_BITS:
        assert np.array_equal(ka[k], kb[k], equal_nan=True), (k, ka[k], kb[k])
    assert a.mass_flow == b.mass_flow


# ---------------------------------------------------------------- fingerprints

def test_a_fingerprint_is_canonical():
    assert fingerprint({"a": 1.0, "b": [1, 2]}) == fingerprint({"b": (1, 2), "a": 1.0})
    assert fingerprint({"a": 0.1}) != fingerprint({"a": 0.1 + 1e-17 * 10})  # the next float is another input
    assert canonical({"x": math.inf, "y": math.nan}) == '{"x":{"float":"inf"},"y":{"float":"nan"}}'
    assert fingerprint({"a": np.float64(0.25)}) == fingerprint({"a": 0.25})
    with pytest.raises(TypeError, match="input.a"):
        fingerprint({"a": object()})


# ---------------------------------------------------------------- the pour

H = 0.05  # the box's half width


@functools.lru_cache(maxsize=None)
def _box_bed(fill: str, seed: int = 0):
    """1500 spheres of 10–12 mm in a 0.1 m square box, stiff enough (1 MPa) to pack like grains."""
    sim = demcal.Simulation(6e-5, threads=1)
    m = sim.add_material(density=2500.0, youngs_modulus=1e6, poisson_ratio=0.25)
    w = sim.add_material(density=7850.0, youngs_modulus=math.inf, poisson_ratio=0.3)
    sim.set_interaction(m, m, restitution=0.5, sliding_friction=0.5)
    sim.set_interaction(m, w, restitution=0.5, sliding_friction=0.5)
    sim.add_box((-H, -H, 0.0), (H, H, 1.0), material=w)
    d = PSD.by_number({0.010: 0.5, 0.012: 0.5}).sample(1500, seed=seed)
    lo, hi = (-H, -H, 0.0), (H, H, 0.5)
    if fill == "pour":
        pour_fill(sim, d, m, lo, hi, seed=seed)
    elif fill == "stream":
        pour_fill(sim, d, m, lo, hi, seed=seed, speed=1.5, timed=True)
    elif fill == "deposit":
        deposit_fill(sim, d, m, lo, hi, seed=seed)
    elif fill == "deposit-in-parts":
        deposit_fill(sim, d, m, lo, hi, seed=seed, chunks=3, pause=0.05)
    else:
        rain_fill(sim, d, m, lo, hi, seed=seed)
    fill_time = sim.time
    assert settle(sim, 2.0)
    return sim, fill_time


def _solid_fraction(sim) -> float:
    """Solid fraction in the bed's core (centres 2 diameters from the walls, floor and surface)."""
    x, r = sim.positions, sim.radii
    top = float(np.quantile(x[:, 2], 0.98))
    lo, hi = np.array([-H + 0.024, -H + 0.024, 0.024]), np.array([H - 0.024, H - 0.024, top - 0.024])
    inside = np.all((x >= lo) & (x <= hi), axis=1)
    return float(np.sum(4 / 3 * np.pi * r[inside] ** 3) / np.prod(hi - lo))


def test_a_poured_bed_is_a_random_packing_like_a_rained_one():
    pour, t_pour = _box_bed("pour")
    rain, t_rain = _box_bed("rain")
    for sim in (pour, rain):
        assert sim.n_particles == 1500
        x, r = sim.positions, sim.radii
        assert np.all(np.abs(x[:, :2]) <= H - r[:, None] + 1e-3) and np.all(x[:, 2] >= r - 1e-3)
    phi_pour, phi_rain = _solid_fraction(pour), _solid_fraction(rain)
    print(f"solid fraction: pour {phi_pour:.3f} ({t_pour:.2f} s), rain {phi_rain:.3f} ({t_rain:.2f} s)")
    # Random packings of near-monosized spheres lie between random loose (0.55) and random close
    # (0.64) packing, a little above it for two sizes and soft contacts (measured: pour 0.633,
    # rain 0.652); the pour lands each sphere at about the rain's speed, so the two agree.
    assert 0.55 <= phi_pour <= 0.67 and 0.55 <= phi_rain <= 0.67, (phi_pour, phi_rain)
    assert abs(phi_pour - phi_rain) <= 0.03, (phi_pour, phi_rain)
    assert t_pour < 0.6 * t_rain, (t_pour, t_rain)  # simulated seconds, not wall time


def test_a_timed_stream_fills_faster_and_packs_like_the_rain():
    # The pour timed by each layer's fall, at 1.5 m/s (the draw-down's `stream` fill): one
    # layer per spacing at that speed, where the pour waits for looks every 10 ms.
    stream, t_stream = _box_bed("stream")
    pour, t_pour = _box_bed("pour")
    rain, _ = _box_bed("rain")
    assert stream.n_particles == 1500
    phi_stream, phi_rain = _solid_fraction(stream), _solid_fraction(rain)
    print(f"solid fraction: stream {phi_stream:.3f} ({t_stream:.2f} s, pour {t_pour:.2f} s), rain {phi_rain:.3f}")
    assert abs(phi_stream - phi_rain) <= 0.03, (phi_stream, phi_rain)
    assert t_stream < 0.7 * t_pour, (t_stream, t_pour)  # simulated seconds, fill and settle


def test_a_deposited_bed_starts_at_rest_and_settles_like_the_rain():
    # Sequential deposition with rolling places the whole bed at once, at rest and without
    # overlaps (to 0.1 % of a radius), about 0.57 solid (Visscher & Bolsterli's 0.58 for one size);
    # the settle then packs it under its weight as the rain's impacts do.
    sim = demcal.Simulation(6e-5, threads=1)
    m = sim.add_material(density=2500.0, youngs_modulus=1e6, poisson_ratio=0.25)
    d = PSD.by_number({0.010: 0.5, 0.012: 0.5}).sample(1500, seed=0)
    deposit_fill(sim, d, m, (-H, -H, 0.0), (H, H, 0.5), seed=0)
    x, r = sim.positions, sim.radii
    assert np.all(np.abs(x[:, :2]) <= H - r[:, None] + 1e-12) and np.all(x[:, 2] >= r - 1e-12)
    assert sim.kinetic_energy() == (0.0, 0.0)
    c = sim.contacts()
    rmin = np.minimum(r[c["i"]], r[c["j"]])
    assert np.all(c["overlap"] <= 1e-3 * rmin + 1e-15), float((c["overlap"] / rmin).max())
    placed = _solid_fraction(sim)
    dep, t_dep = _box_bed("deposit")
    rain, _ = _box_bed("rain")
    stream, t_stream = _box_bed("stream")
    phi_dep, phi_rain = _solid_fraction(dep), _solid_fraction(rain)
    print(f"solid fraction: deposited {placed:.3f}, settled {phi_dep:.3f} ({t_dep:.2f} s + settle), rain {phi_rain:.3f}; stream fill {t_stream:.2f} s")
    assert 0.52 <= placed <= 0.62, placed
    assert abs(phi_dep - phi_rain) <= 0.03, (phi_dep, phi_rain)
    assert t_dep == 0.0
    # In parts, each deposited onto the bed as it is and given 0.05 s to take its weight.
    parts, t_parts = _box_bed("deposit-in-parts")
    assert parts.n_particles == 1500 and abs(t_parts - 0.1) < 1e-3
    assert abs(_solid_fraction(parts) - phi_rain) <= 0.03, (_solid_fraction(parts), phi_rain)


def test_a_bad_deposit_is_refused():
    sim = demcal.Simulation(6e-5, threads=1)
    m = sim.add_material(density=2500.0, youngs_modulus=1e6, poisson_ratio=0.25)
    with pytest.raises(demcal.ParameterError) as e:
        deposit_fill(sim, np.full(3, 0.01), m, (0, 0, 0), (1, 1, 1), seed=0, candidates=0)
    assert e.value.parameter == "candidates"
    with pytest.raises(demcal.ParameterError) as e:
        deposit_fill(sim, np.full(3, 0.01), m, (0, 0, 0), (0.005, 1, 1), seed=0)
    assert e.value.parameter == "region"
    with pytest.raises(demcal.ParameterError) as e:
        deposit_fill(sim, np.full(3, 0.01), m, (0, 0, 0), (1, 1, 1), seed=0, chunks=0)
    assert e.value.parameter == "chunks"
    with pytest.raises(demcal.ParameterError) as e:
        demcal._core.deposit([0.01, -0.01], np.zeros((2, 1, 2)), (0, 0, 0), (1, 1))
    assert e.value.parameter == "radii"
    with pytest.raises(demcal.ParameterError) as e:
        demcal._core.deposit([0.01], np.zeros((1, 1, 2)), (0, 0, 0), (1, 1), resting=np.zeros((1, 3)))
    assert e.value.parameter == "resting"
    assert sim.n_particles == 0


def test_a_bad_pour_speed_is_refused():
    with pytest.raises(demcal.ParameterError) as e:
        DrawDown(fill_speed=-1.0)
    assert e.value.parameter == "fill_speed"
    with pytest.raises(demcal.ParameterError) as e:
        DrawDown(fill="shake")
    assert e.value.parameter == "fill" and "rain, pour" in str(e.value)


# ---------------------------------------------------------------- the key

@pytest.mark.parametrize("change", [
    dict(seed=5), dict(n_particles=301), dict(density=7000.0), dict(youngs_modulus=0.3e6), dict(dt=1.6e-4), dict(fill="rain"),
    dict(fill_mu_s=0.6), dict(fill_mu_r=0.001), dict(rolling="E"), dict(convention="seed"), dict(restitution=0.7),
    dict(rig={"preset": "seed", "outlet": {"width": 0.09}}), dict(psd=PSD.by_mass({0.012: 1.0})), dict(settle_time=0.5),
    dict(mu_s_wall=0.3), dict(skin=0.6), dict(skin_steps=None), dict(fill="stream"), dict(fill_speed=0.6), dict(fill="deposit"),
])
def test_every_input_of_the_fill_changes_the_bed_key(change):
    base = BedCache.key(DrawDown(**TINY).bed_inputs())
    assert BedCache.key(DrawDown(**{**TINY, **change}).bed_inputs()) != base, change


@pytest.mark.parametrize("change", [dict(mu_s=0.9), dict(mu_r=0.002), dict(t_max=5.0), dict(threads=2), dict(resettle_time=0.3)])
def test_the_trial_friction_and_the_run_length_keep_the_bed_key(change):
    assert BedCache.key(DrawDown(**{**TINY, **change}).bed_inputs()) == BedCache.key(DrawDown(**TINY).bed_inputs()), change


# ---------------------------------------------------------------- the cache

def test_a_cached_bed_is_reused_and_changes_nothing(tmp_path):
    warnings.simplefilter("ignore")
    kw = dict(TINY, mu_s=0.5, mu_r=0.0)  # the fill's friction: no re-settle
    a = DrawDown(**kw, bed_cache=tmp_path).run(progress=False)
    b = DrawDown(**kw, bed_cache=tmp_path).run(progress=False)
    plain = DrawDown(**kw).run(progress=False)
    assert not a.bed_from_cache and b.bed_from_cache and not plain.bed_from_cache
    same_bits(a, b)
    same_bits(a, plain)
    assert len(list(tmp_path.glob("bed-*.ckpt"))) == 1
    record = json.loads(next(tmp_path.glob("bed-*.json")).read_text())
    assert record["key_data"]["inputs"]["seed"] == 4 and record["settled"] in (True, False)
    c = DrawDown(**{**kw, "seed": 5}, bed_cache=tmp_path).run(progress=False)  # another packing: another bed
    assert not c.bed_from_cache and len(list(tmp_path.glob("bed-*.ckpt"))) == 2


def test_a_trial_on_a_cached_bed_equals_one_on_a_fresh_bed(tmp_path):
    warnings.simplefilter("ignore")
    DrawDown(**TINY, mu_s=0.6, bed_cache=tmp_path).run(progress=False)  # builds the bed
    cached = DrawDown(**TINY, mu_s=0.8, mu_r=0.001, bed_cache=tmp_path).run(progress=False)
    fresh = DrawDown(**TINY, mu_s=0.8, mu_r=0.001).run(progress=False)
    assert cached.bed_from_cache and not fresh.bed_from_cache
    same_bits(cached, fresh)
    assert cached.fill_time_s < cached.t_open_s <= cached.fill_time_s + 0.5 + 1e-9  # re-settled with the trial's friction


def test_an_unreadable_bed_is_built_again(tmp_path):
    warnings.simplefilter("ignore")
    a = DrawDown(**TINY, bed_cache=tmp_path).run(progress=False)
    ckpt = next(tmp_path.glob("bed-*.ckpt"))
    ckpt.write_bytes(ckpt.read_bytes()[:100])  # torn
    with pytest.warns(RuntimeWarning, match="not used"):
        b = DrawDown(**TINY, bed_cache=tmp_path).run(progress=False)
    assert not b.bed_from_cache
    same_bits(a, b)
    assert DrawDown(**TINY, bed_cache=tmp_path).run(progress=False).bed_from_cache  # rebuilt and kept


# ---------------------------------------------------------------- a calibration on cached beds

def _config(budget: int) -> dict:
    opts = {k: v for k, v in TINY.items() if k not in ("seed", "threads", "fill_mu_s", "fill_mu_r")}
    return {
        "scene": "drawdown",
        "scene_options": {**opts, "bed_cache": True},
        "parameters": {"mu_r": {"min": 0.0, "max": 0.002, "resolution": 0.0005}, "mu_s": {"min": 0.4, "max": 0.9, "resolution": 0.1}},
        "targets": {"m_dd_kg": {"mean": 1000.0, "std": 0.5}},  # out of reach: the whole budget runs
        "budget": budget,
        "replicates": 1,
        "seed": 1,
        "executor": {"kind": "local", "workers": 2},
    }


def test_the_bed_cache_option_fixes_the_fill_friction():
    cfg = load_config(_config(3))
    assert cfg.scene_options["fill_mu_s"] == pytest.approx(0.6) and cfg.scene_options["fill_mu_r"] == pytest.approx(0.001)
    with pytest.raises(demcal.ParameterError) as e:
        load_config({**_config(3), "scene_options": {"bed_cache": 3}})
    assert e.value.parameter == "scene_options.bed_cache"


def test_a_calibration_resumes_on_its_cached_bed(tmp_path):
    calibrate(_config(3), tmp_path, progress=False)  # two search trials and a replicate
    beds = sorted((tmp_path / "beds").glob("bed-*.ckpt"))
    assert len(beds) == 2  # one per packing seed: the search's and the replicate's
    stamp = {p: p.stat().st_mtime_ns for p in beds}
    calibrate(_config(5), tmp_path, progress=False)  # resumed with a larger budget
    with open(tmp_path / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) >= 5 and all(r["status"] == "ok" for r in rows), [r["error"] for r in rows]
    assert sorted((tmp_path / "beds").glob("bed-*.ckpt")) == beds  # no bed built again
    assert {p: p.stat().st_mtime_ns for p in beds} == stamp
    inputs = [json.loads(p.with_suffix(".json").read_text())["key_data"]["inputs"] for p in beds]
    assert {i["seed"] for i in inputs} == {1, 2} and all(i["friction"]["mu_s"] == pytest.approx(0.6) for i in inputs)


def test_the_study_tool_reads_its_own_readings():
    import importlib.util

    spec = importlib.util.spec_from_file_location("t3", Path(__file__).parent.parent / "benchmarks" / "drawdown_table3.py")
    assert spec is not None and spec.loader is not None
    t3 = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(t3)
    for name in ("seed-length-pour", "seed-length-cached"):
        DrawDown(**{k: v for k, v in t3.READINGS[name].items() if k != "bed_cache"})  # valid keywords
