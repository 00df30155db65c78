"""A flat-bottomed cylindrical hopper discharging through a central orifice into a sink: the
scene that checks the discharge rate against Beverloo's correlation,

    W = C ρ_b √g (D − k d)^{5/2},  C = 0.58, k = 1.5 (Beverloo, Leniger & van de Velde 1961;
    Nedderman 1992),

with ρ_b the bulk density of the settled bed, D the orifice and d the particle diameter. The
rate is the slope of the mass a sink below the orifice has taken, against time, over the
steady part of the flow (the rate of a flat-bottomed hopper does not depend on the fill height
while the bed is higher than about the orifice).

The bed is a jittered lattice let settle onto a closed floor (an annulus mesh with a flap below
the hole); the flap then drops away.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from demcal._core import Simulation, Translate
from demcal.scenes.lifting import tube

__all__ = ["HopperResult", "hopper_discharge", "beverloo"]


def beverloo(orifice: float, d: float, bulk_density: float, c: float = 0.58, k: float = 1.5, g: float = 9.81) -> float:
    """Beverloo's mass flow rate W = C ρ_b √g (D − k d)^{5/2}, kg/s."""
    return float(c * bulk_density * math.sqrt(g) * max(orifice - k * d, 0.0) ** 2.5)


@dataclass
class HopperResult:
    """What a discharge measured."""

    rate: float
    """Mass flow rate into the sink over the steady window, kg/s."""
    beverloo: float
    """Beverloo's rate at the bed's bulk density, kg/s."""
    bulk_density: float
    """Mass per volume of the settled bed away from its floor and top, kg/m³."""
    n_particles: int
    removed_mass: float
    """Mass the sink took, kg."""
    mass_error: float
    """|initial + inserted − present − removed| / initial: mass conservation."""
    fit_r2: float
    wall_time: float
    inserted_mass: float = 0.0
    """Mass the feeding source inserted, kg."""


def _annulus(r_in: float, r_out: float, n: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """A flat ring at z = 0 between radii `r_in` and `r_out` as 2n triangles (normal +z)."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    inner = np.column_stack([r_in * np.cos(a), r_in * np.sin(a), np.zeros(n)])
    outer = np.column_stack([r_out * np.cos(a), r_out * np.sin(a), np.zeros(n)])
    v = np.concatenate([inner, outer])
    t = [[k, n + k, n + (k + 1) % n] for k in range(n)] + [[k, n + (k + 1) % n, (k + 1) % n] for k in range(n)]
    return v, np.array(t)


def hopper_discharge(orifice: float, *, d: float = 0.004, hopper_radius: float = 0.045, fill_height: float = 0.08,
                     spread: float = 0.05, sliding_friction: float = 0.5, restitution: float = 0.5,
                     youngs_modulus: float = 1e7, density: float = 2500.0, dt: float = 1e-5, settle: float = 0.3,
                     measure: tuple[float, float] = (0.15, 0.6), every: int = 50, seed: int = 0,
                     feed_rate: float | None = None, threads: int | None = None) -> HopperResult:
    """Fills the hopper to about `fill_height` (m) with spheres of diameter `d` (± `spread`),
    settles for `settle` s, opens the orifice of diameter `orifice` (m), and measures the rate
    into the sink between `measure[0]` and `measure[1]` s after the opening. With `feed_rate`
    (kg/s) a source above the bed feeds the hopper from the opening on."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    sim = Simulation(dt, gravity=(0.0, 0.0, -9.81), threads=threads)
    m = sim.add_material(density=density, youngs_modulus=youngs_modulus, poisson_ratio=0.25)
    steel = sim.add_material(density=7800.0, youngs_modulus=math.inf, poisson_ratio=0.3)
    sim.set_interaction(m, m, restitution=restitution, sliding_friction=sliding_friction)
    sim.set_interaction(m, steel, restitution=restitution, sliding_friction=sliding_friction)
    height = 1.6 * fill_height
    v, t = tube(hopper_radius, height + 0.05, n=64)
    sim.add_mesh(v, t, material=steel)
    v, t = _annulus(0.5 * orifice, hopper_radius + d, n=64)
    sim.add_mesh(v, t, material=steel)
    flap = sim.add_box((-orifice, -orifice, -0.01), (orifice, orifice, 0.0), material=steel, inside=False)
    # A jittered lattice, loose (settles to about fill_height).
    dmax = d * (1.0 + spread)
    a = 1.05 * dmax
    g = np.arange(-hopper_radius, hopper_radius, a)
    zs = np.arange(0.5 * a, height, a)
    pts = np.array([[x, y, z] for z in zs for x in g for y in g if math.hypot(x, y) < hopper_radius - 0.6 * dmax])
    pts += rng.uniform(-0.02 * d, 0.02 * d, pts.shape)
    radii = 0.5 * d * (1.0 + rng.uniform(-spread, spread, len(pts)))
    vel = rng.normal(0.0, 0.05, pts.shape)
    sim.add_particles(pts, radii, material=m, velocities=vel)
    sim.run(settle)
    x, r = sim.positions, sim.radii
    top = float(np.percentile(x[:, 2] + r, 98))
    slab = (x[:, 2] > 2 * d) & (x[:, 2] < top - 2 * d)
    bulk = float(sim.masses[slab].sum()) / (math.pi * hopper_radius**2 * (top - 4 * d))
    mass0 = float(sim.masses.sum())
    sink = sim.add_sink(beyond=((0.0, 0.0, -0.05), (0.0, 0.0, -1.0)), every=every)
    t_open = sim.time
    sim.set_wall_motion(flap, Translate((0.0, 0.0, -3.0), start=t_open, stop=t_open + 0.2))
    source = None
    if feed_rate is not None:
        source = sim.add_source(radii=[0.5 * d * (1 - spread), 0.5 * d, 0.5 * d * (1 + spread)], material=m, mass_rate=feed_rate,
                                cylinder=((0.0, 0.0, top + 2 * d), (0.0, 0.0, 1.0), hopper_radius - d, 0.03), velocity=(0.0, 0.0, -0.5),
                                every=every, start=t_open, seed=seed)
    sim.run(measure[1])
    log = sim.sink_log(sink)
    tt, mm = log["time"] - t_open, np.cumsum(log["mass"])
    sel = (tt >= measure[0]) & (tt <= measure[1])
    if sel.sum() < 3:
        rate, r2 = float("nan"), float("nan")
    else:
        slope, icpt = np.polyfit(tt[sel], mm[sel], 1)
        pred = slope * tt[sel] + icpt
        ss = float(((mm[sel] - mm[sel].mean()) ** 2).sum())
        rate, r2 = float(slope), 1.0 - float(((mm[sel] - pred) ** 2).sum()) / ss if ss > 0 else float("nan")
    removed = float(log["mass"].sum())
    present = float(sim.masses.sum())
    inserted = sim.source_inserted(source)[1] if source is not None else 0.0
    return HopperResult(rate, beverloo(orifice, d, bulk), bulk, len(pts), removed, abs(mass0 + inserted - present - removed) / mass0, r2,
                        time.perf_counter() - t0, inserted)
