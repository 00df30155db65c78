"""The Python surface of the engine: names, shapes, copies, energies and contacts."""

from __future__ import annotations

import math

import numpy as np
import pytest

import demcal
from conftest import jittered_lattice


def test_particles_round_trip_and_are_read_only_copies(glass_sim):
    sim, m, _ = glass_sim
    x = np.array([[0.0, 0.0, 0.1], [0.1, 0.0, 0.1]])
    ids = sim.add_particles(x, np.array([0.01, 0.02]), material=m, velocities=[[1, 0, 0], [0, 2, 0]])
    assert list(ids) == [0, 1] and sim.n_particles == 2
    np.testing.assert_array_equal(sim.positions, x)
    np.testing.assert_array_equal(sim.ids, ids)
    np.testing.assert_allclose(sim.masses, 2500.0 * 4 / 3 * math.pi * np.array([0.01, 0.02]) ** 3, rtol=1e-15)
    assert sim.positions.shape == (2, 3) and sim.radii.shape == (2,)
    p = sim.positions
    with pytest.raises(ValueError, match="read-only"):
        p[:] = 0.0  # a write to a copy would do nothing: it raises
    q = p.copy()
    q[:] = 0.0
    assert sim.positions[0, 2] == 0.1, "getters return copies"
    assert sim.kinetic_energy() == pytest.approx((0.5 * sim.masses[0] * 1.0 + 0.5 * sim.masses[1] * 4.0, 0.0), rel=1e-14)


def test_free_fall_is_exact_under_velocity_verlet(glass_sim):
    # Constant acceleration is integrated exactly: z = z0 − g t²/2, v = −g t (to round-off).
    sim, m, _ = glass_sim
    sim.add_particles([[0.0, 0.0, 1.0]], [0.01], material=m)
    sim.step(1000)
    t = sim.time
    assert t == pytest.approx(0.01, rel=1e-12)
    assert sim.positions[0, 2] == pytest.approx(1.0 - 0.5 * 9.81 * t * t, rel=1e-12)
    assert sim.velocities[0, 2] == pytest.approx(-9.81 * t, rel=1e-12)


def test_run_rounds_duration_to_whole_steps(glass_sim):
    sim, m, _ = glass_sim
    sim.add_particles([[0.0, 0.0, 1.0]], [0.01], material=m)
    sim.run(0.0012, progress=False)
    assert sim.steps == 120


def test_contacts_report_forces_on_i_with_wall_ids(glass_sim):
    sim, m, w = glass_sim
    wall = sim.add_plane((0, 0, 0), (0, 0, 1), material=w)
    r = 0.01
    sim.add_particles([[0, 0, r - 1e-5], [0, 0, 3 * r - 2e-5]], [r, r], material=m)
    sim.step()
    c = sim.contacts()
    assert set(c) >= {"i", "j", "overlap", "normal_force", "tangential_force"}
    n = len(c["i"])
    assert n == 2 and all(len(c[k]) == n for k in c)
    order = np.argsort(c["j"])
    j = c["j"][order]
    assert list(j) == [-1 - wall, 1], "the wall is −1 − wall id, the pair is (0, 1) with i the smaller id"
    wall_row = order[0]
    assert c["i"][wall_row] == 0
    assert c["normal_force"][wall_row][2] > 0, "the plane pushes the sphere up"
    pair_row = order[1]
    assert c["i"][pair_row] == 0 and c["normal_force"][pair_row][2] < 0, "particle 1 pushes particle 0 down"


def test_a_run_that_keeps_no_pair_forces_gives_the_same_bits_and_nan_pair_forces():
    def pile(keep: bool) -> demcal.Simulation:
        sim = demcal.Simulation(1e-5, gravity=(0, 0, -9.81), threads=2)
        m = sim.add_material(density=2500.0, youngs_modulus=1e7, poisson_ratio=0.25)
        sim.set_interaction(m, m, restitution=0.5, sliding_friction=0.5, rolling=demcal.rolling.model("C", mu_r=0.1))
        sim.add_box((-0.06, -0.06, 0.0), (0.06, 0.06, 0.5), material=m, inside=True)
        sim.add_particles(jittered_lattice(6, 0.02, seed=3) + [-0.05, -0.05, 0.011], np.full(216, 0.0085), material=m)
        sim.keep_pair_forces = keep
        sim.step(12000)
        return sim

    kept, skipped = pile(True), pile(False)
    assert kept.keep_pair_forces and not skipped.keep_pair_forces
    np.testing.assert_array_equal(kept.positions, skipped.positions)
    np.testing.assert_array_equal(kept.angular_velocities, skipped.angular_velocities)
    assert skipped.memory_bytes() < kept.memory_bytes()
    a, b = kept.contacts(), skipped.contacts()
    np.testing.assert_array_equal(a["overlap"], b["overlap"])
    pair, wall = b["j"] >= 0, b["j"] < 0
    assert pair.sum() > 100 and wall.sum() > 10
    assert np.isnan(b["normal_force"][pair]).all() and np.isnan(b["rolling_torque_j"][pair]).all()
    np.testing.assert_array_equal(a["normal_force"][wall], b["normal_force"][wall])
    assert np.isfinite(a["normal_force"]).all()


