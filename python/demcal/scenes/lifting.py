"""The lifting-cylinder heap test: a tube of particles standing on a plate is lifted slowly and
the particles slump into a conical heap, whose angle is measured all around.

The tube is a triangle mesh (open at both ends) that rises at ``lift_speed`` once the fill has
settled. The heap angle is fitted per angular sector (z + R against the distance from the axis,
15–85 % of the heap height), and reported as the mean and spread over the sectors.

μ_r is read as the draw-down reads it (``convention``, default ``seed``: a length, m; see
:mod:`demcal.scenes.conventions`), so the two scenes of one material take the same numbers.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

import demcal
from demcal import measure
from demcal._core import Simulation
from demcal.errors import parameter_error as _error
from demcal.scenes.conventions import mu_r_unit_of, rolling_model
from demcal.psd import PSD, SEED_PELLETS
from demcal.scenes.fill import rain_fill, settle

__all__ = ["LiftingCylinder", "HeapTestResult"]


@dataclass
class HeapTestResult:
    """The heap angle all around, and what the run cost."""

    angle_deg: float
    angle_spread_deg: float
    sector_angles_deg: list[float]
    sector_r2: list[float]
    height_m: float
    n_particles: int
    simulated_time_s: float
    wall_time_s: float
    particle_steps_per_s: float
    max_overlap_ratio: float
    params: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def criteria(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in ("angle_deg", "angle_spread_deg", "sector_angles_deg", "sector_r2", "height_m", "n_particles",
                                              "simulated_time_s", "wall_time_s", "particle_steps_per_s", "max_overlap_ratio", "params", "warnings")}

    def table(self) -> str:
        return (f"heap angle {self.angle_deg:.2f} ± {self.angle_spread_deg:.2f} deg over {len(self.sector_angles_deg)} sectors, "
                f"height {1e3 * self.height_m:.1f} mm\n{self.n_particles} particles, {self.simulated_time_s:.2f} s simulated in "
                f"{self.wall_time_s:.1f} s ({self.particle_steps_per_s / 1e6:.2f} M particle-steps/s), largest overlap "
                f"{100 * self.max_overlap_ratio:.1f} % of a radius")


def tube(radius: float, height: float, n: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """An open tube about the z axis from z = 0 to `height` as 2n triangles."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.column_stack([radius * np.cos(a), radius * np.sin(a), np.zeros(n)])
    v = np.concatenate([ring, ring + [0, 0, height]])
    t = [[k, (k + 1) % n, n + (k + 1) % n] for k in range(n)] + [[k, n + (k + 1) % n, n + k] for k in range(n)]
    return v, np.array(t)



@dataclass(frozen=True)
class LiftingCylinderParams:
    """A lifting-cylinder scene's checked inputs: what its run reads. Frozen."""

    mu_r: float
    mu_s: float
    rolling: str
    mu_r_unit: str
    eta_r: float
    j_n: float
    n_particles: int
    density: float
    youngs_modulus: float
    poisson_ratio: float
    restitution: float
    dt: float
    cylinder_radius: float
    cylinder_height: float
    lift_speed: float
    sectors: int
    t_max: float
    settle_time: float
    seed: int

