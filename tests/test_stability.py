"""Numerical stability on hard cases (issue #8): each case states its pass criterion.

The long versions are marked ``slow``; a short version of each runs in the default tier.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import demcal
from conftest import square_mesh
from demcal.scenes import LiftingCylinder

G = 9.81


def hertz_overlap(force: float, e_star: float, r_star: float) -> float:
    """Static Hertz overlap under a load: F = (4/3) E* √R* δ^{3/2}."""
    return (3.0 * force / (4.0 * e_star * math.sqrt(r_star))) ** (2.0 / 3.0)


def e_star_pair(e: float, nu: float) -> float:
    return e / (2.0 * (1.0 - nu * nu))


def e_star_rigid(e: float, nu: float) -> float:
    return e / (1.0 - nu * nu)


def pair_overlap(sim: demcal.Simulation, a: int, b: int) -> float:
    c = sim.contacts()
    k = np.flatnonzero(((c["i"] == a) & (c["j"] == b)) | ((c["i"] == b) & (c["j"] == a)))
    assert len(k) == 1, f"one contact between {a} and {b}"
    return float(c["overlap"][k[0]])


def wall_overlap(sim: demcal.Simulation, pid: int, wall: int) -> float:
    c = sim.contacts()
    k = np.flatnonzero((c["i"] == pid) & (c["j"] == -1 - wall))
    assert len(k) == 1, f"one contact between particle {pid} and wall {wall}, found {len(k)}"
    return float(c["overlap"][k[0]])


def recommended_dt(build, v_impact: float = 1.0) -> float:
    """The recommended step of a scene built by `build(dt)`."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", demcal.TimeStepWarning)
        return build(1e-9).suggest_dt(v_impact)["recommended"]


# ---------------------------------------------------------------------------------------------
# Mass ratio 1:1000 (radius ratio 10): a small sphere resting on a large one, and the reverse.
# Pass: the stack comes to rest with the recommended step; the floor carries the total weight
# within 0.2 %; both overlaps equal the static Hertz overlap within 1 %; the top sphere stays
# on the axis (drift < 1e-6 of the small radius).


@pytest.mark.parametrize("small_on_top", [True, False], ids=["small-on-large", "large-on-small"])
def test_mass_ratio_1_to_1000(small_on_top):
    E, nu, rho = 1e7, 0.25, 2500.0
    r_small, r_large = 0.002, 0.02
    r_bottom, r_top = (r_large, r_small) if small_on_top else (r_small, r_large)

    def build(dt):
        sim = demcal.Simulation(dt, threads=1)
        m = sim.add_material(density=rho, youngs_modulus=E, poisson_ratio=nu)
        w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=nu)
        for b in (m, w):
            sim.set_interaction(m, b, restitution=0.3, sliding_friction=0.5)
        sim.add_plane((0, 0, 0), (0, 0, 1), material=w)
        sim.add_particles([[0, 0, r_bottom], [0, 0, 2 * r_bottom + r_top + 1e-6]], [r_bottom, r_top], material=m)
        return sim

    dt = recommended_dt(build)
    sim = build(dt)
    masses = sim.masses
    assert masses.max() / masses.min() == pytest.approx(1000.0)
    weight = masses.sum() * G
    # A heavy sphere on a light one rings for seconds: the dashpots scale with the light one's
    # mass. Give it up to 10 s to come to rest.
    with warnings.catch_warnings():
        warnings.simplefilter("error", demcal.TimeStepWarning)
        sim.run(1.0)
        while sum(sim.kinetic_energy()) > 1e-10 * weight * r_large and sim.time < 10.0:
            sim.run(0.5)
    assert sum(sim.kinetic_energy()) < 1e-10 * weight * r_large, f"at rest by t = {sim.time:.1f} s"
    assert -sim.wall_force(0)[2] == pytest.approx(weight, rel=2e-3)
    es = e_star_pair(E, nu)
    assert pair_overlap(sim, 0, 1) == pytest.approx(hertz_overlap(masses[1] * G, es, r_small * r_large / (r_small + r_large)), rel=0.01)
    assert wall_overlap(sim, 0, 0) == pytest.approx(hertz_overlap(weight, e_star_rigid(E, nu), r_bottom), rel=0.01)
    assert np.hypot(*sim.positions[1, :2]) < 1e-6 * r_small


# ---------------------------------------------------------------------------------------------
# Stiff particles: E = 70 GPa, ν = 0.3, ρ = 7800, with the recommended step (no warning).
# Pass: restitution within 1 % of the input; elastic peak overlap within 1 % of Hertz's; the energy
# balance closes within 1 % of the dissipated energy; a resting stack of three loads the floor
# with its weight within 0.1 %.