def test_skin_is_a_fraction_of_the_smallest_radius_and_bad_values_are_refused(glass_sim):
    sim, _, _ = glass_sim
    assert sim.skin == 0.2
    sim.skin = 0.6
    assert sim.skin == 0.6
    for bad in (0.0, -1.0, math.nan, 20.0):
        with pytest.raises(demcal.errors.ParameterError, match="skin"):
            sim.skin = bad
    assert sim.skin == 0.6


def test_skin_steps_default_off_and_bad_values_are_refused(glass_sim):
    sim, _, _ = glass_sim
    assert sim.skin_steps is None
    sim.skin_steps = 10
    assert sim.skin_steps == 10
    for bad in (0, -3, 10_001, 2**40):
        with pytest.raises(demcal.errors.ParameterError, match="skin_steps"):
            sim.skin_steps = bad
    assert sim.skin_steps == 10
    sim.skin_steps = None
    assert sim.skin_steps is None


def test_suggest_dt_values_match_formulas(glass_sim):
    sim, m, w = glass_sim
    sim.add_plane((0, 0, 0), (0, 0, 1), material=w)
    r = 0.004
    sim.add_particles([[0, 0, 0.1], [0, 0, 0.2]], [r, 2 * r], material=m)
    s = sim.suggest_dt(2.0)
    g = 1e7 / (2 * 1.25)
    rayleigh = math.pi * r * math.sqrt(2500 / g) / (0.1631 * 0.25 + 0.8766)
    assert s["rayleigh_time"] == pytest.approx(rayleigh, rel=1e-12)
    mass = 2500 * 4 / 3 * math.pi * r**3
    # Shortest contact: the small sphere against its own kind (R* = r/2, m* = m/2, E* = E/(2(1−ν²))).
    e_star = 1e7 / (2 * (1 - 0.0625))
    pair = 2.87 * ((mass / 2) ** 2 / (r / 2 * e_star**2 * 2.0)) ** 0.2
    # ... and against the rigid plane (R* = r, m* = m, E* = E/(1−ν²)), which is shorter.
    wall = 2.87 * (mass**2 / (r * (2 * e_star) ** 2 * 2.0)) ** 0.2
    hertz = min(pair, wall)
    assert wall < pair
    assert s["hertz_time"] == pytest.approx(hertz, rel=1e-12)
    assert s["recommended"] == pytest.approx(min(0.2 * rayleigh, hertz / 30), rel=1e-12)
    assert s["limited_by"] in ("rayleigh", "hertz")


def test_large_dt_warns_in_plain_words(glass_sim):
    sim, m, _ = glass_sim
    big = demcal.Simulation(1e-3, threads=1)
    a = big.add_material(density=2500.0, youngs_modulus=1e7, poisson_ratio=0.25)
    big.set_interaction(a, a, restitution=0.5, sliding_friction=0.5)
    big.add_particles([[0, 0, 0]], [0.001], material=a)
    with pytest.warns(demcal.TimeStepWarning, match="is too large"):
        big.step()
    sim.add_particles([[0, 0, 0]], [0.01], material=m)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sim.step()  # 1e-5 s is safe here: no warning


def test_a_fill_is_warned_about_its_time_step_once_unless_it_gets_worse():
    # A fill adds particles batch by batch, and the step is checked at each: the same verdict
    # is not repeated (it was dozens of near-identical warnings at seed size); a recommendation
    # 10 % lower (smaller particles arrive) is warned about again.
    import warnings

    sim = demcal.Simulation(1e-3, threads=1)
    a = sim.add_material(density=2500.0, youngs_modulus=1e7, poisson_ratio=0.25)
    sim.set_interaction(a, a, restitution=0.5, sliding_friction=0.5)

    def batch(z: float, r: float) -> list[str]:
        sim.add_particles([[0.0, 0.0, z], [0.1, 0.0, z]], [r, r], material=a, velocities=[[0, 0, -0.05 - 0.01 * z], [0, 0, -0.05]])
        with warnings.catch_warnings(record=True) as got:
            warnings.simplefilter("always")
            sim.step()
        return [str(w.message) for w in got if issubclass(w.category, demcal.TimeStepWarning)]

    assert len(batch(0.0, 0.001)) == 1
    assert batch(0.2, 0.001) == [] and batch(0.4, 0.001) == []
    worse = batch(0.6, 0.0003)
    assert len(worse) == 1 and "is too large" in worse[0]