class LiftingCylinder:
    """The lifting-cylinder scene; geometry, material and model are keywords."""

    #: The settings of ``demcal lifting-cylinder --quick`` (and of ``quick: true`` in a calibration):
    #: the smallest heap that forms in the default cylinder (1 500 pellets, seeds 0-3: 18.5-19.6°
    #: with R² >= 0.8 on 6-8 of 8 sectors; 800 gave 11.9° and no sector fit, 1 200 16-18° with 4-6).
    QUICK = dict(n_particles=1500)
    #: What :meth:`HeapTestResult.criteria` reports that a calibration can target or record.
    CRITERIA = ("angle_deg", "angle_spread_deg", "height_m", "max_overlap_ratio", "simulated_time_s")

    def __init__(self, *, mu_r: float = 0.0007, mu_s: float = 0.75, rolling: str = "C-modified", convention: str = "seed",
                 mu_r_unit: str | None = None, eta_r: float = 0.3, j_n: float = 0.4, psd: PSD = SEED_PELLETS,
                 n_particles: int = 2000, density: float = 7860.0, youngs_modulus: float = 0.24e6, poisson_ratio: float = 0.25,
                 restitution: float = 0.75, dt: float = 1.7e-4, cylinder_radius: float = 0.1, cylinder_height: float = 0.4,
                 lift_speed: float = 0.05, sectors: int = 8, t_max: float = 20.0, settle_time: float = 2.0, seed: int = 0,
                 threads: int | None = None, quick: bool = False) -> None:
        if quick and n_particles == 2000:
            n_particles = self.QUICK["n_particles"]
        for name, v in (("cylinder_radius", cylinder_radius), ("cylinder_height", cylinder_height), ("lift_speed", lift_speed),
                        ("dt", dt), ("t_max", t_max), ("density", density), ("youngs_modulus", youngs_modulus)):
            if not (math.isfinite(v) and v > 0):
                raise _error(name, v, "must be finite and > 0")
        if sectors < 3:
            raise _error("sectors", sectors, "must be >= 3")
        capacity = 0.58 * math.pi * cylinder_radius**2 * cylinder_height / psd.mean_volume()
        if not 1 <= n_particles <= capacity:
            raise _error("n_particles", n_particles, f"must lie in 1..{int(capacity)} (what the cylinder holds at a packing of 0.58)")
        self.params = LiftingCylinderParams(
            mu_r=float(mu_r), mu_s=float(mu_s), rolling=rolling, mu_r_unit=mu_r_unit_of(convention, mu_r_unit), eta_r=float(eta_r), j_n=float(j_n),
            n_particles=int(n_particles), density=float(density),
            youngs_modulus=float(youngs_modulus), poisson_ratio=float(poisson_ratio), restitution=float(restitution), dt=float(dt),
            cylinder_radius=float(cylinder_radius), cylinder_height=float(cylinder_height), lift_speed=float(lift_speed), sectors=int(sectors),
            t_max=float(t_max), settle_time=float(settle_time), seed=int(seed))
        self.psd = psd
        self.threads = threads
        self.sim: Simulation | None = None

    def heap_angles(self) -> tuple[list[float], list[float], list[str]]:
        """The heap's angle in each sector (degrees), the fits' R², and notes on poor fits, for
        the current state of the scene's simulation (after `run`)."""
        if self.sim is None:
            raise RuntimeError("heap_angles() needs a run() first")
        sim, k = self.sim, self.params
        pos, rad = sim.positions, sim.radii
        dmax = 2.0 * float(rad.max())
        ang = np.arctan2(pos[:, 1], pos[:, 0])
        r = np.hypot(pos[:, 0], pos[:, 1])
        dmed = self.psd.quantile(0.5, by="number")
        angles, r2s, notes = [], [], []
        for s in range(k.sectors):
            lo = -np.pi + 2 * np.pi * s / k.sectors
            sel = (ang >= lo) & (ang < lo + 2 * np.pi / k.sectors)
            prof = measure.surface_profile(np.column_stack([r, np.zeros_like(r), pos[:, 2]]), rad, dmed, (0.0, float(r.max()) + dmax), sel)
            # A heap seen along r: a single falling flank from the axis outwards.
            mirrored = measure.Profile(np.concatenate([-prof.x[::-1], prof.x]), np.concatenate([prof.z[::-1], prof.z]))
            _, right = measure.flank_angles(mirrored, kind="heap", base=0.0)
            angles.append(right.angle_deg)
            r2s.append(right.r2)
            if not right.ok:
                notes.append(f"sector {s}: poor fit ({right.n_points} points, R² = {right.r2:.2f})")
        return angles, r2s, notes

    def run(self, progress: bool = True, vtk: Any = None, vtk_every: float = 0.5) -> HeapTestResult:
        """Fills, lifts and measures. `vtk` (a :class:`demcal.vtk.VtkWriter`) gets a frame when
        the fill has settled, every `vtk_every` simulated seconds of the lift and the settling
        after it, and at the end."""
        k = self.params
        last = [-math.inf]

        def frame(force: bool = False) -> None:
            if vtk is not None and (force or sim.time - last[0] >= vtk_every - 1e-9):
                vtk.write(sim)
                last[0] = sim.time

        sim = Simulation(k.dt, threads=self.threads)
        self.sim = sim
        pel = sim.add_material(density=k.density, youngs_modulus=k.youngs_modulus, poisson_ratio=k.poisson_ratio)
        steel = sim.add_material(density=7850.0, youngs_modulus=math.inf, poisson_ratio=0.3)
        model = rolling_model(k.rolling, k.mu_r, k.mu_r_unit, k.eta_r, k.j_n)
        for b in (pel, steel):
            sim.set_interaction(pel, b, restitution=k.restitution, sliding_friction=k.mu_s, rolling=model)
        floor = sim.add_plane((0, 0, 0), (0, 0, 1), material=steel)
        rc, hc = k.cylinder_radius, k.cylinder_height
        v, t = tube(rc, 2 * hc)
        cyl = sim.add_mesh(v, t, material=steel)
        if vtk is not None:
            vtk.wall_names = {floor: "floor", cyl: "cylinder"}
        d = self.psd.sample(k.n_particles, seed=k.seed)
        dmax = float(d.max())
        t0 = time.perf_counter()
        rain_fill(sim, d, pel, (-rc, -rc, 0.0), (rc, rc, hc), seed=k.seed, keep=lambda x, y: np.hypot(x, y) < rc - 0.55 * dmax)
        settle(sim, k.settle_time)
        top = float((sim.positions[:, 2] + sim.radii).max())
        lift_time = (top + dmax) / k.lift_speed
        if sim.time + lift_time > k.t_max:
            need = sim.time + lift_time + k.settle_time
            raise _error("t_max", k.t_max, f"must leave time to lift the cylinder: the fill and settling took {sim.time:.2f} s simulated "
                         f"and the lift takes {lift_time:.2f} s (give about {math.ceil(need)} or more)")
        frame(force=True)
        sim.set_wall_motion(cyl, demcal.motion.Translate((0, 0, k.lift_speed), start=sim.time, stop=sim.time + lift_time))
        lift_end = sim.time + min(lift_time, k.t_max - sim.time)
        while sim.time < lift_end - 0.5 * k.dt:
            sim.run(min(vtk_every if vtk is not None else lift_end - sim.time, lift_end - sim.time))
            frame()
        settled = settle(sim, max(0.0, k.t_max - sim.time), on_check=frame)
        frame(force=True)
        wall = time.perf_counter() - t0
        notes = [] if settled else ["the heap had not come to rest by t_max"]
        angles, r2s, fit_notes = self.heap_angles()
        notes += fit_notes
        pos, rad = sim.positions, sim.radii
        c = sim.contacts()
        ov = float((c["overlap"] / sim.radii[np.searchsorted(sim.ids, c["i"])]).max()) if len(c["overlap"]) else 0.0
        if ov > 0.05:
            notes.append(f"largest overlap {100 * ov:.1f} % of a radius: the particles are too soft for this load")
        for n in notes:
            warnings.warn(n, RuntimeWarning, stacklevel=2)
        a = np.array(angles)
        return HeapTestResult(float(np.nanmean(a)), float(np.nanstd(a)), angles, r2s, float((pos[:, 2] + rad).max()), sim.n_particles,
                              sim.time, wall, sim.n_particles * sim.steps / wall if wall > 0 else math.nan, ov, asdict(k), notes)
