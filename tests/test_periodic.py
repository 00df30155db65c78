"""Periodic boundaries from Python (issue 28, item 1): the API and its refusals, a gas in a box
periodic in all three axes that conserves momentum and never lets two spheres pass through
each other across a boundary, the energy ledger across the boundaries, checkpoints, and a small
slab heap (the scene of ``benchmarks/periodic_heap.py``)."""

from __future__ import annotations

import numpy as np
import pytest

import demcal
from demcal.scenes.slab_heap import slab_heap


def _gas(n: int = 400, l: float = 0.06, seed: int = 3, energy: bool = False, g: float = 0.0) -> demcal.Simulation:
    """`n` spheres of radius 2–3 mm with random velocities (zero total momentum) in a cube of
    edge `l` periodic in x, y and z, no walls, gravity `g` along −z."""
    sim = demcal.Simulation(2e-6, gravity=(0.0, 0.0, -g), periodic={"x": (0.0, l), "y": (0.0, l), "z": (0.0, l)})
    m = sim.add_material(density=2500.0, youngs_modulus=1e7, poisson_ratio=0.25)
    sim.set_interaction(m, m, restitution=0.8, sliding_friction=0.4, rolling=demcal.rolling.model("C-modified", mu_r=0.1))
    rng = np.random.default_rng(seed)
    k = int(np.ceil(n ** (1 / 3)))
    grid = (np.stack(np.meshgrid(*[np.arange(k)] * 3, indexing="ij"), -1).reshape(-1, 3)[:n] + 0.5) * (l / k)
    v = rng.normal(0.0, 0.5, (n, 3))
    v -= v.mean(axis=0)
    sim.add_particles(grid, rng.uniform(0.002, 0.003, n), material=m, velocities=v)
    if energy:
        sim.track_energy = True
    return sim


def test_a_periodic_gas_conserves_momentum_and_keeps_spheres_apart_across_the_boundaries() -> None:
    sim = _gas()
    masses = sim.masses
    p0 = (masses[:, None] * sim.velocities).sum(axis=0)
    scale = float((masses * np.linalg.norm(sim.velocities, axis=1)).sum())
    deepest = 0.0
    for _ in range(20):
        sim.step(500)
        c = sim.contacts()
        if len(c["overlap"]):
            deepest = max(deepest, float((c["overlap"] / np.minimum(sim.radii.min(), 1.0)).max()))
        x = sim.positions
        assert ((x >= 0.0) & (x < 0.06)).all(), "a sphere outside the periodic box"
    p1 = (masses[:, None] * sim.velocities).sum(axis=0)
    crossed = int((np.abs(sim.images) > 0).any(axis=1).sum())
    print(f"momentum drift {np.abs(p1 - p0).max() / scale:.1e} of Σ m|v|; deepest overlap {deepest:.3f} R_min; {crossed} spheres crossed")
    # Pair forces are equal and opposite across the boundaries too: momentum to round-off.
    assert np.abs(p1 - p0).max() <= 1e-12 * scale
    # A contact missed across a boundary would let spheres pass through each other (overlaps of
    # a radius and more); Hertz gives 0.15 R_min at the fastest pairs' 2 m/s.
    assert 0.0 < deepest < 0.3
    assert crossed > 50
    # Unwrapped positions follow the motion, not the wrapping.
    np.testing.assert_allclose(sim.unwrapped_positions, sim.positions + sim.images * 0.06, rtol=0, atol=1e-15)


def test_the_energy_ledger_closes_in_a_periodic_box_with_gravity_along_a_periodic_axis() -> None:
    # Spheres falling through a floor that is not there (z periodic): the potential energy is
    # taken at the unwrapped heights, so the balance still closes.
    sim = _gas(n=300, energy=True, g=9.81)
    sim.step(1)
    e0 = sim.energy()
    for _ in range(10):
        sim.step(1000)
    e = sim.energy()
    crossed_z = int((sim.images[:, 2] != 0).sum())
    ke0 = e0["kinetic_translational"] + e0["kinetic_rotational"]
    print(f"energy balance: {e0['total']:.6e} J -> {e['total']:.6e} J, dissipated {e['dissipated']:.3e} J, "
          f"potential {e0['potential_gravity']:.3e} -> {e['potential_gravity']:.3e} J, {crossed_z} crossed z")
    assert crossed_z > 10
    assert e["dissipated"] > 0.02 * ke0
    assert abs(e["total"] - e0["total"]) <= 1e-3 * ke0