def steel_sim(dt: float, e: float = 0.9) -> tuple[demcal.Simulation, int]:
    sim = demcal.Simulation(dt, threads=1)
    m = sim.add_material(density=7800.0, youngs_modulus=70e9, poisson_ratio=0.3)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.3)
    for b in (m, w):
        sim.set_interaction(m, b, restitution=e, sliding_friction=0.3)
    sim.add_plane((0, 0, 0), (0, 0, 1), material=w)
    return sim, m


def build_impact(dt: float, R: float, v: float, e: float) -> demcal.Simulation:
    sim, m = steel_sim(dt, e=e)
    sim.add_particles([[0, 0, R * 1.0001]], [R], material=m, velocities=[[0, 0, -v]])
    return sim


def test_stiff_steel_with_recommended_step():
    R, v = 0.005, 1.0

    def build(dt):
        return build_impact(dt, R, v, e=0.9)

    dt = recommended_dt(build, 2 * v)  # the engine checks the step at twice the fastest speed
    elastic = build_impact(dt, R, v, e=1.0)
    peak = 0.0
    while not (elastic.velocities[0, 2] > 0 and elastic.positions[0, 2] > R):
        elastic.step(1)
        peak = max(peak, R - elastic.positions[0, 2])
    delta_max = (15 * elastic.masses[0] * v * v / (16 * e_star_rigid(70e9, 0.3) * math.sqrt(R))) ** 0.4
    assert peak == pytest.approx(delta_max, rel=0.01), "elastic peak overlap is Hertz's"
    sim = build(dt)
    sim.track_energy = True
    e0 = sim.energy()
    with warnings.catch_warnings():
        warnings.simplefilter("error", demcal.TimeStepWarning)
        for _ in range(2000):
            sim.step(5)
            if sim.velocities[0, 2] > 0 and sim.positions[0, 2] > R:
                break
    assert sim.velocities[0, 2] / v == pytest.approx(0.9, rel=0.01)
    e1 = sim.energy()
    assert abs(e1["total"] - e0["total"]) <= 0.01 * e1["dissipated"]

    def stack(dt):
        sim, m = steel_sim(dt, e=0.5)
        sim.add_particles([[0, 0, R], [0, 0, 3 * R + 1e-7], [0, 0, 5 * R + 2e-7]], [R] * 3, material=m)
        return sim

    sim = stack(recommended_dt(stack))
    with warnings.catch_warnings():
        warnings.simplefilter("error", demcal.TimeStepWarning)
        sim.run(0.05)
    assert -sim.wall_force(0)[2] == pytest.approx(sim.masses.sum() * G, rel=1e-3)


# ---------------------------------------------------------------------------------------------
# 10 µm particles. Pass: a scene scaled by λ = 1e-3 in length (with g/λ, Δt λ, the same
# velocities and materials) gives the same dimensionless results as the original within 1e-8,
# for a bouncing, spinning, rolling sphere and a settling stack (model C-modified); and the
# same 10 µm scene 1 m away from the origin agrees within 1e-6 (no precision loss from the
# coordinates' magnitude).


def scaled_scene(lam: float, offset: float = 0.0) -> tuple[demcal.Simulation, float]:
    R = 0.01 * lam
    sim = demcal.Simulation(2e-5 * lam, gravity=(0, 0, -G / lam), threads=1)
    m = sim.add_material(density=2500.0, youngs_modulus=1e7, poisson_ratio=0.25)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.25)
    model = demcal.rolling.model("C-modified", mu_r=0.1)
    for b in (m, w):
        sim.set_interaction(m, b, restitution=0.5, sliding_friction=0.4, rolling=model)
    o = np.array([offset, offset, offset])
    sim.add_plane(o, (0, 0, 1), material=w)
    x = o + np.array([[0, 0, 1.2 * R], [0, 0, 3.3 * R], [0, 0, 5.4 * R], [6 * R, 0, 1.5 * R]])
    sim.add_particles(x, [R, R, R, 0.8 * R], material=m, velocities=[[0, 0, 0], [0.01, 0, 0], [0, 0, 0], [0.5, 0.2, -0.3]],
                      angular_velocities=[[0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 40 / lam, 0]])
    return sim, R


def dimensionless(sim: demcal.Simulation, R: float, offset: float = 0.0) -> np.ndarray:
    return np.concatenate([((sim.positions - offset) / R).ravel(), sim.velocities.ravel(), (sim.angular_velocities * R).ravel()])


def test_ten_micron_particles_scale_exactly():
    ref, r1 = scaled_scene(1.0)
    ref.step(8000)
    small, r2 = scaled_scene(1e-3)
    small.step(8000)
    a, b = dimensionless(ref, r1), dimensionless(small, r2)
    assert ref.n_contacts >= 3, "the stack and the rolling sphere touch"
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-8 * np.abs(a).max())
    far, r3 = scaled_scene(1e-3, offset=1.0)
    far.step(8000)
    np.testing.assert_allclose(dimensionless(far, r3, 1.0), a, rtol=0, atol=1e-6 * np.abs(a).max())


