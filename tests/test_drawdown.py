"""The draw-down scene end to end on a small version: mass conservation, physical ranges,
bit-for-bit reproducibility, bad input refused before anything runs, and the CLI's files."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

import demcal
from demcal.scenes import DrawDown

# The per-radius reading: under the seed convention (mu_r a length, 0.7 mm) this 500-sphere
# scene barely flows and its flow rate has no steady part to fit.
SMALL = dict(scale=0.3, n_particles=500, t_max=6.0, settle_time=0.5, seed=2, threads=2, convention="per-radius")


@pytest.fixture(scope="module")
def small_runs():
    warnings.simplefilter("ignore")
    out = []
    for _ in range(2):
        scene = DrawDown(**SMALL)
        out.append((scene, scene.run(progress=False)))
    return out


def test_mass_is_conserved(small_runs):
    _, r = small_runs[0]
    assert r.mass_lost_kg == 0.0
    assert r.mass_upper_kg + r.m_dd_kg == pytest.approx(r.mass_inserted_kg, rel=1e-12)
    assert r.n_particles == 500


def test_criteria_are_finite_and_physical(small_runs):
    _, r = small_runs[0]
    assert 0.0 < r.m_dd_kg < r.mass_inserted_kg
    assert r.mdot_dd_kg_s > 0.0 and np.isfinite(r.mdot_dd_kg_s)
    assert np.isfinite(r.beta_dd_deg) and np.isfinite(r.phi_dd_deg)
    # Each flank is either a good fit in a physical range, or reported as a poor one (this
    # 500-sphere scene is only a few layers deep), never silently averaged.
    for name, f in r.flanks.items():
        if f.r2 >= 0.8 and f.n_points >= 4:
            assert -5.0 < f.angle_deg < 75.0, (name, f)
        else:
            assert any(w.startswith(name) for w in r.warnings), (name, r.warnings)
    # The discharged mass never decreases by more than a particle (nothing flows back up).
    m = np.array([s[1] for s in r.mass_flow])
    assert np.all(np.diff(m) > -1e-9)


def test_a_shorter_still_time_stops_where_the_default_run_first_was_still_that_long():
    # `watch` measures every criterion at each look; a run with still_time = 0.1 s must stop at
    # the first look where the default run (1 s) had been still for 0.1 s, with the same bits
    # there. (This 500-sphere scene trickles on: it is never still for long, nor below 1e-4 J/kg.)
    warnings.simplefilter("ignore")
    seen = []
    looks = []

    def watch(t, still_for, measure):
        looks.append(t)
        if not seen and still_for >= 0.1:
            seen.append((t, measure().criteria()))

    full = DrawDown(**SMALL, still_energy=1e-2).run(progress=False, watch=watch)
    assert looks == sorted(looks) and looks[0] > 0
    short = DrawDown(**SMALL, still_energy=1e-2, still_time=0.1).run(progress=False).criteria()
    assert seen, "the default run was still for 0.1 s before it ended"
    t, at = seen[0]
    assert short["simulated_time_s"] - short["t_open_s"] == pytest.approx(t, abs=1e-9)
    assert full.simulated_time_s > short["simulated_time_s"]  # the default waits on (here to t_max)
    for k in ("beta_dd_deg", "phi_dd_deg", "m_dd_kg", "mdot_dd_kg_s", "mdot_2s_kg_s", "falling_mass_kg"):
        assert np.array_equal(short[k], at[k], equal_nan=True), (k, short[k], at[k])
    with pytest.raises(demcal.ParameterError) as e:
        DrawDown(still_time=0.0)
    assert e.value.parameter == "still_time"


def test_a_pellet_thrown_out_of_the_rig_is_removed_and_counted():
    # A pellet moved out of the rig at the first look after the opening (as the seed rig's
    # slide flap can shoot one out) falls for ever unless it is taken out: it would keep the bed
    # from being still and stretch the neighbour grid. The escape sinks remove it within
    # ESCAPE_EVERY steps of its leaving the footprint by ESCAPE_MARGIN (here 0.05 m at 3 m/s:
    # before the next look, 0.05 s on); its mass is lost, not vanished.
    from demcal.scenes.drawdown import ESCAPE_MARGIN

    warnings.simplefilter("ignore")
    scene = DrawDown(**SMALL)
    thrown = []
    counts = []

    def watch(t, still_for, measure):
        counts.append(scene.sim.n_particles)
        if thrown:
            return
        sim = scene.sim
        top = int(np.argmax(sim.positions[:, 2]))
        thrown.append(float(sim.masses[top]))
        y = scene.rig.lower.depth / 2 + 0.5 * ESCAPE_MARGIN  # outside, not yet beyond the margin
        sim.set_positions([int(sim.ids[top])], [[0.0, y, scene.rig.plate_top + 0.3]])
        sim.set_velocities([int(sim.ids[top])], [[0.0, 3.0, 0.0]])

    r = scene.run(progress=False, watch=watch)
    assert thrown
    assert scene.sim.removed == (1, pytest.approx(thrown[0], rel=1e-15))
    assert r.mass_lost_kg == pytest.approx(thrown[0], rel=1e-12)
    assert r.mass_upper_kg + r.m_dd_kg + r.mass_lost_kg == pytest.approx(r.mass_inserted_kg, rel=1e-12)
    assert counts[:2] == [SMALL["n_particles"], SMALL["n_particles"] - 1], counts[:3]
    assert any("removed once" in w for w in r.warnings)


def test_one_seed_reproduces_bit_for_bit(small_runs):
    (_, a), (_, b) = small_runs
    ka, kb = a.criteria(), b.criteria()
    for k in ("beta_dd_deg", "phi_dd_deg", "m_dd_kg", "mdot_dd_kg_s", "max_overlap_ratio"):
        assert np.array_equal(ka[k], kb[k], equal_nan=True), k
    assert a.mass_flow == b.mass_flow


@pytest.mark.parametrize("kw, name", [
    (dict(rig={"preset": "seed", "outlet": {"width": 2.0}}), "rig.outlet.width"),
    (dict(n_particles=10**7), "n_particles"),
    (dict(t_open=5.0, t_max=4.0), "t_open"),
    (dict(scale=0.0), "scale"),
    (dict(rig={"preset": "seed", "upper": {"width": -1.0}}), "rig.upper.width"),
    (dict(mu_s=-0.1), "mu_s"),
    (dict(skin_steps=0), "skin_steps"),
    (dict(skin_steps=2.5), "skin_steps"),
    (dict(normal="hook"), "normal"),
    (dict(normal="hooke", characteristic_velocity=0.0), "characteristic_velocity"),
])
def test_bad_scene_input_is_refused_before_running(kw, name):
    with pytest.raises(demcal.ParameterError) as e:
        DrawDown(**kw)
    assert e.value.parameter == name


@pytest.mark.parametrize("normal", ["hertz", "hooke"])
def test_a_pellet_resting_on_the_floor_has_the_static_overlap_of_the_normal_law(normal):
    # One pellet on the lower box's steel floor (rigid: E* = E / (1 - nu^2), R* = R, m* = m):
    # Hertz's m g = 4/3 E* sqrt(R) d^1.5, or Hooke's m g = k_n d with k_n matched to Hertz's
    # peak overlap at the characteristic velocity. Both to 1e-8 relative after 1 s of settling.
    scene = DrawDown(quick=True, normal=normal)
    sim = scene.build()
    r = 0.006
    sim.add_particles(np.array([[0.05, 0.0, r]]), np.array([r]), scene.material)
    sim.run(1.0)
    k = scene.params
    m = k.density * 4.0 / 3.0 * np.pi * r**3
    e = k.youngs_modulus / (1.0 - k.poisson_ratio**2)
    if normal == "hertz":
        expected = (3.0 * m * 9.81 / (4.0 * e * np.sqrt(r))) ** (2.0 / 3.0)
    else:
        a = np.sqrt(r) * e
        k_n = 16.0 / 15.0 * a * (15.0 * m * k.characteristic_velocity**2 / (16.0 * a)) ** 0.2
        expected = m * 9.81 / k_n
    assert r - sim.positions[0, 2] == pytest.approx(expected, rel=1e-8)


def test_cli_writes_every_file(tmp_path):
    out = tmp_path / "dd"
    cmd = [sys.executable, "-m", "demcal.cli", "drawdown", "--scale", "0.3", "--n-particles", "300", "--t-max", "4",
           "--no-progress", "--out", str(out)]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr
    assert "beta_DD" in res.stdout
    crit = json.loads((out / "criteria.json").read_text())
    for k in ("beta_dd_deg", "beta_dd_left_deg", "beta_dd_right_deg", "phi_dd_deg", "phi_dd_left_deg", "phi_dd_right_deg",
              "m_dd_kg", "mdot_dd_kg_s", "n_particles", "simulated_time_s", "wall_time_s", "particle_steps_per_s",
              "max_overlap_ratio", "params"):
        assert k in crit, k
    assert crit["n_particles"] == 300 and crit["params"]["mu_r"] == 0.0007
    assert (out / "mass_flow.csv").read_text().startswith("time_after_opening_s,mass_lower_box_kg")
    assert (out / "drawdown.png").stat().st_size > 10_000 and (out / "mass_flow.png").stat().st_size > 5_000
    assert (out / "vtk" / "particles.pvd").exists() and (out / "vtk" / "walls.pvd").exists()


def test_lifting_cylinder_heap_small(tmp_path):
    from demcal.scenes import LiftingCylinder

    warnings.simplefilter("ignore")
    r = LiftingCylinder(n_particles=400, cylinder_radius=0.06, cylinder_height=0.3, lift_speed=0.1, t_max=6.0,
                        settle_time=0.5, seed=1, mu_r=0.05, rolling="C", convention="per-radius", threads=2).run(progress=False)
    assert r.n_particles == 400
    assert len(r.sector_angles_deg) == 8
    assert np.isfinite(r.angle_deg) and 0.0 < r.angle_deg < 60.0, r.sector_angles_deg
    assert r.angle_spread_deg >= 0.0
    with pytest.raises(demcal.ParameterError) as e:
        LiftingCylinder(n_particles=10**6)
    assert e.value.parameter == "n_particles"
    with pytest.raises(demcal.ParameterError) as e:
        LiftingCylinder(convention="per-length")
    assert e.value.parameter == "convention"


def test_the_lifting_cylinder_reads_mu_r_as_the_draw_down_does():
    """Both scenes build their rolling model through demcal.scenes.conventions: the seed's
    0.0007 is a length in both (the lifting cylinder read it per radius before, and its quick
    heap came out flat, 0.03 deg)."""
    from demcal.scenes import DrawDown, LiftingCylinder
    from demcal.scenes.conventions import rolling_model

    for conv, unit in (("seed", "m"), ("per-radius", "1")):
        lc, dd = LiftingCylinder(convention=conv), DrawDown(convention=conv, quick=True)
        assert lc.params.mu_r_unit == dd.params.mu_r_unit == unit
    assert repr(DrawDown(quick=True).rolling_model) == repr(rolling_model("C-modified", 0.0007, "m", 0.3, 0.4))
    assert "mu_r_unit" in repr(rolling_model("C-modified", 0.0007, "m", 0.3, 0.4))


def test_cli_heap_writes_its_criteria(tmp_path):
    out = tmp_path / "heap"
    res = subprocess.run([sys.executable, "-m", "demcal.cli", "heap", "--n-particles", "300", "--t-max", "5", "--no-progress",
                          "--out", str(out)], capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr
    crit = json.loads((out / "criteria.json").read_text())
    assert crit["n_particles"] == 300 and len(crit["sector_angles_deg"]) == 8
    assert "heap angle" in res.stdout
    assert (out / "lifting-cylinder.png").stat().st_size > 10_000
    pvd = (out / "vtk" / "particles.pvd").read_text()
    assert pvd.count("<DataSet") >= 3 and (out / "vtk" / "walls_00000.vtp").exists()


def test_the_quick_lifting_cylinder_forms_a_heap():
    """The quick scene's heap (1 500 pellets, the seed's material and conventions, seed 0): an
    angle of at least 15 deg, fitted with R^2 >= 0.8 on at least 6 of its 8 sectors (issue 24;
    measured 19.6 deg and 8 of 8)."""
    from demcal.scenes import LiftingCylinder

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = LiftingCylinder(quick=True, threads=2).run(progress=False)
    good = sum(q >= 0.8 for q in r.sector_r2)
    assert r.n_particles == 1500
    assert r.angle_deg >= 15.0 and good >= 6, (r.angle_deg, r.sector_r2)