def test_periodic_api_and_refusals() -> None:
    sim = demcal.Simulation(1e-5, periodic={"y": (0.0, 0.1)})
    assert sim.periodic == {"y": (0.0, 0.1)}
    m = sim.add_material(density=2500.0, youngs_modulus=1e7, poisson_ratio=0.25)
    sim.set_interaction(m, m, restitution=0.5, sliding_friction=0.5)
    # Placed outside the span: enters at its image, its unwrapped position where it was placed.
    sim.add_particles([[0.0, 0.12, 0.0]], [0.01], material=m, velocities=[[0.0, 1.0, 0.0]])
    np.testing.assert_allclose(sim.positions, [[0.0, 0.02, 0.0]], atol=1e-15)
    np.testing.assert_array_equal(sim.images, [[0, 1, 0]])
    sim.run(0.2)
    np.testing.assert_allclose(sim.unwrapped_positions[0, 1], 0.32, rtol=1e-12)
    assert sim.images[0, 1] == 3
    for args, text in [(("w", 0.0, 1.0), 'axis = \'w\': must be "x", "y", "z" or 0, 1, 2'),
                       (("x", 0.0), "periodic = lo = 0, hi = None: give both lo and hi"),
                       ((1, 0.1, 0.0), "needs finite lo < hi"),
                       (("x", 0.5, 1.0), "1 particles lie outside it")]:
        with pytest.raises(demcal.ParameterError, match=None) as err:
            sim.set_periodic(*args)
        assert text in str(err.value), str(err.value)
    assert sim.periodic == {"y": (0.0, 0.1)}, "a refused call changed the simulation"
    with pytest.raises(demcal.ParameterError, match="each axis takes a span"):
        demcal.Simulation(1e-5, periodic={"y": 3.0})  # type: ignore[dict-item]
    sim.set_periodic("y")
    assert sim.periodic == {}
    np.testing.assert_array_equal(sim.images, [[0, 0, 0]])


def test_a_periodic_run_restarts_bit_for_bit(tmp_path) -> None:  # type: ignore[no-untyped-def]
    sim = _gas(n=200)
    sim.step(2000)
    sim.save(tmp_path / "gas.ck")
    sim.step(2000)
    back = demcal.Simulation.load(tmp_path / "gas.ck")
    assert back.periodic == sim.periodic
    back.step(2000)
    np.testing.assert_array_equal(back.positions, sim.positions)
    np.testing.assert_array_equal(back.images, sim.images)
    np.testing.assert_array_equal(back.angular_velocities, sim.angular_velocities)


def test_a_small_slab_heap_stands_without_side_walls() -> None:
    # 1 500 spheres poured into a slab periodic in y: a heap forms (both flanks at a positive
    # angle), nothing is lost but what rolls off the floor's ends, and spheres cross the
    # periodic boundary. The 6 000-sphere comparison with LIGGGHTS is benchmarks/periodic_heap.py.
    r = slab_heap(n=1500, mu_r=0.3, t_end=2.0, threads=2)
    print(r)
    assert r.inserted == 1500
    assert r.n_particles + r.removed == r.inserted
    assert r.crossed > 50
    assert 10.0 < r.left_deg < 45.0 and 10.0 < r.right_deg < 45.0, (r.left_deg, r.right_deg)


@pytest.mark.slow
def test_the_slab_heap_angle_grows_with_rolling_resistance() -> None:
    low, high = (slab_heap(n=6000, mu_r=mu_r, threads=2) for mu_r in (0.1, 0.3))
    print(low, high)
    assert high.angle_deg > low.angle_deg + 2.0
