"""Editing the state from Python: by ids or by mask, each edit checked whole, the getters staying
read-only; a frozen layer as a rough floor; external forces against the closed form; removal
accounted for in mass and ids."""

from __future__ import annotations

import math

import numpy as np
import pytest

import demcal


def _sim(gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)) -> tuple[demcal.Simulation, int]:
    sim = demcal.Simulation(1e-5, gravity=gravity)
    m = sim.add_material(density=2500.0, youngs_modulus=1e7, poisson_ratio=0.25)
    sim.set_interaction(m, m, restitution=0.3, sliding_friction=0.5)
    return sim, m


def test_velocities_by_id_and_by_mask() -> None:
    sim, m = _sim((0.0, 0.0, 0.0))
    ids = sim.add_particles([[0.1 * k, 0.0, 0.0] for k in range(4)], [0.005] * 4, material=m)
    sim.set_velocities(ids[[1, 3]], [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
    mask = np.array([True, False, False, False])
    sim.set_angular_velocities(mask, [[0.0, 0.0, 5.0]])
    sim.run(0.01)
    v, w = sim.velocities, sim.angular_velocities
    np.testing.assert_array_equal(v[1], [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(v[3], [0.0, 2.0, 0.0])
    np.testing.assert_array_equal(w[0], [0.0, 0.0, 5.0])
    assert sim.positions[1, 0] == pytest.approx(0.1 + 0.01, rel=1e-12)
    # The getters stay read-only: the setters are the way to change state.
    with pytest.raises(ValueError):
        sim.velocities[0, 0] = 1.0


@pytest.mark.parametrize(
    ("call", "names"),
    [
        (lambda s, ids: s.set_velocities([99], [[0, 0, 0]]), ["ids", "99"]),
        (lambda s, ids: s.set_velocities([ids[0], ids[0]], [[0, 0, 0]] * 2), ["ids", "twice"]),
        (lambda s, ids: s.set_velocities(ids[:1], [[math.nan, 0, 0]]), ["velocities", "finite"]),
        (lambda s, ids: s.set_velocities(ids[:2], [[0, 0, 0]]), ["velocities", "shape"]),
        (lambda s, ids: s.set_velocities(np.array([True]), [[0, 0, 0]]), ["ids", "mask"]),
        (lambda s, ids: s.set_positions(ids[:1], [[0.1, 0.0, 0.006]]), ["positions", "overlap"]),
        (lambda s, ids: s.set_positions(ids[:1], [[0.5, 0.0, 0.001]]), ["positions", "wall"]),
        (lambda s, ids: s.remove_particles([ids[0], 777]), ["ids", "777"]),
        (lambda s, ids: s.set_external(ids[:1], force=[[0, 0, math.inf]]), ["force", "finite"]),
    ],
)
def test_bad_edits_are_refused_in_one_line_and_change_nothing(call, names) -> None:  # type: ignore[no-untyped-def]
    sim, m = _sim()
    sim.add_plane((0, 0, 0), (0, 0, 1), material=m)
    ids = sim.add_particles([[0.0, 0.0, 0.006], [0.1, 0.0, 0.006]], [0.005, 0.005], material=m)
    before = (sim.positions.copy(), sim.velocities.copy(), sim.n_particles)
    with pytest.raises(demcal.ParameterError) as e:
        call(sim, ids)
    msg = str(e.value)
    assert "\n" not in msg
    for n in names:
        assert n in msg, msg
    np.testing.assert_array_equal(sim.positions, before[0])
    np.testing.assert_array_equal(sim.velocities, before[1])
    assert sim.n_particles == before[2]


def test_a_frozen_layer_is_a_rough_floor_that_holds_a_pile() -> None:
    # A square layer of frozen spheres and 30 free ones dropped on it: the layer stays put bit
    # for bit and holds them up.
    sim, m = _sim()
    r = 0.005
    g = np.arange(12) * 2 * r
    layer = np.array([[x, y, r] for x in g for y in g])
    rng = np.random.default_rng(0)
    drop = np.array([[0.043 + 0.012 * (k % 3), 0.043 + 0.012 * ((k // 3) % 3), 0.03 + 0.012 * (k // 9)] for k in range(30)])
    drop[:, :2] += rng.uniform(-1e-3, 1e-3, (30, 2))
    ids = sim.add_particles(np.vstack([layer, drop]), np.full(len(layer) + 30, r), material=m)
    sim.set_frozen(ids[: len(layer)])
    assert sim.frozen.sum() == len(layer)
    sim.run(0.5)
    np.testing.assert_array_equal(sim.positions[: len(layer)], layer)
    assert not sim.velocities[: len(layer)].any()
    # The free ones rest on the layer (none fell through: the layer is a floor; the odd one may
    # still roll, there is no rolling resistance).
    assert sim.positions[len(layer):, 2].min() > r
    assert float(np.median(np.linalg.norm(sim.velocities[len(layer):], axis=1))) < 1e-3


def test_external_force_gives_the_closed_form_and_its_work_is_in_the_ledger() -> None:
    sim, m = _sim((0.0, 0.0, 0.0))
    ids = sim.add_particles([[0.0, 0.0, 0.0]], [0.005], material=m)
    sim.track_energy = True
    f = 1e-3
    sim.set_external(ids, force=[[f, 0.0, 0.0]])
    sim.run(0.1)
    mass = float(sim.masses[0])
    assert sim.positions[0, 0] == pytest.approx(0.5 * f / mass * sim.time**2, rel=1e-9)
    e = sim.energy()
    assert e["external_work"] == pytest.approx(e["kinetic_translational"], rel=1e-9)
    assert abs(e["total"]) < 1e-9 * e["external_work"]


def test_removal_by_mask_keeps_ids_and_counts_the_mass() -> None:
    sim, m = _sim()
    sim.add_plane((0, 0, 0), (0, 0, 1), material=m)
    ids = sim.add_particles([[0.011 * k, 0.0, 0.005] for k in range(10)], [0.005] * 10, material=m)
    sim.run(0.05)
    total = float(sim.masses.sum())
    mask = sim.positions[:, 0] > 0.05
    count, mass = sim.remove_particles(mask)
    assert count == int(mask.sum()) == 5
    assert sim.removed == (count, mass)
    assert float(sim.masses.sum()) + mass == pytest.approx(total, rel=1e-12)
    np.testing.assert_array_equal(sim.ids, ids[~mask])
    new = sim.add_particles([[0.2, 0.0, 0.005]], [0.005], material=m)
    assert new[0] == 10  # ids are never reused
    sim.run(0.01)
    c = sim.contacts()
    assert set(c["i"]).issubset(set(sim.ids))
