"""The draw-down rig: presets with their documented numbers, every refusal naming its key before
anything runs, the geometry-bound flag on heaps of known shape, the flap's kinematics, μ_r read
as a length (a closed form), and the rig through the config and the CLI."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import numpy as np
import pytest

import demcal
from demcal import measure
from demcal.calibrate import load_config
from demcal.calibrate.config import Target
from demcal.calibrate.search import misfit, within
from demcal.psd import SEED_PELLETS
from demcal.scenes import DrawDown, Rig
from demcal.scenes.drawdown import geometry_bound

VOL = SEED_PELLETS.mean_volume()


def test_presets_carry_the_documented_numbers():
    seed = Rig.preset("seed")
    assert (seed.upper.width, seed.upper.depth, seed.lower.depth, seed.lower.height, seed.outlet.width) == (1.0, 0.10, 0.16, 0.18, 0.11)
    assert seed.plate_bottom == seed.plate_top == 0.18 and seed.top == pytest.approx(0.80) and seed.closes_lower_box
    assert seed.particle_count(VOL, VOL * 7860) == 32370
    mag = Rig.preset("magdeburg")
    # 100 mm at the top, bevelled 20° from vertical through 20 mm: 100 + 2·20·tan 20° = 114.6 mm.
    assert mag.outlet.bottom_width == pytest.approx(0.1 + 0.04 * math.tan(math.radians(20)), rel=1e-12)
    assert mag.plate_bottom == pytest.approx(0.78 + 0.18) and not mag.closes_lower_box
    # The upper box holds about 14 600 of the seed's pellets at a packing of 0.58 (public model).
    assert abs(mag.particle_count(VOL, VOL * 7860) - 14600) < 150
    assert Rig.preset("magdeburg-closed").closes_lower_box
    filled = Rig.preset("seed-filled")
    assert filled.particle_count(VOL, VOL * 7860) <= filled.capacity(VOL)


@pytest.mark.parametrize("d, key", [
    ({"preset": "seed", "outlet": {"width": 1.2}}, "rig.outlet.width"),                       # outlet wider than the box
    ({"preset": "seed", "outlet": {"width": 0.1, "offset": 0.47}}, "rig.outlet.width"),        # slot off the box's edge
    ({"preset": "magdeburg", "flap": {"hinge": 0.03}}, "rig.flap.hinge"),                      # leaves short of the slot's ends
    ({"preset": "magdeburg", "flap": {"kind": "hatch"}}, "rig.flap.kind"),
    ({"preset": "magdeburg-closed", "flap": {"hinge": 0.3}}, "rig.flap.hinge"),                # a leaf through the lower floor
    ({"preset": "seed", "lower": {"depth": 0.05}}, "rig.lower.depth"),                         # lower box narrower than the stream
    ({"preset": "seed", "outlet": {"plate_thickness": 0.7}}, "rig.outlet.plate_thickness"),   # plates through the upper box
    ({"preset": "seed", "lower": {"drop": -0.1}}, "rig.lower.drop"),
    ({"preset": "seed", "upper": {"width": float("nan")}}, "rig.upper.width"),
    ({"preset": "seed", "fill": {"height": 0.9}}, "rig.fill.height"),                          # fill higher than the box
    ({"preset": "seed", "fill": {"count": 100, "mass": 5.0}}, "rig.fill.mass"),
    ({"preset": "seed", "upper": {"widht": 1.0}}, "rig.upper.widht"),
    ({"preset": "seed", "lid": {}}, "rig.lid"),
    ({"preset": "nosuch"}, "rig"),
    ({"preset": "seed", "stl": [{"role": "upper", "path": "/no/such.stl"}]}, "rig.stl[0].path"),
    ({"preset": "seed", "stl": [{"role": "roof", "path": __file__}]}, "rig.stl[0].role"),
    ({"preset": "seed", "stl": [{"role": "flap_front", "path": __file__}]}, "rig.stl[0].role"),  # a leaf for a sliding flap
])
def test_bad_rigs_are_refused_naming_the_key(d, key):
    with pytest.raises(demcal.ParameterError) as e:
        Rig.from_dict(d)
    assert e.value.parameter == key, str(e.value)


def test_a_fill_larger_than_the_box_is_refused_before_running():
    with pytest.raises(demcal.ParameterError) as e:
        DrawDown(rig={"preset": "magdeburg", "fill": {"count": 20000}})
    assert e.value.parameter == "rig.fill" and "holds about 146" in str(e.value)
    with pytest.raises(demcal.ParameterError) as e:
        DrawDown(rig="magdeburg", n_particles=10**6)
    assert e.value.parameter == "n_particles"


def test_rig_round_trips_through_plain_data_and_yaml(tmp_path):
    rig = Rig.from_dict({"preset": "magdeburg", "fill": {"mass": 40.0}})
    again = Rig.from_dict(rig.to_dict())
    assert again.to_dict() == rig.to_dict()
    f = tmp_path / "rig.yaml"
    f.write_text("rig:\n  preset: seed\n  lower: {height: 0.3}\n  flap: {kind: trapdoor, time: 2e-1}\n")
    r = Rig.from_dict(str(f))
    assert r.lower.height == 0.3 and r.flap.kind == "trapdoor" and r.flap.time == 0.2  # 2e-1 is a number, not text


def _heap(angle_deg, apex_z, box_half_width, spacing=0.004, outlet_half_width=0.055):
    """A synthetic heap surface: one sphere column per x, tops on z = apex − tan(β)(|x| − s),
    flat under the outlet (|x| < s) and clipped at the floor, radius 2 mm: the profile the
    extractor sees."""
    x = np.arange(-box_half_width + spacing, box_half_width, spacing)
    top = np.clip(apex_z - math.tan(math.radians(angle_deg)) * (np.abs(x) - outlet_half_width), 0.004, None)
    top = np.minimum(top, apex_z)
    pos = np.column_stack([x, np.zeros_like(x), top - 0.002])
    return pos, np.full(len(x), 0.002)


def _flags(angle, apex, wall, plate):
    pos, rad = _heap(angle, apex, wall)
    prof = measure.surface_profile(pos, rad, 0.008, (-wall, wall))
    left, right = measure.flank_angles(prof, kind="heap", exclude=(-0.055, 0.055), base=0.0)
    z_apex = float(prof.z.max())
    return left, right, [geometry_bound(f, -wall if f.side == "left" else wall, z_apex, plate, 0.017) for f in (left, right)]


def test_a_flank_from_the_side_wall_to_the_outlet_is_flagged():
    # atan(0.18 / 0.445) = 22°: the heap's top at the plates across the outlet, its flanks running
    # down to the side walls 0.5 m out (the seed rig's runs).
    left, right, flags = _flags(22.0, 0.18, 0.5, 0.18)
    assert left.angle_deg == pytest.approx(22.0, abs=0.5) and right.angle_deg == pytest.approx(22.0, abs=0.5)
    assert flags == [True, True]


def test_a_free_heap_is_not_flagged():
    # A 30° heap 0.1 m tall in the same box: toes 0.23 m from the centre, apex 0.08 m below the plates.
    left, right, flags = _flags(30.0, 0.10, 0.5, 0.18)
    assert left.angle_deg == pytest.approx(30.0, abs=0.5)
    assert flags == [False, False]
    # Apex at the plates but toes well inside the box (a steep heap): free flanks, not flagged.
    _, _, flags = _flags(40.0, 0.18, 0.5, 0.18)
    assert flags == [False, False]


def test_geometry_bound_beta_is_left_out_of_the_misfit():
    targets = [Target("beta_dd_deg", 28.5, 1.0), Target("m_dd_kg", 57.1, 0.4)]
    bound = {"beta_dd_deg": 21.8, "m_dd_kg": 57.5, "beta_geometry_bound": 1.0}
    free = dict(bound, beta_geometry_bound=0.0)
    # The mean squared z-score over the reliable targets: m_DD's alone.
    assert misfit(bound, targets) == pytest.approx(((57.5 - 57.1) / 0.4) ** 2)
    assert misfit(free, targets) > misfit(bound, targets)
    assert not within(bound, targets)  # an unreliable criterion is never "within the scatter"


def test_trapdoor_leaves_swing_down_about_their_hinges():
    warnings.simplefilter("ignore")
    scene = DrawDown(rig="magdeburg-closed", n_particles=50, t_open=0.01, t_max=0.5, settle_time=0.0, threads=1)
    sim = scene.build()
    scene._open(0.01)
    sim.run(0.3)  # past the 0.2 s swing
    rig = scene.rig
    front = sim.wall_vertices(scene.walls["flap_front"])
    back = sim.wall_vertices(scene.walls["flap_back"])
    # Hanging straight down from the hinges at y = ±h: every vertex on y = ∓h, z from the plates to h below.
    # The motion's window ends within a step: tolerance one step's turn at the free edge.
    h, zb = rig.hinge, rig.plate_bottom
    tol = h * math.radians(rig.flap.angle_deg) / rig.flap.time * sim.dt
    assert np.allclose(front[:, 1], -h, atol=tol) and np.allclose(back[:, 1], h, atol=tol)
    assert front[:, 2].min() == pytest.approx(zb - h, abs=tol) and front[:, 2].max() == pytest.approx(zb, abs=tol)
    assert back[:, 2].min() == pytest.approx(zb - h, abs=tol)


def test_a_small_magdeburg_run_conserves_mass_and_reports_the_flow_readings():
    warnings.simplefilter("ignore")
    scene = DrawDown(rig="magdeburg-closed", scale=0.6, n_particles=400, t_max=5.0, settle_time=0.5, seed=1, threads=2)
    r = scene.run(progress=False)
    assert r.mass_upper_kg + r.m_dd_kg + r.mass_lost_kg == pytest.approx(r.mass_inserted_kg, rel=1e-12)
    assert r.mass_lost_kg <= 0.01 * r.mass_inserted_kg
    assert 0 < r.m_dd_kg < r.mass_inserted_kg
    assert np.isfinite(r.mdot_2s_kg_s) and r.mdot_2s_kg_s > 0 and r.falling_mass_kg >= 0
    # The mean rate over the first 2 s is the discharged mass at 2 s over 2 s (the final mass if
    # the flow stopped sooner and the run ended still).
    t = np.array([s[0] for s in r.mass_flow])
    m = np.array([s[1] for s in r.mass_flow])
    at_2s = np.interp(2.0, t, m) if t[-1] >= 2.0 else m[-1]
    assert r.mdot_2s_kg_s == pytest.approx(at_2s / 2.0, rel=1e-12)
    assert r.criteria()["params"]["rig"]["name"] == "magdeburg-closedx0.6"


def _rolling_deceleration(radius, unit):
    """A sphere rolling without slip on a plane under model A: its deceleration (m/s²)."""
    sim = demcal.Simulation(5e-6, gravity=(0, 0, -9.81), threads=1)
    m = sim.add_material(density=2500.0, youngs_modulus=1e8, poisson_ratio=0.3)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.3)
    sim.set_interaction(m, w, restitution=0.5, sliding_friction=0.8, rolling=demcal.rolling.model("A", mu_r=5e-4, mu_r_unit=unit))
    sim.add_plane((0, 0, 0), (0, 0, 1), material=w)
    sim.add_particles([[0, 0, radius]], [radius], material=m, velocities=[[0.5, 0, 0]], angular_velocities=[[0, 0.5 / radius, 0]])
    sim.run(0.02)  # the static overlap sets in
    v0, t0 = sim.velocities[0, 0], sim.time
    sim.run(0.1)
    return (v0 - sim.velocities[0, 0]) / (sim.time - t0)


def test_mu_r_as_a_length_gives_the_closed_form_deceleration():
    # M = ℓ m g (cap μ_r F_N, F_N = m g) on a sphere rolling without slip: (I/R² + m) a = M/R, so
    # a = 5 ℓ g / (7 R), inversely proportional to R; the per-radius reading gives 5 μ_r g / 7
    # whatever the size. Tolerance 1 %: the overlap shortens the lever arm by δ/R ≈ 1e-4.
    for radius in (0.004, 0.008):
        assert _rolling_deceleration(radius, "m") == pytest.approx(5 * 5e-4 * 9.81 / (7 * radius), rel=0.01)
        assert _rolling_deceleration(radius, "1") == pytest.approx(5 * 5e-4 * 9.81 / 7, rel=0.01)


def test_the_scene_passes_the_unit_to_its_rolling_model():
    scene = DrawDown(mu_r=0.0007, mu_r_unit="m", convention="per-radius")  # an explicit unit wins
    assert scene.rolling_model.params["mu_r_unit"] == "m" and scene.rolling_model_wall.params["mu_r_unit"] == "m"
    assert DrawDown(convention="per-radius").rolling_model.params["mu_r_unit"] == "1"
    assert DrawDown().rolling_model.params["mu_r_unit"] == "m"  # the seed's convention is the default
    # Model B reads the same convention in its own units (s/m per radius, s as a length).
    assert DrawDown(rolling="B").rolling_model.params["mu_r_unit"] == "s"
    assert DrawDown(rolling="B", convention="per-radius").rolling_model.params["mu_r_unit"] == "s/m"
    with pytest.raises(demcal.ParameterError) as e:
        DrawDown(convention="lammps")
    assert e.value.parameter == "convention"
    with pytest.raises(demcal.ParameterError) as e:
        DrawDown(mu_r_unit="mm")
    assert e.value.parameter == "mu_r_unit"


def test_a_bad_rig_in_a_calibration_config_is_refused_before_any_run():
    cfg = {"scene": "drawdown", "scene_options": {"rig": {"preset": "seed", "outlet": {"width": 2.0}}},
           "parameters": {"mu_r": {"min": 0, "max": 0.001, "resolution": 0.0001}}, "targets": {"m_dd_kg": {"mean": 57.1, "std": 0.4}}}
    with pytest.raises(demcal.ParameterError) as e:
        load_config(cfg)
    assert e.value.parameter == "scene_options.rig.outlet.width"
    cfg["scene_options"] = {"rig": "magdeburg"}
    ok = load_config(cfg)
    assert ok.scene_options["rig"]["name"] == "magdeburg" and ok.scene_options["rig"]["flap"]["kind"] == "trapdoor"


def test_cli_refuses_a_bad_rig_in_one_line():
    res = subprocess.run([sys.executable, "-m", "demcal.cli", "drawdown", "--rig", "nosuch", "--no-progress"], capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("demcal drawdown: error:") and "magdeburg" in lines[0], res.stderr
