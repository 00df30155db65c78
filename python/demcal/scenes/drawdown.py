"""The draw-down test (SPEC §8), after Roessler et al. (2019), as in the seed paper.

Two boxes, x = width, y = depth, z = up, described by a :class:`demcal.scenes.Rig` (the presets
``seed``, today's SPEC §8 assumptions and the default, and ``magdeburg``, the rig the seed
follows, with its variants; see ``rig.py``). The upper box is rain-filled and settles on the
outlet plates, whose slot is closed by a flap; the flap opens at ``t_open`` (sliding, a two-leaf
trapdoor, or instantly) and material drains into the lower box, forming a heap there (angle
β_DD) and a crater in the upper box (shear angle φ_DD). The run ends when the flow has stopped
and everything is still, or at ``t_max``.

Particle–wall friction equals particle–particle friction unless ``mu_s_wall`` / ``mu_r_wall``
are given; walls are rigid steel. ``scale`` multiplies the rig's widths and heights (not the
depths, the outlet or the particles) and its fill count by scale², for quick runs.
``mu_r_unit="m"`` reads μ_r as a length (the cap μ_r F_N; see ``demcal.rolling``);
``convention`` names a set of such readings (:data:`CONVENTIONS`). The scene
reads contact overlaps only, so its simulation keeps no per-contact pair forces
(``keep_pair_forces=True`` keeps them for ``scene.sim.contacts()``; the results are the same bits
either way).

How each criterion is computed (and how the seed and the Magdeburg papers describe theirs) is in
``docs/drawdown.md``.
"""

from __future__ import annotations

import json
import math
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

import demcal
from demcal import measure
from demcal._core import Simulation
from demcal.errors import parameter_error as _error
from demcal.psd import PSD, SEED_PELLETS
from demcal.scenes.bed_cache import BedCache
from demcal.scenes.conventions import CONVENTIONS, mu_r_unit_of, rolling_model
from demcal.scenes.fill import deposit_fill, pour_fill, rain_fill, settle
from demcal.scenes.rig import Rig

__all__ = ["DrawDown", "DrawDownResult", "LAB_SCATTER", "CONVENTIONS", "FILLS", "geometry_bound", "mass_after"]

#: How the upper box is filled (``demcal.scenes.fill``): ``rain``, two lattice layers at a time,
#: each batch left to come to rest; ``pour``, a continuous stream of layers at ``fill_speed``,
#: each layer inserted after a look every 10 ms; ``stream``, the pour with each layer timed by
#: the fall of the one before (at 1.5 m/s by default); ``deposit``, the whole bed placed at rest
#: by sequential deposition, then settled (docs/drawdown.md, "Filling").
FILLS = ("rain", "pour", "stream", "deposit")
#: How far beyond the rig's footprint (or below its floor) a pellet is taken out of a run, m, and
#: how often the escape sinks look, steps (`DrawDown._escape_sinks`).
ESCAPE_MARGIN = 0.1
ESCAPE_EVERY = 100
#: The normal contact laws (``normal=``): Hertz at the material's E, or Hooke's linear spring
#: whose stiffness gives Hertz's peak overlap at ``characteristic_velocity`` (LIGGGHTS' rule for
#: ``model hooke``; ``Simulation.set_interaction(normal="hooke", characteristic_velocity=...)``).
NORMALS = ("hertz", "hooke")
#: The impact speed Hooke's stiffness is matched at (m/s): a pellet falling the seed rig's 0.18 m
#: from the outlet to the lower box's floor lands at √(2 g 0.18) = 1.9 m/s.
CHARACTERISTIC_VELOCITY = 2.0
#: The fill speed of each fill that pours (m/s; ``fill_speed`` overrides it; unused by ``deposit``).
FILL_SPEEDS = {"rain": 0.5, "pour": 0.5, "stream": 1.5, "deposit": 0.0}
#: The ``deposit`` fill builds the bed in this many parts, each deposited onto the bed as it is and
#: given ``DEPOSIT_PAUSE`` (s) to take its weight: a bed deposited whole and then let go sinks onto
#: itself at once and packs denser than the rain (docs/drawdown.md, "Filling").
DEPOSIT_CHUNKS = 16
DEPOSIT_PAUSE = 0.05
#: Steps of travel each particle's share of the neighbour skin covers (``Simulation.skin_steps``):
#: the falling stream otherwise rebuilds the list every few steps (docs/drawdown.md, "Speed").
SKIN_STEPS: int | None = 20

#: Named readings of the seed's parameters (docs/drawdown.md, "The seed's Table 3, explained"):
#: ``seed`` (the default), μ_r as a length (the cap μ_r F_N, so the seed's 0.0007 is 0.7 mm), the
#: reading whose runs come closest to the seed's Table 3; ``per-radius``, μ_r dimensionless (the
#: cap μ_r R F_N, demcal's reading before the study).

