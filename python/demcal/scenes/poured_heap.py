"""A small poured heap: the quick scene for comparing rolling models.

Polydisperse spheres are poured in small batches from just above the top of the growing heap
onto a rough floor, then left to settle; the heap's angle and residual motion depend on the
rolling-resistance model. The heap angle is measured from particle data
(:func:`demcal.measure.radial_heap_angle`): the top surface (highest z + R) in radial bins one
diameter wide, fitted by a straight line over 15–85 % of the heap height, which leaves out the
toe and the apex.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from demcal._core import CohesionModel, RollingModel, Simulation
from demcal.measure import radial_heap_angle

__all__ = ["HeapResult", "poured_heap"]


@dataclass
class HeapResult:
    """What a column collapse produced."""

    angle_deg: float
    """Heap angle from the radial profile fit, degrees."""
    height: float
    """Heap height (highest z + R), m."""
    fit_r2: float
    """R² of the profile fit."""
    kinetic_energy: float
    """Translational + rotational kinetic energy at the end, J."""
    median_speed: float = 0.0
    """Median particle speed at the end, m/s: robust to the odd sphere still rolling on the floor."""
    energy_history: list[tuple[float, float]] = field(default_factory=list)
    """(time, kinetic energy) samples."""
    n_particles: int = 0
    wall_time: float = 0.0


def _batch(rng: np.random.Generator, k: int, radius: float, spread: float, disc: float, z: float,
           existing: np.ndarray, existing_radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Up to `k` spheres in a horizontal disc of radius `disc` at height `z`, overlapping neither
    each other nor `existing` (rejection sampling; fewer if the disc is crowded)."""
    rmax = radius * (1.0 + spread)
    near = np.abs(existing[:, 2] - z) < 4.0 * rmax if len(existing) else np.zeros(0, bool)
    others, other_r = existing[near], existing_radii[near]
    pts: list[np.ndarray] = []
    for _ in range(50 * k):
        if len(pts) == k:
            break
        p = np.array([*rng.uniform(-disc, disc, 2), z + rng.uniform(0.0, 2.0 * rmax)])
        if math.hypot(p[0], p[1]) > disc - rmax:
            continue
        if any(np.linalg.norm(p - q) <= 2.0 * rmax for q in pts):
            continue
        if len(others) and (np.linalg.norm(others - p, axis=1) <= other_r + rmax).any():
            continue
        pts.append(p)
    radii = radius * (1.0 + rng.uniform(-spread, spread, len(pts)))
    return np.array(pts).reshape(-1, 3), radii


def poured_heap(rolling: RollingModel | None, *, n: int = 600, radius: float = 0.0025, spread: float = 0.1,
                sliding_friction: float = 0.5, restitution: float = 0.5, youngs_modulus: float = 1e6,
                density: float = 2500.0, dt: float = 4e-5, batch: int = 12, interval: float = 0.03,
                drop_diameters: float = 3.0, settle: float = 1.0, seed: int = 0, threads: int | None = None,
                sample_every: float = 0.05, cohesion: CohesionModel | None = None) -> HeapResult:
    """Pours `n` spheres (radius ± `spread`) onto a floor, `batch` every `interval` seconds from
    `drop_diameters` above the heap top, settles for `settle` seconds, and measures the heap.

    The same rolling model, and adhesion `cohesion` (:func:`demcal.cohesion.model`), act between
    particles and with the floor.
    """
    rng = np.random.default_rng(seed)
    sim = Simulation(dt, gravity=(0.0, 0.0, -9.81), threads=threads)
    m = sim.add_material(density=density, youngs_modulus=youngs_modulus, poisson_ratio=0.25)
    floor = sim.add_material(density=density, youngs_modulus=youngs_modulus, poisson_ratio=0.25)
    for b in (m, floor):
        sim.set_interaction(m, b, restitution=restitution, sliding_friction=sliding_friction, rolling=rolling, cohesion=cohesion)
    sim.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), material=floor)
    d = 2.0 * radius
    t0 = time.perf_counter()
    history: list[tuple[float, float]] = []
    next_sample = sample_every
    while sim.n_particles < n:
        x, r = sim.positions, sim.radii
        # The heap top: the highest particle that has come (nearly) to rest, not one in flight.
        resting = np.linalg.norm(sim.velocities, axis=1) < 0.05 if len(x) else np.zeros(0, bool)
        top = float((x[resting, 2] + r[resting]).max()) if resting.any() else 0.0
        pts, radii = _batch(rng, min(batch, n - sim.n_particles), radius, spread, 3.5 * d, top + drop_diameters * d, x, r)
        sim.add_particles(pts, radii, material=m, velocities=np.tile([0.0, 0.0, -0.2], (len(pts), 1)))
        sim.run(interval)
        if sim.time >= next_sample:
            history.append((sim.time, sum(sim.kinetic_energy())))
            next_sample += sample_every
    end = sim.time + settle
    while sim.time < end - 0.5 * dt:
        sim.run(min(sample_every, end - sim.time))
        history.append((sim.time, sum(sim.kinetic_energy())))
    wall = time.perf_counter() - t0
    angle, height, r2 = radial_heap_angle(sim.positions, sim.radii, bin_width=d)
    median_speed = float(np.median(np.linalg.norm(sim.velocities, axis=1)))
    return HeapResult(angle, height, r2, history[-1][1], median_speed, history, sim.n_particles, wall)