# ---------------------------------------------------------------------------------------------
# A static heap held with models C and C-modified. Pass: after the heap has formed the
# translational kinetic energy per unit mass stays below 1e-6 J/kg (a typical speed of 1.4 mm/s)
# at every check (0.5 s apart) and is below 1e-8 J/kg at the end, the rotational energy does not grow, and the heap angle drifts less than 0.5° over the
# hold (60 s in the slow version, 1.5 s in the default tier). Rotation is judged apart because a
# sphere spinning about its contact normal is resisted by none of the models (SPEC §5: twist is
# free) and spins on without moving: seen here as a few floor particles spinning at ~30 rad/s.


def assert_heap_holds(rolling: str, hold: float, n: int) -> None:
    # Pellets 50 times stiffer than the seed's 0.24 MPa (overlaps ~3 % instead of ~20 %), the
    # step scaled with the Rayleigh time.
    e = 5e6
    scene = LiftingCylinder(n_particles=n, cylinder_radius=0.06, cylinder_height=0.3, lift_speed=0.1, t_max=6.0, settle_time=0.5,
                            seed=1, mu_r=0.3, rolling=rolling, convention="per-radius", youngs_modulus=e, dt=1.7e-4 * math.sqrt(0.24e6 / e), threads=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = scene.run(progress=False)
    sim = scene.sim
    assert sim is not None
    assert res.angle_deg > 5.0, "a heap, not a flat bed"
    mass = sim.masses.sum()
    rot0 = sim.kinetic_energy()[1]
    for _ in range(max(1, round(hold / 0.5))):
        sim.run(0.5)
        kt, kr = sim.kinetic_energy()
        assert kt / mass < 1e-6, f"{rolling}: moving again at t = {sim.time:.1f} s ({kt / mass:.2e} J/kg)"
        assert kr <= rot0 * (1 + 1e-9), f"{rolling}: rotation grows"
    assert kt / mass < 1e-8, f"{rolling}: still creeping at the end ({kt / mass:.2e} J/kg)"
    angle = float(np.nanmean(scene.heap_angles()[0]))
    assert abs(angle - res.angle_deg) < 0.5, f"{rolling}: {res.angle_deg:.2f}° → {angle:.2f}°"


@pytest.mark.parametrize("rolling", ["C", "C-modified"])
def test_static_heap_holds(rolling):
    assert_heap_holds(rolling, hold=1.5, n=400)


@pytest.mark.slow
@pytest.mark.parametrize("rolling", ["C", "C-modified"])
def test_static_heap_holds_for_a_minute(rolling):
    assert_heap_holds(rolling, hold=60.0, n=400)


# ---------------------------------------------------------------------------------------------
# A sphere resting on a mesh edge and on a mesh vertex. Pass: on a flat mesh, exactly one contact
# wherever the sphere sits (inside a face, on an internal edge, on a vertex shared by six
# triangles), carrying m g within 0.1 % with the plane's Hertz overlap within 0.5 %; on a convex
# ridge and a pyramid apex the sphere balances on the edge / vertex (force m g, no drift).


def resting_on(vertices, triangles, x0, R=0.005):
    sim = demcal.Simulation(2e-5, threads=1)
    m = sim.add_material(density=2500.0, youngs_modulus=1e7, poisson_ratio=0.25)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.25)
    sim.set_interaction(m, w, restitution=0.3, sliding_friction=0.5)
    mesh = sim.add_mesh(vertices, triangles, material=w)
    sim.add_particles([x0], [R], material=m)
    sim.run(0.3)
    return sim, mesh


@pytest.mark.parametrize("where, xy", [("face", (0.03, 0.07)), ("edge", (0.0, 0.05)), ("vertex", (0.0, 0.0))])
def test_sphere_resting_on_flat_mesh_feature(where, xy):
    R = 0.005
    v, t = square_mesh(2, 0.2)
    sim, mesh = resting_on(v, t, (xy[0], xy[1], R * 1.0001))
    weight = sim.masses[0] * G
    assert sim.n_contacts == 1, f"{where}: one contact, not one per triangle"
    assert -sim.wall_force(mesh)[2] == pytest.approx(weight, rel=1e-3)
    assert wall_overlap(sim, 0, mesh) == pytest.approx(hertz_overlap(weight, e_star_rigid(1e7, 0.25), R), rel=5e-3)
    np.testing.assert_allclose(sim.positions[0, :2], xy, atol=1e-9)


