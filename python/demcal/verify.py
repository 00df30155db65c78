"""Single-contact verification benchmarks, run through the public API.

These are the Chung & Ooi (2011, Granular Matter 13:643) particle-impact tests and the classic
sliding-to-rolling problem, each compared with its analytical solution. ``demcal verify`` prints
the table; the test suite asserts every row. Impacts use Δt ≈ t_c/1000 unless stated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterable

import numpy as np

from demcal._core import Simulation

__all__ = ["Check", "run_all", "format_table", "BENCHMARKS"]

#: ∫₀¹ (1 − x^{5/2})^{−1/2} dx: the Hertz contact time is 2·HERTZ_TIME_INTEGRAL·δ_max/v.
HERTZ_TIME_INTEGRAL = 1.4716106

#: Rebound e_out of the Hertz model with ``no_tension`` for input e, from an independent RK4
#: quadrature of the dimensionless impact ODE (``crates/dem-core/tests/engine/restitution_recovered.rs``
#: computes it afresh and compares the engine with it).
NO_TENSION_TABLE = {0.2: 0.32486, 0.4: 0.47201, 0.6: 0.63229, 0.8: 0.80810}


@dataclass(frozen=True)
class Check:
    """One measured value next to its analytical one."""

    benchmark: str
    quantity: str
    measured: float
    expected: float
    tolerance: float
    absolute: bool = False

    @property
    def error(self) -> float:
        """Relative error (or absolute, for quantities whose expected value may be zero)."""
        if self.absolute:
            return abs(self.measured - self.expected)
        return abs(self.measured / self.expected - 1.0)

    @property
    def ok(self) -> bool:
        return bool(self.error <= self.tolerance)


def _sphere_mass(rho: float, r: float) -> float:
    return rho * 4.0 / 3.0 * math.pi * r**3


def _hertz(e_star: float, r_star: float, m_star: float, v: float) -> tuple[float, float, float]:
    delta = (15.0 * m_star * v * v / (16.0 * e_star * math.sqrt(r_star))) ** 0.4
    force = 4.0 / 3.0 * e_star * math.sqrt(r_star) * delta**1.5
    return delta, force, 2.0 * HERTZ_TIME_INTEGRAL * delta / v


@dataclass
class _Impact:
    max_overlap: float
    max_force: float
    contact_time: float
    velocity: np.ndarray
    spin: np.ndarray


def _measure(sim: Simulation, signed_overlap: Callable[[Simulation], float], max_steps: int = 200_000) -> _Impact:
    """Steps until the single contact of `sim` has come and gone; the duration comes from the
    zero crossings of the overlap, interpolated between steps."""
    max_overlap = max_force = 0.0
    start = end = None
    prev = (sim.time, signed_overlap(sim))
    for _ in range(max_steps):
        sim.step()
        now = (sim.time, signed_overlap(sim))
        cross = prev[0] + (now[0] - prev[0]) * prev[1] / (prev[1] - now[1]) if prev[1] != now[1] else now[0]
        if start is None and prev[1] <= 0.0 < now[1]:
            start = cross
        elif start is not None and prev[1] > 0.0 >= now[1]:
            end = cross
            break
        c = sim.contacts()
        if len(c["overlap"]):
            max_overlap = max(max_overlap, float(c["overlap"][0]))
            max_force = max(max_force, float(np.linalg.norm(c["normal_force"][0])))
        prev = now
    if start is None or end is None:
        raise RuntimeError("the impact did not complete")
    return _Impact(max_overlap, max_force, end - start, sim.velocities[0], sim.angular_velocities[0])


def _plane_impact(rho: float, e_mod: float, nu: float, r: float, v0: Iterable[float], w0: Iterable[float],
                  restitution: float, friction: float, dt: float, no_tension: bool = False,
                  **normal: object) -> _Impact:
    sim = Simulation(dt, gravity=(0.0, 0.0, 0.0), threads=1)
    m = sim.add_material(density=rho, youngs_modulus=e_mod, poisson_ratio=nu)
    wall = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=nu)
    sim.set_interaction(m, wall, restitution=restitution, sliding_friction=friction, no_tension=no_tension, **normal)  # type: ignore[arg-type]
    sim.add_plane((0, 0, 0), (0, 0, 1), material=wall)
    v = np.asarray(list(v0), dtype=float)
    gap = 0.5 * (-v[2]) * dt
    sim.add_particles([[0.0, 0.0, r + gap]], [r], material=m, velocities=[v], angular_velocities=[list(w0)])
    return _measure(sim, lambda s: r - float(s.positions[0, 2]))


def test1_two_spheres() -> list[Check]:
    """Elastic normal impact of two identical glass spheres (E = 48 GPa, ν = 0.2, ρ = 2800,
    R = 10 mm, each at 10 m/s)."""
    rho, e_mod, nu, r, v = 2800.0, 4.8e10, 0.2, 0.010, 10.0
    m = _sphere_mass(rho, r)
    d, f, t = _hertz(e_mod / (2 * (1 - nu * nu)), r / 2, m / 2, 2 * v)
    dt = t / 997.3
    sim = Simulation(dt, gravity=(0.0, 0.0, 0.0), threads=1)
    mat = sim.add_material(density=rho, youngs_modulus=e_mod, poisson_ratio=nu)
    sim.set_interaction(mat, mat, restitution=1.0, sliding_friction=0.0)
    gap = 0.5 * v * dt
    sim.add_particles([[-r - gap, 0, 0], [r + gap, 0, 0]], [r, r], material=mat, velocities=[[v, 0, 0], [-v, 0, 0]])
    out = _measure(sim, lambda s: 2 * r - float(np.linalg.norm(s.positions[0] - s.positions[1])))
    name = "C&O 1: two glass spheres"
    return [
        Check(name, "max overlap (m)", out.max_overlap, d, 5e-3),
        Check(name, "max force (N)", out.max_force, f, 5e-3),
        Check(name, "contact time (s)", out.contact_time, t, 5e-3),
        Check(name, "rebound speed (m/s)", -float(out.velocity[0]), v, 1e-4),
    ]


def test2_sphere_plane() -> list[Check]:
    """Elastic normal impact of a sphere (R = 0.1 m, 0.2 m/s) on a rigid plane: alumina and cast iron."""
    checks = []
    for label, rho, e_mod, nu in (("alumina", 4000.0, 3.8e11, 0.23), ("cast iron", 7000.0, 1.0e11, 0.25)):
        r, v = 0.1, 0.2
        d, f, t = _hertz(e_mod / (1 - nu * nu), r, _sphere_mass(rho, r), v)
        out = _plane_impact(rho, e_mod, nu, r, (0, 0, -v), (0, 0, 0), 1.0, 0.0, t / 997.3)
        name = f"C&O 2: {label} on rigid plane"
        checks += [
            Check(name, "max overlap (m)", out.max_overlap, d, 5e-3),
            Check(name, "max force (N)", out.max_force, f, 5e-3),
            Check(name, "contact time (s)", out.contact_time, t, 5e-3),
        ]
    return checks


def test3_restitution() -> list[Check]:
    """Restitution recovered from sphere–plane impacts (Hertz), with tension and with no_tension."""
    rho, e_mod, nu, r, v = 2500.0, 1e8, 0.3, 0.005, 1.0
    _, _, t = _hertz(e_mod / (1 - nu * nu), r, _sphere_mass(rho, r), v)
    checks = []
    for e in (0.2, 0.4, 0.6, 0.8, 1.0):
        out = _plane_impact(rho, e_mod, nu, r, (0, 0, -v), (0, 0, 0), e, 0.0, t / 1000.0)
        checks.append(Check("C&O 3: restitution", f"e_out at e = {e}", float(out.velocity[2]) / v, e, 2e-3))
    for e, expected in NO_TENSION_TABLE.items():
        out = _plane_impact(rho, e_mod, nu, r, (0, 0, -v), (0, 0, 0), e, 0.0, t / 1000.0, no_tension=True)
        checks.append(Check("C&O 3: restitution, no_tension", f"e_out at e = {e}", float(out.velocity[2]) / v, expected, 2e-3))
    return checks


def test4_oblique() -> list[Check]:
    """Oblique impact of an alumina sphere (R = 2.55 mm, 3.9 m/s, μ = 0.092, elastic) at
    incidence angles in the gross-sliding regime, against the rigid-body impulse solution."""
    rho, e_mod, nu, r, v, mu = 4000.0, 3.8e11, 0.23, 0.00255, 3.9, 0.092
    _, _, t = _hertz(e_mod / (1 - nu * nu), r, _sphere_mass(rho, r), v)
    checks = []
    for angle in (45.0, 60.0, 75.0):
        a = math.radians(angle)
        vt, vn = v * math.sin(a), v * math.cos(a)
        out = _plane_impact(rho, e_mod, nu, r, (vt, 0, -vn), (0, 0, 0), 1.0, mu, t / 1000.0)
        name = f"C&O 4: oblique {angle:.0f} deg"
        checks += [
            Check(name, "tangential rebound / v0", float(out.velocity[0]) / v, (vt - 2 * mu * vn) / v, 0.01, absolute=True),
            Check(name, "rebound spin (rad/s)", float(out.spin[1]), 2.5 * 2 * mu * vn / r, 0.01),
        ]
    return checks


def test6_spin() -> list[Check]:
    """A spinning alumina sphere (ω₀ = −4000 rad/s about y) hitting the plane head-on at 3.9 m/s."""
    rho, e_mod, nu, r, vn, mu, w0 = 4000.0, 3.8e11, 0.23, 0.00255, 3.9, 0.092, -4000.0
    _, _, t = _hertz(e_mod / (1 - nu * nu), r, _sphere_mass(rho, r), vn)
    out = _plane_impact(rho, e_mod, nu, r, (0, 0, -vn), (0, w0, 0), 1.0, mu, t / 1000.0)
    impulse = 2 * mu * vn
    name = "C&O 6: spinning impact"
    return [
        Check(name, "rebound v_x / impulse", float(out.velocity[0]) / impulse, -1.0, 0.01, absolute=True),
        Check(name, "rebound spin (rad/s)", float(out.spin[1]), w0 + 2.5 * impulse / r, 0.01),
    ]


def sliding_to_rolling() -> list[Check]:
    """A sphere launched at v₀ = 1 m/s without spin on a plane (μ = 0.3) rolls from
    t* = 2v₀/(7μg) at 5/7 v₀."""
    r, rho, g, mu, v0, e_mod, nu = 0.01, 2500.0, 9.81, 0.3, 1.0, 1e7, 0.25
    sim = Simulation(1e-5, gravity=(0, 0, -g), threads=1)
    m = sim.add_material(density=rho, youngs_modulus=e_mod, poisson_ratio=nu)
    wall = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=nu)
    sim.set_interaction(m, wall, restitution=0.5, sliding_friction=mu)
    sim.add_plane((0, 0, 0), (0, 0, 1), material=wall)
    mass = _sphere_mass(rho, r)
    delta = (mass * g / (4 / 3 * e_mod / (1 - nu * nu) * math.sqrt(r))) ** (2 / 3)
    sim.add_particles([[0, 0, r - delta]], [r], material=m, velocities=[[v0, 0, 0]])
    t_star = 2 * v0 / (7 * mu * g)
    t_roll = None
    chunk = 10
    while sim.time < 2 * t_star:
        sim.step(chunk)
        slip = float(sim.velocities[0, 0] - sim.angular_velocities[0, 1] * r)
        if t_roll is None and slip < 1e-3 * v0:
            t_roll = sim.time
    name = "sliding to rolling"
    return [
        Check(name, "time to rolling (s)", float("nan") if t_roll is None else t_roll, t_star, 0.01),
        Check(name, "rolling speed (m/s)", float(sim.velocities[0, 0]), 5 / 7 * v0, 2e-3),
    ]


def hooke_contact_time() -> list[Check]:
    """Linear spring-dashpot: contact time π√(m*/k_n)/√(1−ζ²) and exact restitution (e = 0.5)."""
    rho, r, k, e, v = 2500.0, 0.005, 2e4, 0.5, 1.0
    m = _sphere_mass(rho, r)
    lne = math.log(e)
    zeta = -lne / math.sqrt(lne * lne + math.pi**2)
    tc = math.pi * math.sqrt(m / k) / math.sqrt(1 - zeta * zeta)
    out = _plane_impact(rho, 1e8, 0.3, r, (0, 0, -v), (0, 0, 0), e, 0.0, tc / 997.3, normal="hooke", k_n=k)
    name = "linear spring-dashpot"
    return [
        Check(name, "contact time (s)", out.contact_time, tc, 2e-3),
        Check(name, "restitution", float(out.velocity[2]) / v, e, 2e-3),
    ]


BENCHMARKS: dict[str, Callable[[], list[Check]]] = {
    "test1": test1_two_spheres,
    "test2": test2_sphere_plane,
    "test3": test3_restitution,
    "test4": test4_oblique,
    "test6": test6_spin,
    "rolling": sliding_to_rolling,
    "hooke": hooke_contact_time,
}


def run_all(names: Iterable[str] | None = None) -> list[Check]:
    """Runs the named benchmarks (all by default) and returns every check."""
    out: list[Check] = []
    for name in names or BENCHMARKS:
        out += BENCHMARKS[name]()
    return out


def format_table(checks: list[Check]) -> str:
    """A plain-text table of the checks."""
    rows = [("benchmark", "quantity", "measured", "analytical", "error", "tol", "")]
    for c in checks:
        rows.append((c.benchmark, c.quantity, f"{c.measured:.6g}", f"{c.expected:.6g}", f"{c.error:.2e}", f"{c.tolerance:.0e}",
                     "ok" if c.ok else "FAIL"))
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(r, widths)).rstrip() for r in rows]
    lines.insert(1, "-" * len(lines[0]))
    return "\n".join(lines)
