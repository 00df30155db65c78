"""Rolling resistance from Python: the model registry, its refusals, the per-contact torques,
and the heap comparison of the models."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import demcal
from demcal.scenes.poured_heap import poured_heap


def test_available_lists_every_model_with_units_and_defaults():
    av = demcal.rolling.available()
    assert list(av) == ["none", "A", "B", "C", "C-modified", "D", "E", "F"]
    assert av["B"]["params"]["mu_r"]["unit"] == "s/m"
    assert av["A"]["params"]["mu_r"]["unit"] == "1"
    c = av["C-modified"]["params"]
    assert c["eta_r"]["default"] == "0.3" and c["j_n"]["default"] == "0.4" and c["stiffness"]["default"] == "seed"
    assert set(av["F"]["params"]) == {"mu_r", "k_roll", "gamma_roll", "eta_r", "mu_r_unit"}
    # Every model with a mu_r says what it multiplies: per radius by default, or a length.
    for key, m in av.items():
        if key != "none":
            assert m["params"]["mu_r_unit"]["default"] == ("s/m" if key == "B" else "1"), key


def test_model_objects_carry_their_parameters():
    m = demcal.rolling.model("C", mu_r=0.1, stiffness="iwashita", eta_r=0.0)
    assert m.key == "C" and m.params == {"mu_r": 0.1, "eta_r": 0.0, "stiffness": "iwashita", "mu_r_unit": "1"}
    assert m == demcal.rolling.model("C", mu_r=0.1, stiffness="iwashita", eta_r=0.0)
    assert "C" in repr(m)


@pytest.mark.parametrize(
    "key, params, name, hint",
    [
        ("Z", {"mu_r": 0.1}, "rolling", "C-modified"),
        ("A", {}, "mu_r", "needs mu_r"),
        ("A", {"mu_r": -0.1}, "mu_r", ">= 0"),
        ("A", {"mu_r": 0.1, "eta_r": 0.3}, "eta_r", "valid: mu_r"),
        ("C", {"mu_r": 0.1, "stiffness": "hard"}, "stiffness", "iwashita"),
        ("C", {"mu_r": 0.1, "stiffness": "ai2011", "j_n": 0.4}, "j_n", "seed"),
        ("C", {"mu_r": 0.1, "j_n": 0.0}, "j_n", "> 0"),
        ("E", {"mu_r": 0.1, "gamma_roll": 1.0}, "gamma_roll", "valid"),
        ("F", {"mu_r": 0.1, "k_roll": -5.0}, "k_roll", "> 0"),
        ("C", {"mu_r": "high"}, "mu_r", "number"),
    ],
)
def test_refusals_name_the_parameter_and_list_choices(key, params, name, hint):
    with pytest.raises(demcal.ParameterError) as err:
        demcal.rolling.model(key, **params)
    assert err.value.parameter == name
    assert hint in str(err.value)


def sphere_on_plane(rolling, v0=(0.5, 0.0, 0.0)):
    sim = demcal.Simulation(1e-5, threads=1)
    m = sim.add_material(density=1056.0, youngs_modulus=4e7, poisson_ratio=0.49)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.49)
    sim.set_interaction(m, w, restitution=0.9, sliding_friction=0.8, rolling=rolling)
    sim.add_plane((0, 0, 0), (0, 0, 1), material=w)
    sim.add_particles([[0, 0, 0.005 - 1e-6]], [0.005], material=m, velocities=[v0], angular_velocities=[[0, v0[0] / 0.005, 0]])
    return sim


def test_contacts_report_rolling_torques():
    sim = sphere_on_plane(demcal.rolling.model("A", mu_r=0.2))
    sim.step(10)
    c = sim.contacts()
    assert c["rolling_torque_i"].shape == (1, 3) and c["rolling_torque_j"].shape == (1, 3)
    f_n = c["normal_force"][0][2]
    # A at a wall: −μ_r R_i F_N against the spin (+y).
    assert c["rolling_torque_i"][0][1] == pytest.approx(-0.2 * 0.005 * f_n, rel=1e-12)
    none = sphere_on_plane(None)
    none.step(10)
    assert np.all(none.contacts()["rolling_torque_i"] == 0.0)


def test_rolling_key_string_is_accepted_where_it_needs_no_parameters():
    sim = demcal.Simulation(1e-5)
    m = sim.add_material(density=1.0, youngs_modulus=1e7, poisson_ratio=0.2)
    sim.set_interaction(m, m, restitution=0.5, sliding_friction=0.5, rolling="none")
    with pytest.raises(demcal.ParameterError, match="mu_r"):
        sim.set_interaction(m, m, restitution=0.5, sliding_friction=0.5, rolling="C")


@pytest.fixture(scope="module")
def heaps():
    """Small poured heaps (600 spheres of 5 mm, mu_s = 0.5), one per model of interest."""
    warnings.simplefilter("ignore", demcal.TimeStepWarning)
    cases = {
        "C low": demcal.rolling.model("C", mu_r=0.02),
        "C": demcal.rolling.model("C", mu_r=0.1),
        "A": demcal.rolling.model("A", mu_r=0.1),
        "B": demcal.rolling.model("B", mu_r=0.5),
    }
    return {k: poured_heap(m, n=600, seed=1) for k, m in cases.items()}


def test_c_holds_a_static_heap_whose_angle_grows_with_mu_r(heaps):
    c, low = heaps["C"], heaps["C low"]
    assert c.angle_deg > 15.0 and c.fit_r2 > 0.8, (c.angle_deg, c.fit_r2)
    assert c.angle_deg > low.angle_deg + 5.0
    assert c.height > low.height


def test_a_keeps_creeping_where_c_comes_to_rest(heaps):
    # A's torque flips sign with the spin, so its heap chatters: after settling the typical
    # (median) sphere still moves, while C's heap is still (a lone sphere on the floor may roll).
    a, c = heaps["A"].median_speed, heaps["C"].median_speed
    assert c < 1e-5, c
    assert a > 10.0 * c, (a, c)


def test_b_gives_the_lowest_heap(heaps):
    b = heaps["B"]
    assert b.height < min(heaps["A"].height, heaps["C"].height)
    assert not (b.angle_deg > min(heaps["A"].angle_deg, heaps["C"].angle_deg))