def test_sphere_balances_on_convex_edge_and_vertex():
    R = 0.005
    # A roof: two planes sloping 10° down from the ridge x = 0 (a convex edge along y).
    s = math.tan(math.radians(10)) * 0.1
    roof_v = np.array([[-0.1, -0.1, -s], [0, -0.1, 0], [0, 0.1, 0], [-0.1, 0.1, -s], [0.1, -0.1, -s], [0.1, 0.1, -s]])
    roof_t = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])
    # A pyramid: four faces meeting at the apex (0, 0, 0).
    pyr_v = np.array([[0, 0, 0], [-0.1, -0.1, -s], [0.1, -0.1, -s], [0.1, 0.1, -s], [-0.1, 0.1, -s]])
    pyr_t = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]])
    for name, (v, t) in {"ridge": (roof_v, roof_t), "apex": (pyr_v, pyr_t)}.items():
        sim, mesh = resting_on(v, t, (0.0, 0.0, R * 1.0001))
        assert sim.n_contacts == 1, name
        assert -sim.wall_force(mesh)[2] == pytest.approx(sim.masses[0] * G, rel=1e-3), name
        np.testing.assert_allclose(sim.positions[0, :2], 0.0, atol=1e-9, err_msg=name)
        c = sim.contacts()
        np.testing.assert_allclose(c["normal"][0], [0, 0, 1], atol=1e-12, err_msg=name)


# ---------------------------------------------------------------------------------------------
# A fast sphere against a thin (zero-thickness) mesh wall. Pass: it never passes through while
# v·Δt < R/2 (it ends on its own side, moving away); above R/2 a warning says it moves more than
# half a radius per step.


def shot(step_fraction: float):
    R, v = 0.005, 20.0
    dt = step_fraction * R / v
    sim = demcal.Simulation(dt, gravity=(0, 0, 0), threads=1)
    m = sim.add_material(density=7800.0, youngs_modulus=2e11, poisson_ratio=0.3)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.3)
    sim.set_interaction(m, w, restitution=0.8, sliding_friction=0.3)
    mv, mt = square_mesh(2, 0.1)
    sim.add_mesh(mv, mt, material=w)
    sim.add_particles([[0.001, 0.002, 3 * R]], [R], material=m, velocities=[[0, 0, -v]])
    return sim, R, dt


@pytest.mark.parametrize("fraction", [0.05, 0.2, 0.35, 0.49])
def test_fast_sphere_does_not_tunnel_through_thin_mesh(fraction):
    sim, R, dt = shot(fraction)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", demcal.TimeStepWarning)
        sim.step(round(6 * R / (20.0 * dt)) + 20)
    assert sim.positions[0, 2] > 0.0, f"v·dt = {fraction} R: the sphere passed through the wall"
    assert sim.velocities[0, 2] > 0.0, "it bounced back"


@pytest.mark.filterwarnings("ignore:dt = :demcal.TimeStepWarning")
def test_too_fast_sphere_is_reported():
    sim, R, dt = shot(0.8)
    with pytest.warns(demcal.TimeStepWarning, match="more than half a radius per step"):
        sim.step(5)


# ---------------------------------------------------------------------------------------------
# A run that diverges. Pass: a sphere squeezed between two planes with a linear spring and a step
# beyond the stability limit (ω Δt = 3) is first warned about ("will blow up"), then raises
# SimulationDiverged naming the step and particle; the last good state is finite and readable,
# and the simulation still answers queries.


@pytest.mark.filterwarnings("ignore:particle 0 moves:demcal.TimeStepWarning")
def test_diverging_run_names_the_particle_and_keeps_the_last_good_state():
    R, k = 0.005, 1e5
    mass = 2500.0 * 4 / 3 * math.pi * R**3
    omega = math.sqrt(2 * k / mass)
    sim = demcal.Simulation(3.0 / omega, gravity=(0, 0, 0), threads=1)
    m_mat = sim.add_material(density=2500.0, youngs_modulus=1e7, poisson_ratio=0.25)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.25)
    sim.set_interaction(m_mat, w, restitution=1.0, sliding_friction=0.0, normal="hooke", k_n=k)
    sim.add_plane((0, 0, 0), (0, 0, 1), material=w)
    sim.add_plane((0, 0, 2 * R - 2e-5), (0, 0, -1), material=w)
    sim.add_particles([[0, 0, R - 1e-5 + 1e-7]], [R], material=m_mat)
    with pytest.warns(demcal.TimeStepWarning, match="will blow up"):
        with pytest.raises(demcal.SimulationDiverged) as err:
            sim.step(100_000)
    e = err.value
    assert e.particle == 0 and e.step == sim.steps
    assert f"particle {e.particle}" in str(e) and f"step {e.step}" in str(e)
    assert np.all(np.isfinite(sim.positions)) and np.all(np.isfinite(sim.velocities))
    assert sim.steps > 10, "it blew up gradually, as an unstable step does"
    assert sim.n_particles == 1 and math.isfinite(sim.time)
