"""Property-based tests of the Python API (hypothesis): random valid and invalid inputs either
succeed with the state changed as asked, or raise a DemError naming the parameter with the
state intact. Derandomised and bounded (a fixed number of examples each) so CI time is fixed."""

from __future__ import annotations

import math

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import demcal  # noqa: E402

CASES = settings(max_examples=300, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])

#: Floats as users mistype them: ordinary, zero, negative, tiny, huge, NaN, infinities.
any_float = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1.0, 0.3, 0.5, 1.0]))


def state(sim: demcal.Simulation) -> tuple:
    """What a refused call must leave unchanged."""
    return (sim.n_particles, sim.n_walls, sim.positions.tobytes(), sim.velocities.tobytes(), sim.time, sim.steps)


def base() -> tuple[demcal.Simulation, int]:
    sim = demcal.Simulation(1e-5, threads=1)
    m = sim.add_material(density=2500.0, youngs_modulus=1e7, poisson_ratio=0.25)
    sim.set_interaction(m, m, restitution=0.5, sliding_friction=0.5)
    sim.add_particles([[0.0, 0.0, 0.1]], [0.01], material=m)
    return sim, m


@CASES
@given(density=any_float, e=any_float, nu=any_float)
def test_add_material(density, e, nu):
    sim, _ = base()
    try:
        k = sim.add_material(density=density, youngs_modulus=e, poisson_ratio=nu)
    except demcal.ParameterError as err:
        assert err.parameter in {"density", "youngs_modulus", "poisson_ratio"}
        assert err.parameter in str(err)
        return
    assert k == 1 and density > 0 and math.isfinite(density) and e > 0 and -1 < nu < 0.5


@CASES
@given(restitution=any_float, friction=any_float, mu_r=any_float, model=st.sampled_from(["A", "B", "C", "C-modified", "D", "E", "F"]))
def test_set_interaction(restitution, friction, mu_r, model):
    sim, m = base()
    try:
        rolling = demcal.rolling.model(model, mu_r=mu_r)
        sim.set_interaction(m, m, restitution=restitution, sliding_friction=friction, rolling=rolling)
    except demcal.ParameterError as err:
        assert err.parameter in {"restitution", "sliding_friction", "mu_r"}, err
        return
    assert 0 < restitution <= 1 and friction >= 0 and mu_r >= 0
    sim.step(3)


@CASES
@given(
    n=st.integers(1, 6),
    coords=st.lists(any_float, min_size=18, max_size=18),
    radii=st.lists(any_float, min_size=6, max_size=6),
    speed=any_float,
    overlap=st.one_of(st.none(), any_float),
)
def test_add_particles(n, coords, radii, speed, overlap):
    sim, m = base()
    before = state(sim)
    pos = np.array(coords[: 3 * n]).reshape(n, 3)
    r = np.array(radii[:n])
    vel = np.full((n, 3), speed)
    try:
        ids = sim.add_particles(pos, r, material=m, velocities=vel, max_overlap=overlap)
    except demcal.ParameterError as err:
        assert err.parameter in {"positions", "radii", "velocities", "max_overlap"}, err
        assert state(sim) == before
        return
    except MemoryError:  # pragma: no cover - not with six particles
        raise
    assert list(ids) == list(range(1, n + 1)) and sim.n_particles == n + 1
    assert np.all(np.isfinite(pos)) and np.all(r >= 1e-9)
    np.testing.assert_array_equal(sim.positions[1:], pos)


@CASES
@given(point=st.lists(any_float, min_size=3, max_size=3), normal=st.lists(any_float, min_size=3, max_size=3),
       lo=st.lists(any_float, min_size=3, max_size=3), hi=st.lists(any_float, min_size=3, max_size=3), inside=st.booleans())
def test_add_walls(point, normal, lo, hi, inside):
    sim, m = base()
    before = state(sim)
    for add in (lambda: sim.add_plane(point, normal, material=m), lambda: sim.add_box(lo, hi, material=m, inside=inside)):
        walls = sim.n_walls
        try:
            add()
        except (demcal.ParameterError, demcal.GeometryError) as err:
            assert isinstance(err, demcal.DemError)
            assert getattr(err, "parameter", getattr(err, "source", None)) in {"point", "normal", "lo", "hi", "wall"}, err
            assert sim.n_walls == walls
            continue
        assert sim.n_walls == walls + 1
    assert state(sim)[0] == before[0]
    try:
        sim.step(5)
    except demcal.SimulationDiverged:
        pass  # a wall that launched nothing can still meet a particle: a clean error if so


@CASES
@given(steps=st.integers(-5, 50), duration=st.one_of(st.floats(-1.0, 2e-3), st.sampled_from([math.nan, math.inf, -math.inf, 1e300, 1e8])),
       skin=any_float, threads=st.integers(-2, 100))
def test_stepping_and_settings(steps, duration, skin, threads):
    sim, _ = base()
    for call, names in ((lambda: sim.step(steps), {"n"}), (lambda: sim.run(duration), {"duration"}),
                        (lambda: setattr(sim, "skin", skin), {"skin"})):
        before = state(sim)
        try:
            call()
        except demcal.ParameterError as err:
            assert err.parameter in names, err
            assert state(sim) == before
    try:
        demcal.Simulation(1e-5, threads=threads)
    except demcal.ParameterError as err:
        assert err.parameter == "threads" and (threads < 1 or threads > 4)
