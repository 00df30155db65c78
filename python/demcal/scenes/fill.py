"""Filling a region with particles from a PSD and letting them settle (reusable by any scene).

Two ways in, both on the same lattice: the region's cross-section is covered by a square lattice
whose spacing is the largest diameter plus 5 %, and the PSD's diameters are shuffled over its
sites, jittered sideways. Nothing is ever inserted overlapping another particle.

``rain_fill`` inserts two lattice layers at a time just above the highest resting particle (or
the region's floor) and waits for them to come to rest before the next batch: dropping from about
two diameters keeps impacts gentle, and the waiting is most of a fill's simulated time.
``pour_fill`` pours: one layer at a time, moving down at ``speed``, inserted as soon as the layer
before has fallen one lattice spacing, one spacing above the bed's surface (estimated from the
volume poured so far, or the highest slow particle, whichever is higher). The bed grows under a
continuous stream, each particle landing at about sqrt(speed² + 2 g a), as in a rain fill, but
with no waiting: about three times less simulated time for the seed's bed (docs/drawdown.md,
"Filling"). It looks every ``check_every`` (10 ms) whether the layer before has fallen far
enough, so a layer takes a whole number of looks; with ``timed=True`` (the draw-down's
``stream`` fill) it runs exactly the time the layer before needs to fall the rest of the way
(from ``speed``, under gravity), so the stream's flux is one layer per spacing at ``speed``.

``deposit_fill`` runs no dynamics to fill: sequential deposition with rolling
(:func:`demcal._core.deposit`; each particle dropped at a random point of the cross-section and
rolled into a pocket of those placed before, Visscher & Bolsterli 1972) builds the whole bed at
rest, about 0.57 solid, and a settle lets it take its weight. It does not use the lattice.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from demcal._core import Simulation, deposit
from demcal.errors import parameter_error as _error

__all__ = ["rain_fill", "pour_fill", "deposit_fill", "settle"]


def rain_fill(sim: Simulation, diameters: np.ndarray, material: int, lo: tuple[float, float, float], hi: tuple[float, float, float],
              seed: int, layers_per_batch: int = 2, on_batch: Callable[[], None] | None = None,
              keep: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """Inserts spheres of `diameters` into the box lo–hi in batches and returns their ids.

    The batches are inserted above the current bed; the box's top `hi[2]` may be exceeded only
    by the last batch's drop height. `keep(x, y)` restricts the lattice sites (e.g. to a
    circle). Raises ParameterError if the cross-section holds no lattice site. `on_batch` is
    called after each batch has been given time to fall.
    """
    rng = np.random.default_rng(seed)
    dmax = float(np.max(diameters))
    a, layer = _lattice(dmax, lo, hi, keep)
    per_batch = layers_per_batch * len(layer)
    fall = math.sqrt(2.0 * (layers_per_batch + 1) * a / 9.81)
    ids = []
    first = sim.n_particles
    done = 0
    while done < len(diameters):
        d = diameters[done:done + per_batch]
        for _ in range(40):
            if sim.n_particles == first:
                bed_top, clear = lo[2], True
                break
            v = np.linalg.norm(sim.velocities[first:], axis=1)
            z = sim.positions[first:, 2] + 0.5 * dmax
            resting = v < 0.05
            bed_top = float(z[resting].max()) if resting.any() else lo[2]
            # Wait until nothing is left in the insertion zone (a batch still falling).
            clear = not np.any(z[~resting] > bed_top + 0.5 * a - 0.5 * dmax)
            if clear:
                break
            sim.run(0.05)
        z0 = max(bed_top, lo[2]) + 0.5 * a
        pts = np.concatenate([np.column_stack([layer, np.full(len(layer), z0 + (k + 0.5) * a)]) for k in range(layers_per_batch)])[: len(d)]
        pts[:, :2] += rng.uniform(-0.02, 0.02, (len(pts), 2)) * dmax
        ids.append(sim.add_particles(pts, 0.5 * d, material=material, velocities=np.tile([0.0, 0.0, -0.1], (len(pts), 1))))
        done += len(d)
        sim.run(fall)
        if on_batch is not None:
            on_batch()
    return np.concatenate(ids) if ids else np.zeros(0, np.int64)


def _lattice(dmax: float, lo: tuple[float, float, float], hi: tuple[float, float, float],
             keep: Callable[[np.ndarray, np.ndarray], np.ndarray] | None) -> tuple[float, np.ndarray]:
    """The lattice spacing and one layer's sites (x, y) over the region's cross-section."""
    a = 1.05 * dmax
    nx = int(math.floor((hi[0] - lo[0] - dmax) / a)) + 1
    ny = int(math.floor((hi[1] - lo[1] - dmax) / a)) + 1
    if nx < 1 or ny < 1 or hi[0] - lo[0] < dmax or hi[1] - lo[1] < dmax:
        raise _error("region", f"{lo}–{hi}", f"too narrow for particles of {dmax * 1e3:.1f} mm")
    xs = lo[0] + 0.5 * (hi[0] - lo[0] - (nx - 1) * a) + a * np.arange(nx)
    ys = lo[1] + 0.5 * (hi[1] - lo[1] - (ny - 1) * a) + a * np.arange(ny)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    layer = np.column_stack([gx.ravel(), gy.ravel()])
    if keep is not None:
        layer = layer[keep(layer[:, 0], layer[:, 1])]
        if len(layer) == 0:
            raise _error("region", f"{lo}–{hi}", "no lattice site is inside the region")
    return a, layer


def pour_fill(sim: Simulation, diameters: np.ndarray, material: int, lo: tuple[float, float, float], hi: tuple[float, float, float],
              seed: int, speed: float = 0.5, packing: float = 0.58, on_layer: Callable[[], None] | None = None,
              keep: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None, check_every: float = 0.01,
              timed: bool = False) -> np.ndarray:
    """Pours spheres of `diameters` into the box lo–hi one lattice layer at a time and returns
    their ids (see the module documentation). `packing` is the solid fraction assumed for the
    bed's surface estimate; a looser bed only raises the insertion height to its highest slow
    particle. The last layer is inserted moving: settle the bed afterwards (:func:`settle`).
    `on_layer` is called after each inserted layer. `timed` waits for the layer before by its
    fall time instead of by looks every `check_every`."""
    if not (math.isfinite(speed) and speed >= 0):
        raise _error("fill_speed", speed, "must be finite and >= 0 (m/s)")
    rng = np.random.default_rng(seed)
    dmax = float(np.max(diameters))
    a, layer = _lattice(dmax, lo, hi, keep)
    area = len(layer) * a * a if keep is not None else (hi[0] - lo[0]) * (hi[1] - lo[1])
    first = sim.n_particles
    ids = []
    poured = 0.0
    done = 0
    slow = 0.2 * speed + 0.02
    while done < len(diameters):
        d = diameters[done:done + len(layer)]
        z_ins = lo[2] + 0.5 * a + poured / (packing * area)
        if sim.n_particles > first:
            z = sim.positions[first:, 2]
            v = np.linalg.norm(sim.velocities[first:], axis=1)
            still = v < slow
            if still.any():
                z_ins = max(z_ins, float(z[still].max()) + a)
            gap = float(z.max()) - (z_ins - a)
            if gap > 0:  # the layer before has not fallen a spacing yet
                if timed:
                    # The time to fall the gap from `speed` under gravity (a particle slowed by
                    # the bed is looked at again after it).
                    g = 9.81
                    sim.run(max((math.sqrt(speed * speed + 2.0 * g * gap) - speed) / g, sim.dt))
                else:
                    sim.run(check_every)
                continue
        pts = np.column_stack([layer, np.full(len(layer), z_ins)])[: len(d)]
        pts[:, :2] += rng.uniform(-0.02, 0.02, (len(pts), 2)) * dmax
        ids.append(sim.add_particles(pts, 0.5 * d, material=material, velocities=np.tile([0.0, 0.0, -speed], (len(pts), 1))))
        poured += float(np.sum(np.pi / 6.0 * d**3))
        done += len(d)
        if on_layer is not None:
            on_layer()
    return np.concatenate(ids) if ids else np.zeros(0, np.int64)


def deposit_fill(sim: Simulation, diameters: np.ndarray, material: int, lo: tuple[float, float, float], hi: tuple[float, float, float],
                 seed: int, candidates: int = 1, chunks: int = 1, pause: float = 0.1,
                 on_chunk: Callable[[], None] | None = None) -> np.ndarray:
    """Places spheres of `diameters` (in their order) in the box lo–hi by sequential deposition
    with rolling, at rest, and returns their ids. Each sphere is dropped at `candidates` random
    points of the cross-section (drawn with `seed`) and kept where it rests lowest (1: the
    classic algorithm; more flattens the surface). With `chunks` > 1 the bed is built in that
    many parts, each deposited onto the particles as they are and given `pause` (s) to take its
    weight before the next, so no part of the bed is loaded by all of it at once. The bed may rise
    above `hi[2]` (the box's walls must reach above it); settle it afterwards (:func:`settle`)."""
    if not (isinstance(candidates, int) and candidates >= 1):
        raise _error("candidates", candidates, "must be an integer >= 1")
    if not (isinstance(chunks, int) and chunks >= 1):
        raise _error("chunks", chunks, "must be an integer >= 1")
    if not (math.isfinite(pause) and pause >= 0):
        raise _error("pause", pause, "must be finite and >= 0 (s)")
    rng = np.random.default_rng(seed)
    r = 0.5 * np.asarray(diameters, dtype=float)
    if np.any(hi[0] - lo[0] < 2 * r) or np.any(hi[1] - lo[1] < 2 * r):
        raise _error("region", f"{lo}–{hi}", f"too narrow for particles of {float(np.max(diameters)) * 1e3:.1f} mm")
    u = rng.uniform(size=(len(r), candidates, 2))
    cand = np.empty_like(u)
    for a in range(2):
        cand[..., a] = lo[a] + r[:, None] + u[..., a] * (hi[a] - lo[a] - 2 * r[:, None])
    ids = []
    bounds = np.linspace(0, len(r), chunks + 1).round().astype(int)
    for c, (b0, b1) in enumerate(zip(bounds[:-1], bounds[1:])):
        if b1 == b0:
            continue
        resting = (sim.positions, sim.radii) if sim.n_particles else (None, None)
        pos = deposit(r[b0:b1], cand[b0:b1], lo, hi[:2], *resting)
        ids.append(sim.add_particles(pos, r[b0:b1], material=material))
        if c < chunks - 1 and pause > 0:
            sim.run(pause)
        if on_chunk is not None:
            on_chunk()
    return np.concatenate(ids) if ids else np.zeros(0, np.int64)


def settle(sim: Simulation, max_time: float, tolerance: float = 1e-5, check_every: float = 0.05,
           on_check: Callable[[], None] | None = None) -> bool:
    """Runs until the translational kinetic energy per unit mass falls below `tolerance` (J/kg;
    1e-5 means a typical speed of about 4.5 mm/s) at two checks in a row, or `max_time` passes.
    Returns whether the bed settled. Rotation is left out: a sphere spinning about its contact
    normal (on the floor, say) is resisted by none of the rolling models and spins on for ever
    without moving anything."""
    mass = float(sim.masses.sum()) if sim.n_particles else 1.0
    calm = 0
    t_end = sim.time + max_time
    while sim.time < t_end - 0.5 * sim.dt:
        sim.run(min(check_every, t_end - sim.time))
        if on_check is not None:
            on_check()
        calm = calm + 1 if sim.kinetic_energy()[0] / mass < tolerance else 0
        if calm >= 2:
            return True
    return False