SEED_PARTICLES = 32370

#: The seed's lab scatter (one standard deviation of its repeated draw-down tests) for each
#: criterion: ("abs", value) in the criterion's unit, or ("rel", fraction of the value). The
#: masses are relative (0.4/57.1 of m_DD, 0.5/3.5 of mdot_DD) so they carry over to scaled scenes.
LAB_SCATTER = {"beta_dd_deg": ("abs", 1.0), "phi_dd_deg": ("abs", 1.1), "m_dd_kg": ("rel", 0.4 / 57.1), "mdot_dd_kg_s": ("rel", 0.5 / 3.5)}


@dataclass
class FlankFit:
    """One flank's fit, for reports and pictures."""

    angle_deg: float
    r2: float
    n_points: int
    slope: float
    intercept: float
    x_range: tuple[float, float]


@dataclass
class DrawDownResult:
    """The four criteria and everything needed to judge them."""

    beta_dd_deg: float
    beta_dd_left_deg: float
    beta_dd_right_deg: float
    phi_dd_deg: float
    phi_dd_left_deg: float
    phi_dd_right_deg: float
    m_dd_kg: float
    mdot_dd_kg_s: float
    n_particles: int
    simulated_time_s: float
    wall_time_s: float
    particle_steps_per_s: float
    max_overlap_ratio: float
    mass_upper_kg: float
    mass_lost_kg: float
    mass_inserted_kg: float
    settled: bool
    t_open_s: float
    fill_time_s: float = float("nan")
    """Simulated time of the fill and settle (before any re-settle with the trial's friction)."""
    bed_from_cache: bool = False
    discharge_particle_steps_per_s: float = float("nan")
    """The engine's speed from the opening to the end (the test itself, without the fill)."""
    beta_geometry_bound: bool = False
    """Whether a flank of the lower heap runs from a side wall to the outlet plates (its angle is
    set by the box, not by the material)."""
    beta_bound_left: bool = False
    beta_bound_right: bool = False
    mdot_2s_kg_s: float = float("nan")
    """Mass discharged in the first 2 s after opening, over 2 s (the seed's "2 seconds of entire
    falling time" read as a mean rate)."""
    falling_mass_kg: float = float("nan")
    """Mean mass of the falling stream (below the plates, moving down faster than 0.25 m/s) over
    the first 2 s: another reading of the seed's "mass flow rate ... for the falling particles"."""
    flanks: dict[str, FlankFit] = field(default_factory=dict)
    mass_flow: list[tuple[float, float]] = field(default_factory=list)
    params: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def criteria(self) -> dict[str, Any]:
        """The ``criteria.json`` content."""
        keys = ["beta_dd_deg", "beta_dd_left_deg", "beta_dd_right_deg", "phi_dd_deg", "phi_dd_left_deg", "phi_dd_right_deg",
                "m_dd_kg", "mdot_dd_kg_s", "n_particles", "simulated_time_s", "wall_time_s", "particle_steps_per_s",
                "max_overlap_ratio", "mass_upper_kg", "mass_lost_kg", "mass_inserted_kg", "settled", "t_open_s",
                "fill_time_s", "bed_from_cache", "discharge_particle_steps_per_s", "beta_geometry_bound", "beta_bound_left", "beta_bound_right", "mdot_2s_kg_s", "falling_mass_kg"]
        out: dict[str, Any] = {k: getattr(self, k) for k in keys}
        out["fit_r2"] = {k: f.r2 for k, f in self.flanks.items()}
        out["params"] = self.params
        out["warnings"] = self.warnings
        return out

    def table(self) -> str:
        """A plain-text table of the criteria."""
        rows = [
            ("beta_DD (deg)", self.beta_dd_left_deg, self.beta_dd_right_deg, self.beta_dd_deg),
            ("phi_DD (deg)", self.phi_dd_left_deg, self.phi_dd_right_deg, self.phi_dd_deg),
        ]
        lines = [f"{'criterion':<16} {'left':>8} {'right':>8} {'mean':>8}"]
        lines += [f"{n:<16} {a:>8.2f} {b:>8.2f} {c:>8.2f}" for n, a, b, c in rows]
        lines.append(f"{'m_DD (kg)':<16} {'':>8} {'':>8} {self.m_dd_kg:>8.2f}")
        lines.append(f"{'mdot_DD (kg/s)':<16} {'':>8} {'':>8} {self.mdot_dd_kg_s:>8.3f}")
        lines.append(f"{'  first 2 s':<16} {'':>8} {'':>8} {self.mdot_2s_kg_s:>8.3f}   (kg/s; falling stream {self.falling_mass_kg:.2f} kg)")
        if self.beta_geometry_bound:
            lines.append("beta_DD is geometry-bound: a flank runs from the lower box's wall to the outlet")
        lines.append(f"{self.n_particles} particles, {self.simulated_time_s:.2f} s simulated in {self.wall_time_s:.1f} s "
                     f"({self.particle_steps_per_s / 1e6:.2f} M particle-steps/s), largest overlap {100 * self.max_overlap_ratio:.1f} % of a radius")
        fill = "from the bed cache" if self.bed_from_cache else "filled"
        lines.append(f"bed {fill} in {self.fill_time_s:.2f} s simulated; discharge at {self.discharge_particle_steps_per_s / 1e6:.2f} M particle-steps/s")
        return "\n".join(lines)



