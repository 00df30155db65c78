"""Bad input raises ParameterError naming the argument and value, and changes nothing; a
diverging run raises SimulationDiverged naming step and particle and keeps its last good state."""

from __future__ import annotations

import math

import numpy as np
import pytest

import demcal


def test_exception_tree():
    assert issubclass(demcal.ParameterError, demcal.DemError)
    assert issubclass(demcal.ParameterError, ValueError)
    assert issubclass(demcal.SimulationDiverged, demcal.DemError)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"density": 0.0, "youngs_modulus": 1e7, "poisson_ratio": 0.2}, "density"),
        ({"density": -1.0, "youngs_modulus": 1e7, "poisson_ratio": 0.2}, "density"),
        ({"density": 1.0, "youngs_modulus": 0.0, "poisson_ratio": 0.2}, "youngs_modulus"),
        ({"density": 1.0, "youngs_modulus": -5.0, "poisson_ratio": 0.2}, "youngs_modulus"),
        ({"density": 1.0, "youngs_modulus": 1e7, "poisson_ratio": 0.5}, "poisson_ratio"),
        ({"density": 1.0, "youngs_modulus": 1e7, "poisson_ratio": -1.0}, "poisson_ratio"),
        ({"density": math.nan, "youngs_modulus": 1e7, "poisson_ratio": 0.2}, "density"),
    ],
)
def test_bad_material(kwargs, name):
    sim = demcal.Simulation(1e-5)
    with pytest.raises(demcal.ParameterError, match=name) as err:
        sim.add_material(**kwargs)
    assert err.value.parameter == name
    expected = kwargs[name]
    got = float(err.value.value)
    assert got == expected or (math.isnan(got) and math.isnan(expected))
    assert name in str(err.value)


def test_rigid_material_is_accepted_for_walls():
    sim = demcal.Simulation(1e-5)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.3)
    sim.add_plane((0, 0, 0), (0, 0, 1), material=w)
    with pytest.raises(demcal.ParameterError, match="rigid"):
        sim.add_particles([[0, 0, 1]], [0.01], material=w)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"restitution": 0.0, "sliding_friction": 0.5}, "restitution"),
        ({"restitution": 1.5, "sliding_friction": 0.5}, "restitution"),
        ({"restitution": 0.5, "sliding_friction": -0.1}, "sliding_friction"),
        ({"restitution": 0.5, "sliding_friction": 0.5, "normal": "jkr"}, "normal"),
        ({"restitution": 0.5, "sliding_friction": 0.5, "normal": "hooke"}, "k_n"),
        ({"restitution": 0.5, "sliding_friction": 0.5, "normal": "hooke", "k_n": -1.0}, "k_n"),
        ({"restitution": 0.5, "sliding_friction": 0.5, "rolling": "Z"}, "rolling"),
    ],
)
def test_bad_interaction(kwargs, name):
    sim = demcal.Simulation(1e-5)
    m = sim.add_material(density=1.0, youngs_modulus=1e7, poisson_ratio=0.2)
    with pytest.raises(demcal.ParameterError) as err:
        sim.set_interaction(m, m, **kwargs)
    assert err.value.parameter == name


def test_unknown_material_ids():
    sim = demcal.Simulation(1e-5)
    m = sim.add_material(density=1.0, youngs_modulus=1e7, poisson_ratio=0.2)
    for call, name in (
        (lambda: sim.set_interaction(m, 7, restitution=0.5, sliding_friction=0.5), "m2"),
        (lambda: sim.add_particles([[0, 0, 0]], [0.1], material=-1), "material"),
        (lambda: sim.add_plane((0, 0, 0), (0, 0, 1), material=3), "material"),
    ):
        with pytest.raises(demcal.ParameterError) as err:
            call()
        assert err.value.parameter == name


