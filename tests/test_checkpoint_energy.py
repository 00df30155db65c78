"""Checkpoint/restart and the energy ledger through the Python API (issue #8).

Pass criteria: a run continued from `Simulation.load` matches the uninterrupted run bit for bit
(positions, velocities, spins, contacts, energy); bad files raise CheckpointError naming the
path; the energy balance of a settling bed with a moving wall closes within 1 % of the energy
dissipated.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import demcal
from conftest import jittered_lattice

KEYS = {"kinetic_translational", "kinetic_rotational", "potential_gravity", "elastic_normal", "elastic_tangential", "elastic_rolling",
        "wall_work", "dissipated_normal_damping", "dissipated_tangential_damping", "dissipated_friction", "dissipated_rolling",
        "dissipated_adhesion", "external_work", "dissipated", "total"}


def scene(threads: int = 2) -> demcal.Simulation:
    sim = demcal.Simulation(2e-5, threads=threads)
    m = sim.add_material(density=2500.0, youngs_modulus=5e6, poisson_ratio=0.25)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.25)
    model = demcal.rolling.model("C-modified", mu_r=0.1)
    for b in (m, w):
        sim.set_interaction(m, b, restitution=0.5, sliding_friction=0.5, rolling=model)
    sim.add_plane((0, 0, 0), (0, 0, 1), material=w)
    sim.add_box((-0.04, -0.04, -0.01), (0.06, 0.04, 0.3), material=w, inside=True,
                motion=demcal.motion.Translate((0.1, 0, 0), start=0.05, stop=0.15))
    x = jittered_lattice(6, 0.011, seed=2) + np.array([-0.028, -0.028, 0.008])
    sim.add_particles(x, np.random.default_rng(2).uniform(0.004, 0.005, len(x)), material=m)
    sim.track_energy = True
    return sim


def state(sim: demcal.Simulation) -> list[np.ndarray]:
    c = sim.contacts()
    e = sim.energy()
    return [sim.positions, sim.velocities, sim.angular_velocities, c["i"], c["j"], c["tangential_force"], c["rolling_torque_i"],
            np.array([sim.time, sim.steps]), np.array([e[k] for k in sorted(KEYS)])]


def test_restart_from_a_checkpoint_gives_the_same_bits(tmp_path):
    path = tmp_path / "run.demcal"
    a = scene()
    a.step(3000)
    a.save(path)
    a.step(5000)
    b = demcal.Simulation.load(str(path), threads=1)
    assert b.track_energy and b.steps == 3000
    b.step(5000)
    for x, y in zip(state(a), state(b)):
        np.testing.assert_array_equal(x, y)


def test_bad_checkpoints_raise_checkpoint_error(tmp_path):
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"not a checkpoint at all")
    with pytest.raises(demcal.CheckpointError, match="not a demcal checkpoint") as err:
        demcal.Simulation.load(junk)
    assert err.value.path == str(junk)
    with pytest.raises(demcal.CheckpointError, match="missing.demcal"):
        demcal.Simulation.load(tmp_path / "missing.demcal")
    with pytest.raises(demcal.CheckpointError):
        scene().save(tmp_path / "no-such-dir" / "x.demcal")
    assert not list(tmp_path.glob("**/*.tmp")), "no temporary file left behind"


def test_energy_balance_of_a_bed_with_a_moving_wall():
    sim = scene()
    e0 = sim.energy()
    assert set(e0) == KEYS
    sim.run(0.3)
    e1 = sim.energy()
    assert e1["wall_work"] != 0.0, "the sliding box did work on the bed"
    assert e1["dissipated_rolling"] > 0.0 and e1["dissipated_friction"] > 0.0 and e1["dissipated_normal_damping"] > 0.0
    assert abs(e1["total"] - e0["total"]) <= 0.01 * e1["dissipated"], (e0, e1)


def test_energy_needs_tracking():
    sim = demcal.Simulation(1e-5)
    with pytest.raises(demcal.ParameterError, match="track_energy"):
        sim.energy()