@dataclass(frozen=True)
class DrawDownParams:
    """A draw-down's inputs once checked and resolved (the defaults filled in, the rig scaled):
    what every phase of the scene reads. Frozen: a scene's parameters do not change under it."""

    mu_r: float
    mu_s: float
    rolling: str
    convention: str
    mu_r_unit: str
    mu_s_wall: float
    mu_r_wall: float
    eta_r: float
    j_n: float
    density: float
    youngs_modulus: float
    poisson_ratio: float
    restitution: float
    dt: float
    scale: float
    rig: dict[str, Any]
    t_open: float | None
    t_max: float
    settle_time: float
    seed: int
    n_particles: int
    fill: str
    fill_speed: float
    fill_mu_s: float
    fill_mu_r: float
    resettle_time: float
    skin: float
    skin_steps: int | None
    still_time: float
    still_energy: float
    normal: str
    characteristic_velocity: float


class DrawDown:
    """The draw-down scene on a rig; the material and the model are keywords."""

    #: The settings of ``demcal drawdown --quick`` (and of ``quick: true`` in a calibration).
    QUICK = dict(scale=0.4, t_max=15.0, settle_time=1.0)
    #: What :meth:`DrawDownResult.criteria` reports that a calibration can target or record.
    CRITERIA = ("beta_dd_deg", "beta_dd_left_deg", "beta_dd_right_deg", "phi_dd_deg", "phi_dd_left_deg", "phi_dd_right_deg",
                "m_dd_kg", "mdot_dd_kg_s", "mdot_2s_kg_s", "falling_mass_kg", "beta_geometry_bound", "max_overlap_ratio",
                "simulated_time_s", "n_particles", "fill_time_s", "bed_from_cache")

    def __init__(self, *, rig: Rig | str | Mapping[str, Any] | None = None, mu_r: float = 0.0007, mu_s: float = 0.75,
                 rolling: str = "C-modified", convention: str = "seed", mu_r_unit: str | None = None, mu_s_wall: float | None = None, mu_r_wall: float | None = None,
                 eta_r: float = 0.3, j_n: float = 0.4, psd: PSD = SEED_PELLETS, n_particles: int | None = None, density: float = 7860.0,
                 youngs_modulus: float = 0.24e6, poisson_ratio: float = 0.25, restitution: float = 0.75, normal: str = "hertz",
                 characteristic_velocity: float = CHARACTERISTIC_VELOCITY, dt: float = 1.7e-4,
                 scale: float = 1.0, t_open: float | None = None, t_max: float = 40.0, settle_time: float = 3.0, seed: int = 0,
                 fill: str = "rain", fill_speed: float | None = None, fill_mu_s: float | None = None, fill_mu_r: float | None = None,
                 resettle_time: float = 0.5, bed_cache: str | Path | None = None, skin: float = 0.5,
                 skin_steps: int | None = SKIN_STEPS, still_time: float = 1.0, still_energy: float = 1e-4, threads: int | None = None,
                 keep_pair_forces: bool = False, quick: bool = False) -> None:
        if quick:
            # The quick settings, unless given explicitly (a keyword left at its default takes them).
            scale = self.QUICK["scale"] if scale == 1.0 else scale
            t_max = self.QUICK["t_max"] if t_max == 40.0 else t_max
            settle_time = self.QUICK["settle_time"] if settle_time == 3.0 else settle_time
        for name, v in (("scale", scale), ("density", density), ("youngs_modulus", youngs_modulus), ("dt", dt), ("t_max", t_max), ("skin", skin),
                        ("still_time", still_time), ("still_energy", still_energy), ("characteristic_velocity", characteristic_velocity)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise _error(name, v, "must be finite and > 0")
        optional: tuple[tuple[str, float | None], ...] = (("mu_r", mu_r), ("mu_s", mu_s), ("fill_mu_s", fill_mu_s), ("fill_mu_r", fill_mu_r),
                                                          ("fill_speed", fill_speed), ("resettle_time", resettle_time),
                                                          ("mu_s_wall", mu_s_wall), ("mu_r_wall", mu_r_wall))
        for name, w in optional:
            if w is not None and not (isinstance(w, (int, float)) and math.isfinite(w) and w >= 0):
                raise _error(name, w, "must be finite and >= 0")
        if normal not in NORMALS:
            raise _error("normal", normal, f"valid: {', '.join(NORMALS)}")
        if fill not in FILLS:
            raise _error("fill", fill, f"valid: {', '.join(FILLS)}")
        fill_speed = FILL_SPEEDS[fill] if fill_speed is None else fill_speed
        if skin_steps is not None and not (isinstance(skin_steps, int) and not isinstance(skin_steps, bool) and 1 <= skin_steps <= 10_000):
            raise _error("skin_steps", skin_steps, "must be a number of steps in 1..10000, or None")
        mu_r_unit = mu_r_unit_of(convention, mu_r_unit)
        base = Rig.from_dict(rig)
        self.rig = base.scaled(scale).check()
        if t_open is not None and t_open >= t_max:
            raise _error("t_open", t_open, f"must come before t_max = {t_max}")
        mean_mass = psd.mean_volume() * density
        self.n_particles = self.rig.particle_count(psd.mean_volume(), mean_mass) if n_particles is None else int(n_particles)
        self.rig.check_fill(self.n_particles, psd.mean_volume(), where="n_particles" if n_particles is not None else "rig.fill")
        self.params = DrawDownParams(
            mu_r=float(mu_r), mu_s=float(mu_s), rolling=rolling, convention=convention, mu_r_unit=mu_r_unit,
            mu_s_wall=float(mu_s if mu_s_wall is None else mu_s_wall), mu_r_wall=float(mu_r if mu_r_wall is None else mu_r_wall),
            eta_r=float(eta_r), j_n=float(j_n), density=float(density), youngs_modulus=float(youngs_modulus), poisson_ratio=float(poisson_ratio),
            restitution=float(restitution), dt=float(dt), scale=float(scale), rig=self.rig.to_dict(), t_open=None if t_open is None else float(t_open),
            t_max=float(t_max), settle_time=float(settle_time), seed=int(seed), n_particles=self.n_particles, fill=fill, fill_speed=float(fill_speed),
            fill_mu_s=float(mu_s if fill_mu_s is None else fill_mu_s), fill_mu_r=float(mu_r if fill_mu_r is None else fill_mu_r),
            resettle_time=float(resettle_time), skin=float(skin), skin_steps=skin_steps, still_time=float(still_time),
            still_energy=float(still_energy), normal=normal, characteristic_velocity=float(characteristic_velocity))
        # Walls whose friction is not given follow the particles' (in the fill too).
        self._wall_follows = (mu_s_wall is None, mu_r_wall is None)
        self.bed_cache = BedCache(bed_cache) if bed_cache is not None else None
        self.psd = psd
        self.threads = threads
        # The scene reads contact overlaps only; True keeps pair forces for `scene.sim.contacts()`.
        self.keep_pair_forces = bool(keep_pair_forces)
        #: The rolling models of the test (particle-particle, particle-wall).
        self.rolling_model = self._model(rolling, mu_r)
        self.rolling_model_wall = self._model(rolling, self.params.mu_r_wall)
        self.sim: Simulation | None = None
        self.walls: dict[str, int] = {}
        self.material, self.steel = 0, 1

    def _model(self, key: str, mu_r: float) -> Any:
        return rolling_model(key, mu_r, self.params.mu_r_unit, self.params.eta_r, self.params.j_n)

    # ---- building -------------------------------------------------------------------------
    def friction(self, phase: str = "test") -> dict[str, float]:
        """The friction of a phase: ``fill`` (the bed's fill and settle) or ``test`` (the rest)."""
        k = self.params
        if phase == "test":
            return {"mu_s": k.mu_s, "mu_r": k.mu_r, "mu_s_wall": k.mu_s_wall, "mu_r_wall": k.mu_r_wall}
        return {"mu_s": k.fill_mu_s, "mu_r": k.fill_mu_r,
                "mu_s_wall": k.fill_mu_s if self._wall_follows[0] else k.mu_s_wall,
                "mu_r_wall": k.fill_mu_r if self._wall_follows[1] else k.mu_r_wall}

    def _set_friction(self, f: dict[str, float]) -> None:
        assert self.sim is not None
        k = self.params
        pel, steel = self.material, self.steel
        law: dict[str, Any] = {"normal": k.normal}
        if k.normal == "hooke":
            law["characteristic_velocity"] = k.characteristic_velocity
        self.sim.set_interaction(pel, pel, restitution=k.restitution, sliding_friction=f["mu_s"], rolling=self._model(k.rolling, f["mu_r"]), **law)
        self.sim.set_interaction(pel, steel, restitution=k.restitution, sliding_friction=f["mu_s_wall"], **law,
                                 rolling=self._model(k.rolling, f["mu_r_wall"]))

    def bed_inputs(self) -> dict[str, Any]:
        """Everything the filled, settled bed depends on (the bed cache's key data)."""
        k = self.params
        keys = ("rig", "n_particles", "seed", "density", "youngs_modulus", "poisson_ratio", "restitution", "dt", "rolling", "mu_r_unit",
                "eta_r", "j_n", "fill", "fill_speed", "settle_time", "t_open", "skin", "skin_steps")
        out: dict[str, Any] = {n: getattr(k, n) for n in keys}
        out["friction"] = self.friction("fill")
        if k.fill == "deposit":
            out["deposit"] = {"chunks": DEPOSIT_CHUNKS, "pause": DEPOSIT_PAUSE}
        if k.normal != "hertz":  # keyed only when used, so the Hertz beds keep their keys
            out["normal"] = {"law": k.normal, "characteristic_velocity": k.characteristic_velocity}
        out["psd"] = {"diameters": list(self.psd.diameters), "number_fractions": list(self.psd.number_fractions), "spread": self.psd.spread}
        return out

    def build(self, phase: str = "test") -> Simulation:
        """The simulation with the rig's walls, the flap closed (its motion set at opening), and
        the friction of `phase` (:meth:`friction`)."""
        k = self.params
        sim = Simulation(k.dt, threads=self.threads)
        sim.keep_pair_forces = self.keep_pair_forces
        # The falling stream moves 0.3-0.6 mm a step: the engine's default skin (0.2 of the
        # smallest radius) rebuilt the list every second step here; 0.5 runs the seed-sized
        # discharge 1.3x faster (docs/drawdown.md, "Speed").
        sim.skin = k.skin
        sim.skin_steps = k.skin_steps
        pel = sim.add_material(density=k.density, youngs_modulus=k.youngs_modulus, poisson_ratio=k.poisson_ratio)
        steel = sim.add_material(density=7850.0, youngs_modulus=math.inf, poisson_ratio=0.3)
        self.sim, self.material, self.steel = sim, pel, steel
        self._set_friction(self.friction(phase))
        self.walls = {}
        from_stl = {w.role: w for w in self.rig.stl}
        for name, (v, t) in self.rig.surfaces().items():
            if name in from_stl:
                w = from_stl[name]
                self.walls[name] = sim.add_stl(w.path, material=steel, scale=w.scale, offset=w.offset)
            else:
                self.walls[name] = sim.add_mesh(v, t, material=steel)
        return sim

    def _open(self, t_open: float) -> None:
        """Gives the flap its motion from `t_open` on, and puts the escape sinks in place."""
        assert self.sim is not None
        for name, motion in self.rig.flap_motions(t_open).items():
            self.sim.set_wall_motion(self.walls[name], motion)
        self._escape_sinks()

    def _escape_sinks(self) -> None:
        """Sinks that remove a pellet once it is `ESCAPE_MARGIN` beyond the rig's footprint or
        below the lower floor, counted in ``mass_lost_kg``. A pellet thrown out of the rig
        (the seed rig's slide flap can squeeze a soft pellet into the zero gap under the upper
        box's wall and shoot it out: docs/drawdown.md) would otherwise fall for ever, keep the
        bed from ever being still and stretch the engine's neighbour grid after it."""
        assert self.sim is not None
        rig = self.rig
        m = ESCAPE_MARGIN
        wx = max(rig.lower.width, rig.upper.width) / 2 + m
        wy = max(rig.lower.depth, rig.upper.depth) / 2 + m
        for point, normal in (((wx, 0.0, 0.0), (1.0, 0.0, 0.0)), ((-wx, 0.0, 0.0), (-1.0, 0.0, 0.0)),
                              ((0.0, wy, 0.0), (0.0, 1.0, 0.0)), ((0.0, -wy, 0.0), (0.0, -1.0, 0.0)),
                              ((0.0, 0.0, -m), (0.0, 0.0, -1.0))):
            self.sim.add_sink(beyond=(np.array(point), np.array(normal)), every=ESCAPE_EVERY)

    # ---- running ----------------------------------------------------------------------------
    def run(self, progress: bool = True, vtk: Any = None, vtk_every: float = 0.5,
            watch: Callable[[float, float, Callable[[], DrawDownResult]], None] | None = None) -> DrawDownResult:
        """Fills, settles, opens the flap, runs until still (or t_max) and measures.

        Still: the discharged mass has not changed by half a particle, and the kinetic energy
        per kilogram has stayed below `still_energy`, for `still_time` after the flap has
        opened. `watch(t, still_for, measure)`, if given, is called at every look after the
        opening (every 0.05 s) with the time since the opening, how long the bed has been still
        and a function that measures every criterion now (a :class:`DrawDownResult`)."""
        k = self.params
        rig = self.rig
        t_wall = time.perf_counter()
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=round(k.t_max, 2), unit="s", desc="draw-down (simulated s)", bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]")
        last_frame = [-math.inf]
        max_overlap = [0.0]

        def tick() -> None:
            sim = self.sim
            assert sim is not None
            if bar is not None:
                bar.n = min(sim.time, k.t_max)
                bar.refresh()
            c = sim.contacts()
            if len(c["overlap"]):
                r = sim.radii
                ids = sim.ids
                rmin = np.minimum(r[np.searchsorted(ids, c["i"])], np.where(c["j"] >= 0, r[np.searchsorted(ids, np.maximum(c["j"], 0))], np.inf))
                max_overlap[0] = max(max_overlap[0], float((c["overlap"] / rmin).max()))
            if vtk is not None and sim.time - last_frame[0] >= vtk_every - 1e-9:
                vtk.wall_names = {i: name for name, i in self.walls.items()}
                vtk.write(sim)
                last_frame[0] = sim.time

        sim, settled, from_cache = self._bed(tick)
        fill_time = sim.time
        steps0 = sim.steps if from_cache else 0  # a cached bed's steps were not run here
        if self.friction("fill") != self.friction("test"):
            # The bed was filled with other friction (a cached bed's): the trial's, then a short settle.
            self._set_friction(self.friction("test"))
            until = k.resettle_time if k.t_open is None else min(k.resettle_time, max(0.0, k.t_open - sim.time))
            if until > 0:
                settled = settle(sim, until, on_check=tick) and settled
        t_open = k.t_open if k.t_open is not None else sim.time
        if k.t_open is None:
            self._open(t_open)
        if t_open >= k.t_max:
            raise _error("t_max", k.t_max, f"filling and settling took {t_open:.2f} s: raise t_max")
        masses = sim.masses
        wall_open, steps_open = time.perf_counter(), sim.steps
        inserted = float(masses.sum())
        m_min = float(masses.min())
        z_out = rig.plate_bottom
        series: list[tuple[float, float]] = []
        falling: list[tuple[float, float]] = []
        still_since = None
        last_mass = -1.0
        while sim.time < k.t_max - 0.5 * k.dt:
            sim.run(min(0.05, k.t_max - sim.time))
            tick()
            if sim.time < t_open:
                continue
            pos = sim.positions
            if len(pos) != len(masses):  # an escape sink removed some
                masses = sim.masses
            below = pos[:, 2] < z_out
            lower = float(masses[below].sum())
            series.append((sim.time - t_open, lower))
            # The falling stream: below the plates and moving down faster than 0.25 m/s.
            falling.append((sim.time - t_open, float(masses[below & (sim.velocities[:, 2] < -0.25)].sum())))
            ke = sum(sim.kinetic_energy()) / inserted
            if abs(lower - last_mass) < 0.5 * m_min and ke < k.still_energy and sim.time - t_open > rig.opening_time:
                still_since = sim.time if still_since is None else still_since
            else:
                still_since = None
            last_mass = lower
            if watch is not None:
                def now() -> DrawDownResult:
                    return self._measure(sim, list(series), list(falling), inserted, time.perf_counter() - t_wall, sim.steps - steps0,
                                         max_overlap[0], settled, t_open)
                watch(sim.time - t_open, 0.0 if still_since is None else sim.time - still_since, now)
            if still_since is not None and sim.time - still_since >= k.still_time:
                break
        discharge = sim.n_particles * (sim.steps - steps_open) / max(time.perf_counter() - wall_open, 1e-9)
        if bar is not None:
            bar.close()
        if vtk is not None:
            vtk.write(sim)
        wall = time.perf_counter() - t_wall
        steps = sim.steps - steps0
        res = self._measure(sim, series, falling, inserted, wall, steps, max_overlap[0], settled, t_open)
        res.fill_time_s, res.bed_from_cache = fill_time, from_cache
        if sim.steps > steps_open and k.t_open is None:
            res.discharge_particle_steps_per_s = discharge
        return res

    def _bed(self, tick: Any) -> tuple[Simulation, bool, bool]:
        """The filled, settled bed (from the cache if there is one and it holds this bed): the
        simulation, whether it settled, and whether it came from the cache."""
        if self.bed_cache is None:
            sim, settled = self._fill(tick)
            return sim, settled, False
        inputs = self.bed_inputs()
        with self.bed_cache.lock(BedCache.key(inputs)):
            got = self.bed_cache.load(inputs, threads=self.threads)
            if got is not None:
                sim, record = got
                sim.keep_pair_forces = self.keep_pair_forces
                self.sim, self.material, self.steel = sim, int(record["materials"][0]), int(record["materials"][1])
                self.walls = {n: int(i) for n, i in record["walls"].items()}
                return sim, bool(record["settled"]), True
            sim, settled = self._fill(tick)
            self.bed_cache.save(inputs, sim, {"settled": settled, "walls": self.walls, "materials": [self.material, self.steel],
                                              "fill_time_s": sim.time, "n_particles": sim.n_particles})
            return sim, settled, False

    def _fill(self, tick: Any) -> tuple[Simulation, bool]:
        """Builds the rig with the fill's friction, fills the upper box and lets it settle."""
        k = self.params
        rig = self.rig
        sim = self.build("fill")
        diameters = self.psd.sample(self.n_particles, seed=k.seed)
        wu, du, zf = rig.upper.width / 2, rig.upper.depth / 2, rig.plate_top
        if k.t_open is not None:
            self._open(k.t_open)
        lo, hi = (-wu, -du, zf), (wu, du, zf + rig.upper.height)
        if k.fill == "deposit":
            deposit_fill(sim, diameters, self.material, lo, hi, seed=k.seed, chunks=DEPOSIT_CHUNKS, pause=DEPOSIT_PAUSE, on_chunk=tick)
        elif k.fill in ("pour", "stream"):
            pour_fill(sim, diameters, self.material, lo, hi, seed=k.seed, speed=k.fill_speed, on_layer=tick, timed=k.fill == "stream")
        else:
            rain_fill(sim, diameters, self.material, lo, hi, seed=k.seed, on_batch=tick)
        return sim, settle(sim, k.settle_time, on_check=tick)

    def _measure(self, sim: Simulation, series: list[tuple[float, float]], falling: list[tuple[float, float]], inserted: float,
                 wall: float, steps: int, max_overlap: float, settled: bool, t_open: float) -> DrawDownResult:
        k = self.params
        rig = self.rig
        pos, rad, m = sim.positions, sim.radii, sim.masses
        z_out = rig.plate_bottom
        wl, dl = rig.lower.width / 2, rig.lower.depth / 2
        wu, du = rig.upper.width / 2, rig.upper.depth / 2
        dmax = 2 * float(rad.max())
        dmed = self.psd.quantile(0.5, by="number")
        o = rig.outlet
        band = (o.offset - o.bottom_width / 2, o.offset + o.bottom_width / 2)
        lower = (pos[:, 2] < z_out) & (np.abs(pos[:, 0]) <= wl + 1e-9) & (np.abs(pos[:, 1]) <= dl + 1e-9) & (pos[:, 2] >= -1e-9)
        upper = (pos[:, 2] >= z_out) & (np.abs(pos[:, 0]) <= max(wu, wl) + 1e-9) & (np.abs(pos[:, 1]) <= max(du, dl) + 1e-9)
        m_lower = float(m[lower].sum())
        m_upper = float(m[upper].sum())
        n_removed, m_removed = sim.removed
        lost = float(m[~(lower | upper)].sum()) + m_removed
        notes = []
        sel_l = lower & (np.abs(pos[:, 1]) < dl - dmax)
        prof_l = measure.surface_profile(pos, rad, dmed, (-wl, wl), sel_l)
        # The heap's apex reaching the outlet ends the flow where the plates close the box: the
        # outlet band is left out of the fit there; under an open drop the apex is free.
        bl, br = measure.flank_angles(prof_l, kind="heap", exclude=band if rig.closes_lower_box else None, base=0.0)
        sel_u = upper & (np.abs(pos[:, 1]) < du - dmax) & (pos[:, 2] >= rig.plate_top - 0.5 * dmax)
        prof_u = measure.surface_profile(pos, rad, dmed, (-wu, wu), sel_u)
        pl, pr = measure.flank_angles(prof_u, kind="crater", exclude=(o.offset - o.width / 2, o.offset + o.width / 2))
        flanks = {}
        bound = {}
        apex = float(prof_l.z.max()) if len(prof_l.z) else math.nan
        for name, f in (("beta_left", bl), ("beta_right", br), ("phi_left", pl), ("phi_right", pr)):
            flanks[name] = FlankFit(f.angle_deg, f.r2, f.n_points, float(f.slope), float(f.intercept),
                                    (float(f.x.min()), float(f.x.max())) if f.n_points else (math.nan, math.nan))
            if not f.ok:
                notes.append(f"{name}: poor fit ({f.n_points} points, R² = {f.r2:.2f}); treat the angle with care")
        for name, f in (("left", bl), ("right", br)):
            bound[name] = geometry_bound(f, -wl if name == "left" else wl, apex, z_out, dmax)
        if bound["left"] or bound["right"]:
            sides = " and ".join(s for s in ("left", "right") if bound[s])
            notes.append(f"beta_DD is set by the box, not the material: the {sides} flank runs from the lower box's side wall up to the "
                         "outlet plates (a larger lower box, or the magdeburg rig, gives a free heap)")
        for prof, where in ((prof_l, "lower"), (prof_u, "upper")):
            if prof.strays:
                notes.append(f"{prof.strays} stray particle(s) left out of the {where} surface")
        t, mm = np.array([s[0] for s in series]), np.array([s[1] for s in series])
        rate, _, r2 = measure.flow_rate(t, mm)
        two = mass_after(t, mm, 2.0, stopped=sim.time < k.t_max - 0.5 * k.dt)
        tf, mf = np.array([s[0] for s in falling]), np.array([s[1] for s in falling])
        early = tf <= 2.0 + 1e-9
        falling_mass = float(mf[early].mean()) if early.any() else math.nan
        if max_overlap > 0.05:
            notes.append(f"largest overlap {100 * max_overlap:.1f} % of a radius: the particles are too soft for this load "
                         "(E = {:.3g} Pa); results may depend on stiffness".format(k.youngs_modulus))
        if not settled:
            notes.append("the filled bed had not come to rest when the flap opened")
        if lost > 0:
            gone = f" ({n_removed} removed once {ESCAPE_MARGIN} m out of the rig)" if n_removed else ""
            notes.append(f"{lost:.3f} kg of particles left the boxes{gone}")
        for n in notes:
            warnings.warn(n, RuntimeWarning, stacklevel=3)
        return DrawDownResult(
            beta_dd_deg=float(np.nanmean([bl.angle_deg, br.angle_deg])), beta_dd_left_deg=bl.angle_deg, beta_dd_right_deg=br.angle_deg,
            phi_dd_deg=float(np.nanmean([pl.angle_deg, pr.angle_deg])), phi_dd_left_deg=pl.angle_deg, phi_dd_right_deg=pr.angle_deg,
            m_dd_kg=m_lower, mdot_dd_kg_s=rate, n_particles=sim.n_particles, simulated_time_s=sim.time, wall_time_s=wall,
            particle_steps_per_s=sim.n_particles * steps / wall if wall > 0 else math.nan, max_overlap_ratio=max_overlap,
            mass_upper_kg=m_upper, mass_lost_kg=lost, mass_inserted_kg=inserted, settled=settled, t_open_s=t_open,
            beta_geometry_bound=bool(bound["left"] or bound["right"]), beta_bound_left=bool(bound["left"]), beta_bound_right=bool(bound["right"]),
            mdot_2s_kg_s=two / 2.0 if math.isfinite(two) else math.nan, falling_mass_kg=falling_mass,
            flanks=flanks, mass_flow=series, params=asdict(k), warnings=notes)

    # ---- output -------------------------------------------------------------------------
    def write(self, result: DrawDownResult, out: str | Path) -> None:
        """criteria.json, mass_flow.csv and the pictures (if matplotlib is available)."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "criteria.json").write_text(json.dumps(result.criteria(), indent=2, default=float))
        with open(out / "mass_flow.csv", "w") as f:
            f.write("time_after_opening_s,mass_lower_box_kg\n")
            for t, m in result.mass_flow:
                f.write(f"{t:.6g},{m:.6g}\n")
        assert self.sim is not None
        try:
            from demcal.scenes.pictures import drawdown_pictures

            drawdown_pictures(self, result, out)
        except ImportError as e:  # the criteria are written; the pictures are optional
            warnings.warn(f"no pictures written ({e}); pip install matplotlib for them", RuntimeWarning, stacklevel=2)


def geometry_bound(flank: Any, wall_x: float, apex_z: float, plate_z: float, d_max: float) -> bool:
    """Whether a lower-heap flank's angle is set by the box: its toe (where the fitted line meets
    the floor, z = 0) within one largest diameter of the side wall at ``wall_x`` (or beyond it)
    and the heap's apex within one largest diameter of the plates' underside ``plate_z``."""
    if not (flank.n_points >= 2 and math.isfinite(flank.slope) and flank.slope != 0 and math.isfinite(apex_z)):
        return False
    x_toe = -flank.intercept / flank.slope
    toe_at_wall = abs(x_toe) >= abs(wall_x) - d_max
    return bool(toe_at_wall and apex_z >= plate_z - d_max)


def mass_after(t: np.ndarray, m: np.ndarray, after: float, stopped: bool) -> float:
    """The discharged mass `after` seconds after the opening, interpolated in the series. A run
    that ended earlier because the flow had stopped (`stopped`) has its last mass; one cut short
    by t_max gives NaN."""
    if len(t) == 0:
        return math.nan
    if t[-1] < after - 1e-9:
        return float(m[-1]) if stopped else math.nan
    return float(np.interp(after, t, m))
