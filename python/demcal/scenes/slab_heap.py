"""A heap poured in a slab periodic in its depth: the plane heap of a long pile, with no side walls.

Spheres fall from a slot (|x| < `slot_half`, the slab's whole depth, heights `drop`) at a
constant count rate onto a frictional floor `floor_length` long; the slab repeats along y with
period `depth`, so the heap has no side walls to lean on. Spheres that roll off the floor's
ends are removed (a sink beyond each end), as LIGGGHTS loses atoms that leave a non-periodic
box. The heap angle is measured from the surface profile along x (highest z + R per bin one
diameter wide, the flanks fitted over 15–85 % of the height, :func:`demcal.measure.flank_angles`).

This is the scene of issue 28's peer benchmark (``benchmarks/periodic_heap.py``: 6 000 spheres
of 14 mm, a 0.16 m slab, μ_r = 0.1 and 0.3, next to LIGGGHTS on the same scene).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from demcal._core import Simulation
from demcal.measure import flank_angles, surface_profile
from demcal.rolling import model

__all__ = ["SlabHeapResult", "slab_heap", "SLAB_MATERIAL"]

SLAB_MATERIAL = {"density": 7860.0, "youngs_modulus": 5e6, "poisson_ratio": 0.25, "restitution": 0.75, "sliding_friction": 0.75}
"""The spheres and the floor (the peers benchmark's material)."""


@dataclass
class SlabHeapResult:
    """What a slab heap measured."""

    angle_deg: float
    """Mean of the two flank angles, degrees."""
    left_deg: float
    right_deg: float
    height: float
    """Highest z + R of the profile, m."""
    n_particles: int
    inserted: int
    removed: int
    """Spheres that rolled off the floor's ends."""
    kinetic_energy: float
    """At the end, J."""
    wall_time: float
    particle_steps_per_s: float
    crossed: int
    """Spheres that crossed the periodic boundary at least once."""


def slab_heap(n: int = 6000, mu_r: float = 0.1, diameter: float = 0.014, depth: float = 0.16, floor_length: float = 1.4,
              slot_half: float = 0.04, drop: tuple[float, float] = (0.45, 0.55), rate: float = 4000.0, t_end: float = 3.5,
              dt: float = 5e-5, rolling: str = "C", threads: int | None = None, seed: int = 1, side_walls: bool = False,
              every: int = 50) -> SlabHeapResult:
    """Pours `n` spheres of `diameter` at `rate` per second (a batch every `every` steps) into the slab and
    runs to `t_end` (s); rolling model `rolling` with μ_r (the torque arm μ_r R*, Iwashita
    stiffness, no dashpot: LIGGGHTS' ``epsd2``). `side_walls`: the slab between two frictional
    walls at y = 0 and y = `depth` instead of periodic."""
    r = 0.5 * diameter
    sim = Simulation(dt=dt, gravity=(0.0, 0.0, -9.81), threads=threads, periodic=None if side_walls else {"y": (0.0, depth)})
    m = SLAB_MATERIAL
    mat = sim.add_material(density=m["density"], youngs_modulus=m["youngs_modulus"], poisson_ratio=m["poisson_ratio"])
    sim.set_interaction(mat, mat, restitution=m["restitution"], sliding_friction=m["sliding_friction"],
                        rolling=model(rolling, mu_r=mu_r, stiffness="iwashita", eta_r=0.0))
    sim.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), material=mat)
    if side_walls:
        sim.add_plane((0.0, 0.0, 0.0), (0.0, 1.0, 0.0), material=mat)
        sim.add_plane((0.0, depth, 0.0), (0.0, -1.0, 0.0), material=mat)
    half = 0.5 * floor_length
    for sign in (-1.0, 1.0):
        sim.add_sink(beyond=((sign * half, 0.0, 0.0), (sign, 0.0, 0.0)), every=100)
    # Whole spheres in the slot: their centres within one radius of its faces.
    sim.add_source([r], mat, rate=rate, box=((-slot_half, 0.0, drop[0]), (slot_half, depth, drop[1])), every=every,
                   stop=n / rate + 1e-9, seed=seed)
    sim.keep_pair_forces = False
    t0 = time.perf_counter()
    steps = int(round(t_end / dt))
    count = 0
    done = 0
    while done < steps:
        k = min(20_000, steps - done)
        sim.step(k)
        done += k
        count += k * sim.n_particles
    wall = time.perf_counter() - t0
    x, radii = sim.positions, sim.radii
    profile = surface_profile(x, radii, diameter, (-half, half))
    left, right = flank_angles(profile, kind="heap")
    ke = sum(sim.kinetic_energy())
    images = sim.images
    return SlabHeapResult(
        angle_deg=0.5 * (left.angle_deg + right.angle_deg), left_deg=left.angle_deg, right_deg=right.angle_deg,
        height=float(profile.z.max()) if len(profile.z) else 0.0, n_particles=sim.n_particles,
        inserted=sim.source_inserted(0)[0], removed=sim.removed[0], kinetic_energy=ke, wall_time=wall,
        particle_steps_per_s=count / wall, crossed=int((images[:, 1] != 0).sum()))
