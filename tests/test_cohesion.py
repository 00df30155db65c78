"""Cohesion from Python: the registry, the refusals, the JKR closed forms against a settled
sphere, the ledger's adhesion term, and a cohesive heap steeper than a dry one."""

from __future__ import annotations

import math

import numpy as np
import pytest

import demcal
from demcal.scenes.poured_heap import poured_heap


def test_available_lists_every_model_with_its_unit() -> None:
    av = demcal.cohesion.available()
    assert set(av) == {"none", "sjkr", "sjkr2", "jkr"}
    assert av["jkr"]["params"]["work"]["unit"] == "J/m²"
    assert av["sjkr"]["params"]["energy_density"]["unit"] == "J/m³"
    assert demcal.cohesion.KEYS == ("none", "sjkr", "sjkr2", "jkr")
    m = demcal.cohesion.model("sjkr2", energy_density=3e4)
    assert m.key == "sjkr2" and m.params == {"energy_density": 3e4}
    assert m == demcal.cohesion.model("sjkr2", energy_density=3e4)
    assert "sjkr2" in repr(m)


@pytest.mark.parametrize(
    ("key", "params", "names"),
    [
        ("glue", {"work": 0.1}, ["cohesion", "glue", "jkr"]),
        ("jkr", {"energy_density": 1.0}, ["energy_density", "work"]),
        ("jkr", {}, ["cohesion", "work"]),
        ("sjkr", {"energy_density": -5.0}, ["energy_density", "-5"]),
        ("jkr", {"work": float("nan")}, ["work", "NaN"]),
    ],
)
def test_bad_models_are_refused_naming_the_parameter(key: str, params: dict[str, float], names: list[str]) -> None:
    with pytest.raises(demcal.ParameterError) as e:
        demcal.cohesion.model(key, **params)
    msg = str(e.value)
    assert "\n" not in msg
    for n in names:
        assert n in msg, msg


def test_jkr_needs_the_hertz_law() -> None:
    sim = demcal.Simulation(1e-5)
    m = sim.add_material(density=2500, youngs_modulus=1e7, poisson_ratio=0.25)
    with pytest.raises(demcal.ParameterError, match="hertz"):
        sim.set_interaction(m, m, 0.5, 0.5, normal="hooke", k_n=1e3, cohesion=demcal.cohesion.model("jkr", work=0.1))
    with pytest.raises(demcal.ParameterError, match="cohesion"):
        sim.set_interaction(m, m, 0.5, 0.5, cohesion="jkr")  # type: ignore[arg-type]


def _resting(cohesion: demcal.cohesion.CohesionModel) -> tuple[demcal.Simulation, float]:
    r, rho, e, nu = 0.005, 2500.0, 1e7, 0.25
    sim = demcal.Simulation(1e-5, gravity=(0.0, 0.0, -9.81))
    m = sim.add_material(density=rho, youngs_modulus=e, poisson_ratio=nu)
    sim.set_interaction(m, m, restitution=0.3, sliding_friction=0.5, cohesion=cohesion)
    sim.add_plane((0, 0, 0), (0, 0, 1), material=m)
    sim.add_particles([[0.0, 0.0, r - 1e-7]], [r], material=m)
    sim.track_energy = True
    sim.run(0.2)
    return sim, e / (2.0 * (1.0 - nu * nu))


def test_a_resting_sphere_has_the_jkr_equilibrium_overlap() -> None:
    work, r = 1.0, 0.005
    sim, e_star = _resting(demcal.cohesion.model("jkr", work=work))
    weight = 2500.0 * 4.0 / 3.0 * math.pi * r**3 * 9.81
    closed = demcal.cohesion.jkr(work, r, e_star, force=weight)
    overlap = r - float(sim.positions[0, 2])
    # Tolerance 0.2 %: the sphere is at rest (|v| < 1e-6 m/s) on the JKR curve.
    assert overlap == pytest.approx(closed["overlap"], rel=2e-3)
    assert closed["pull_off_force"] == pytest.approx(1.5 * math.pi * work * r, rel=1e-12)
    assert closed["separation"] == pytest.approx(0.75 * (math.pi**2 * work**2 * r / e_star**2) ** (1 / 3), rel=1e-12)
    en = sim.energy()
    # One contact formed once: the ledger booked its hysteresis, and the balance closes.
    assert en["dissipated_adhesion"] == pytest.approx(closed["formation_loss"], rel=1e-9)
    assert en["elastic_normal"] < 0.0


def test_jkr_closed_forms_refuse_a_pull_beyond_the_pull_off_force() -> None:
    f = demcal.cohesion.jkr(0.1, 0.005, 1e7)
    with pytest.raises(demcal.ParameterError, match="force"):
        demcal.cohesion.jkr(0.1, 0.005, 1e7, force=-2.0 * f["pull_off_force"])
    with pytest.raises(demcal.ParameterError, match="radius"):
        demcal.cohesion.jkr(0.1, -1.0, 1e7)


def test_a_cohesive_heap_is_steeper_than_a_dry_one() -> None:
    # 600 spheres of 5 mm poured onto a floor with rolling resistance C, μ_r = 0.1: the dry heap
    # stands at about 22°; adhesion of about twice a sphere's weight (SJKR k = 1.5e4 J/m³, JKR
    # W = 0.3 J/m², pull-off 1.8 mN against a weight of 1.6 mN) holds it steeper by > 5°.
    rolling = demcal.rolling.model("C", mu_r=0.1)
    dry = poured_heap(rolling, n=600, seed=1)
    sjkr = poured_heap(rolling, n=600, seed=1, cohesion=demcal.cohesion.model("sjkr", energy_density=1.5e4))
    jkr = poured_heap(rolling, n=600, seed=1, cohesion=demcal.cohesion.model("jkr", work=0.3))
    print(f"heap angles: dry {dry.angle_deg:.1f}°, sjkr {sjkr.angle_deg:.1f}°, jkr {jkr.angle_deg:.1f}°")
    assert np.isfinite([dry.angle_deg, sjkr.angle_deg, jkr.angle_deg]).all()
    assert dry.angle_deg > 15.0
    assert sjkr.angle_deg > dry.angle_deg + 5.0
    assert jkr.angle_deg > dry.angle_deg + 5.0