@pytest.mark.parametrize(
    "positions, radii, extra, name",
    [
        ([[0, 0, 0]], [0.0], {}, "radii"),
        ([[0, 0, 0]], [-0.1], {}, "radii"),
        ([[0, 0, math.nan]], [0.1], {}, "positions"),
        ([[0, 0, math.inf]], [0.1], {}, "positions"),
        ([[0, 0]], [0.1], {}, "positions"),
        ([0, 0, 0], [0.1], {}, "positions"),
        ([[0, 0, 0], [1, 0, 0]], [0.1], {}, "radii"),
        ([[0, 0, 0]], [0.1], {"velocities": [[0, 0]]}, "velocities"),
        ([[0, 0, 0]], [0.1], {"velocities": [[0, 0, math.nan]]}, "velocities"),
        ([[0, 0, 0]], [0.1], {"angular_velocities": [[1, 2, 3], [4, 5, 6]]}, "angular_velocities"),
        ([["a", 0, 0]], [0.1], {}, "positions"),
    ],
)
def test_bad_particles_leave_the_simulation_unchanged(positions, radii, extra, name):
    sim = demcal.Simulation(1e-5)
    m = sim.add_material(density=1.0, youngs_modulus=1e7, poisson_ratio=0.2)
    sim.add_particles([[5, 5, 5]], [0.1], material=m)
    # A batch whose last entry is bad adds nothing at all.
    with pytest.raises(demcal.ParameterError) as err:
        sim.add_particles(positions, radii, material=m, **extra)
    assert err.value.parameter == name
    assert sim.n_particles == 1
    np.testing.assert_array_equal(sim.positions, [[5, 5, 5]])


def test_bad_plane_and_step_arguments():
    sim = demcal.Simulation(1e-5)
    m = sim.add_material(density=1.0, youngs_modulus=1e7, poisson_ratio=0.2)
    with pytest.raises(demcal.ParameterError, match="normal"):
        sim.add_plane((0, 0, 0), (0, 0, 0), material=m)
    with pytest.raises(demcal.ParameterError, match="point"):
        sim.add_plane((0, 0, math.nan), (0, 0, 1), material=m)
    assert sim.n_walls == 0
    with pytest.raises(demcal.ParameterError, match="duration"):
        sim.run(-1.0)
    with pytest.raises(demcal.ParameterError, match="dt"):
        demcal.Simulation(0.0)
    with pytest.raises(demcal.ParameterError, match="gravity"):
        demcal.Simulation(1e-5, gravity=(0, 0))
    with pytest.raises(demcal.ParameterError, match="threads"):
        demcal.Simulation(1e-5, threads=0)


def test_missing_interaction_is_named_before_any_step():
    sim = demcal.Simulation(1e-5)
    a = sim.add_material(density=1.0, youngs_modulus=1e7, poisson_ratio=0.2)
    b = sim.add_material(density=1.0, youngs_modulus=1e7, poisson_ratio=0.2)
    sim.add_particles([[0, 0, 0]], [0.1], material=a)
    sim.add_particles([[1, 0, 0]], [0.1], material=b)
    with pytest.raises(demcal.ParameterError, match=r"\(0, 1\)"):
        sim.step()
    assert sim.steps == 0


@pytest.mark.filterwarnings("ignore::demcal.TimeStepWarning")
def test_divergence_names_step_and_particle_and_keeps_state():
    sim = demcal.Simulation(1.0, gravity=(0, 0, 0))
    m = sim.add_material(density=1000.0, youngs_modulus=1e7, poisson_ratio=0.3)
    sim.set_interaction(m, m, restitution=0.5, sliding_friction=0.5)
    big = np.finfo(float).max
    sim.add_particles([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [0.01] * 3, material=m, velocities=[[1, 0, 0], [0, 0, 0], [big, 0, 0]])
    sim.step()
    before = sim.positions
    with pytest.raises(demcal.SimulationDiverged) as err:
        sim.step(10)
    e = err.value
    assert (e.step, e.particle, e.quantity) == (1, 2, "position")
    assert "step 1" in str(e) and "particle 2" in str(e)
    np.testing.assert_array_equal(sim.positions, before)
    assert sim.steps == 1 and sim.time == 1.0