def test_threads_give_identical_bits(glass_sim):
    def settle(threads: int) -> np.ndarray:
        sim = demcal.Simulation(2e-5, threads=threads)
        m = sim.add_material(density=2500.0, youngs_modulus=5e6, poisson_ratio=0.25)
        sim.set_interaction(m, m, restitution=0.5, sliding_friction=0.5)
        sim.add_plane((0, 0, -0.01), (0, 0, 1), material=m)
        x = jittered_lattice(8, 0.0098, seed=4)
        rng = np.random.default_rng(5)
        sim.add_particles(x, rng.uniform(0.0040, 0.0046, len(x)), material=m, velocities=rng.uniform(-0.5, 0.5, (len(x), 3)))
        seen = 0
        for _ in range(15):
            sim.step(100)
            seen += len(sim.contacts()["i"])
        assert seen > 1000, f"a dense, interacting bed ({seen} contacts seen)"
        return sim.positions

    a, b = settle(1), settle(2)
    assert a.tobytes() == b.tobytes()


def test_num_threads_environment_variable(monkeypatch):
    monkeypatch.setenv("DEMCAL_NUM_THREADS", "1")
    assert demcal.Simulation(1e-5).threads == 1
    assert demcal.Simulation(1e-5, threads=2).threads == 2, "the argument wins over the variable"
    monkeypatch.delenv("DEMCAL_NUM_THREADS")
    import os

    assert demcal.Simulation(1e-5).threads == os.cpu_count()


def test_repr_and_version():
    assert demcal.__version__
    assert "Simulation(dt=" in repr(demcal.Simulation(1e-4))


def test_timings_account_for_the_run_by_phase(glass_sim):
    # The phase clocks add up to their total, which is inside the wall time of the steps, and
    # count every step; reset starts them again. (How much of the wall time the phases cover is
    # a timing, not asserted here: the benchmarks print it, e.g. `polydisperse.py`.)
    import time

    sim, m, w = glass_sim
    sim.add_plane((0, 0, 0), (0, 0, 1), material=w)
    sim.add_particles(jittered_lattice(6, 0.0225, seed=2) + [0.0, 0.0, 0.0112], np.full(216, 0.01), material=m)
    sim.step(1)
    phases = ["neighbor", "pairs", "walls", "reduce", "integrate", "other"]
    sim.timings(reset=True)
    t0 = time.perf_counter()
    sim.step(400)
    wall = time.perf_counter() - t0
    t = sim.timings()
    assert t["steps"] == 400
    assert all(t[k] >= 0.0 for k in phases) and t["pairs"] > 0.0 and t["integrate"] > 0.0
    assert t["total"] == pytest.approx(sum(t[k] for k in phases), rel=1e-12)
    assert t["total"] <= wall, f"phases {t['total']:.4f} s of {wall:.4f} s"
    sim.timings(reset=True)
    assert sim.timings()["steps"] == 0 and sim.timings()["total"] == 0.0


def test_rows_stay_in_id_order_when_the_engine_sorts_particles():
    # The engine re-orders big beds in memory by cell (sort_every steps); every array keeps rows
    # in id order, and the run follows the unsorted one to rounding.
    def run(sort_every: int) -> demcal.Simulation:
        sim = demcal.Simulation(2e-5, threads=1)
        m = sim.add_material(density=2500.0, youngs_modulus=5e6, poisson_ratio=0.25)
        sim.set_interaction(m, m, restitution=0.5, sliding_friction=0.5)
        sim.add_box((-0.01, -0.01, -0.01), (0.15, 0.15, 1.0), material=m, inside=True)
        x = jittered_lattice(13, 0.0112, seed=3)
        order = np.random.default_rng(4).permutation(len(x))  # scrambled insertion order
        sim.add_particles(x[order], np.full(len(x), 0.005), material=m, velocities=np.random.default_rng(5).uniform(-0.5, 0.5, (len(x), 3)))
        sim.sort_every = sort_every
        sim.step(150)
        return sim

    plain, sorted_ = run(0), run(50)
    assert plain.sort_every == 0 and sorted_.sort_every == 50
    np.testing.assert_array_equal(sorted_.ids, np.arange(2197))
    np.testing.assert_array_equal(sorted_.radii, plain.radii)
    np.testing.assert_allclose(sorted_.positions, plain.positions, rtol=0, atol=1e-9)
    np.testing.assert_allclose(sorted_.velocities, plain.velocities, rtol=0, atol=1e-6)
    assert len(sorted_.contacts()["i"]) == len(plain.contacts()["i"]) > 100
