"""The draw-down test (SPEC §8), after Roessler et al. (2019), as in the seed paper.

Two boxes, x = width, y = depth, z = up. The upper box (depth 100 mm) is filled and settles on a
floor whose central slot (the outlet, 110 mm wide, full depth) is closed by a flap; the flap
slides out along y at ``t_open`` and material drains into the lower box (depth 160 mm), forming a
heap there (angle β_DD) and a crater in the upper box (shear angle φ_DD). The run ends when the
flow has stopped and everything is still, or at ``t_max``.

Stated assumptions (the seed gives only the depths and the outlet): box width 1.0 m, lower box
height 0.18 m, upper box from 0.18 m to 0.80 m; particle–wall friction equals particle–particle
friction unless ``mu_s_wall`` / ``mu_r_wall`` are given; the flap moves at 0.5 m/s. ``scale``
multiplies the width and the heights (not the depths, the outlet or the particles) and the
default particle count by scale², for quick runs. The scene reads contact overlaps only, so its
simulation keeps no per-contact pair forces (``keep_pair_forces=True`` keeps them for
``scene.sim.contacts()``; the results are the same bits either way).
"""

from __future__ import annotations

import json
import math
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import demcal
from demcal import measure
from demcal._core import Simulation
from demcal.errors import parameter_error as _error
from demcal.psd import PSD, SEED_PELLETS
from demcal.scenes.fill import rain_fill, settle

__all__ = ["DrawDown", "DrawDownResult", "LAB_SCATTER"]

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
    flanks: dict[str, FlankFit] = field(default_factory=dict)
    mass_flow: list[tuple[float, float]] = field(default_factory=list)
    params: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def criteria(self) -> dict[str, Any]:
        """The ``criteria.json`` content."""
        keys = ["beta_dd_deg", "beta_dd_left_deg", "beta_dd_right_deg", "phi_dd_deg", "phi_dd_left_deg", "phi_dd_right_deg",
                "m_dd_kg", "mdot_dd_kg_s", "n_particles", "simulated_time_s", "wall_time_s", "particle_steps_per_s",
                "max_overlap_ratio", "mass_upper_kg", "mass_lost_kg", "mass_inserted_kg", "settled", "t_open_s"]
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
        lines.append(f"{self.n_particles} particles, {self.simulated_time_s:.2f} s simulated in {self.wall_time_s:.1f} s "
                     f"({self.particle_steps_per_s / 1e6:.2f} M particle-steps/s), largest overlap {100 * self.max_overlap_ratio:.1f} % of a radius")
        return "\n".join(lines)


class DrawDown:
    """The draw-down scene; every geometry value, the material and the model are keywords."""

    #: The settings of ``demcal drawdown --quick`` (and of ``quick: true`` in a calibration).
    QUICK = dict(scale=0.4, t_max=15.0, settle_time=1.0)

    def __init__(self, *, mu_r: float = 0.0007, mu_s: float = 0.75, rolling: str = "C-modified", mu_s_wall: float | None = None,
                 mu_r_wall: float | None = None, eta_r: float = 0.3, j_n: float = 0.4, psd: PSD = SEED_PELLETS,
                 n_particles: int | None = None, density: float = 7860.0, youngs_modulus: float = 0.24e6, poisson_ratio: float = 0.25,
                 restitution: float = 0.75, dt: float = 1.7e-4, scale: float = 1.0, width: float = 1.0, upper_depth: float = 0.10,
                 lower_depth: float = 0.16, lower_height: float = 0.18, upper_height: float = 0.62, outlet_width: float = 0.11,
                 flap_speed: float = 0.5, t_open: float | None = None, t_max: float = 40.0, settle_time: float = 3.0,
                 seed: int = 0, threads: int | None = None, keep_pair_forces: bool = False) -> None:
        for name, v in (("scale", scale), ("width", width), ("upper_depth", upper_depth), ("lower_depth", lower_depth),
                        ("lower_height", lower_height), ("upper_height", upper_height), ("outlet_width", outlet_width),
                        ("density", density), ("youngs_modulus", youngs_modulus), ("dt", dt), ("t_max", t_max), ("flap_speed", flap_speed)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise _error(name, v, "must be finite and > 0")
        if mu_r < 0 or mu_s < 0:
            raise _error("mu_r" if mu_r < 0 else "mu_s", mu_r if mu_r < 0 else mu_s, "must be >= 0")
        self.width = width * scale
        self.lower_height = lower_height * scale
        self.upper_height = upper_height * scale
        if outlet_width >= self.width:
            raise _error("outlet_width", outlet_width, f"must be narrower than the box ({self.width} m)")
        if lower_depth < upper_depth:
            raise _error("lower_depth", lower_depth, f"must be at least the upper box's depth ({upper_depth} m)")
        if t_open is not None and t_open >= t_max:
            raise _error("t_open", t_open, f"must come before t_max = {t_max}")
        self.n_particles = int(round(SEED_PARTICLES * scale**2)) if n_particles is None else int(n_particles)
        if self.n_particles < 1:
            raise _error("n_particles", self.n_particles, "must be >= 1")
        capacity = 0.58 * self.width * upper_depth * self.upper_height / psd.mean_volume()
        if self.n_particles > capacity:
            raise _error("n_particles", self.n_particles, f"more particles than fit: the upper box holds about {int(capacity)} at a packing of 0.58")
        self.kw = dict(mu_r=mu_r, mu_s=mu_s, rolling=rolling, mu_s_wall=mu_s if mu_s_wall is None else mu_s_wall,
                       mu_r_wall=mu_r if mu_r_wall is None else mu_r_wall, eta_r=eta_r, j_n=j_n, density=density,
                       youngs_modulus=youngs_modulus, poisson_ratio=poisson_ratio, restitution=restitution, dt=dt, scale=scale,
                       width=self.width, upper_depth=upper_depth, lower_depth=lower_depth, lower_height=self.lower_height,
                       upper_height=self.upper_height, outlet_width=outlet_width, flap_speed=flap_speed, t_open=t_open, t_max=t_max,
                       settle_time=settle_time, seed=seed, n_particles=self.n_particles)
        self.psd = psd
        self.threads = threads
        # The scene reads contact overlaps only; True keeps pair forces for `scene.sim.contacts()`.
        self.keep_pair_forces = bool(keep_pair_forces)
        self.rolling_model = self._model(rolling, mu_r)
        self.rolling_model_wall = self._model(rolling, self.kw["mu_r_wall"])
        self.sim: Simulation | None = None

    def _model(self, key: str, mu_r: float) -> Any:
        if key == "none":
            return None
        params: dict[str, Any] = {"mu_r": mu_r}
        if key in ("C", "C-modified"):
            params.update(eta_r=self.kw["eta_r"] if hasattr(self, "kw") else 0.3, j_n=self.kw["j_n"] if hasattr(self, "kw") else 0.4)
        return demcal.rolling.model(key, **params)

    # ---- building -------------------------------------------------------------------------
    def build(self) -> Simulation:
        k = self.kw
        sim = Simulation(k["dt"], threads=self.threads)
        sim.keep_pair_forces = self.keep_pair_forces
        pel = sim.add_material(density=k["density"], youngs_modulus=k["youngs_modulus"], poisson_ratio=k["poisson_ratio"])
        steel = sim.add_material(density=7850.0, youngs_modulus=math.inf, poisson_ratio=0.3)
        sim.set_interaction(pel, pel, restitution=k["restitution"], sliding_friction=k["mu_s"], rolling=self.rolling_model)
        sim.set_interaction(pel, steel, restitution=k["restitution"], sliding_friction=k["mu_s_wall"], rolling=self.rolling_model_wall)
        w, dl, du, zf, hu, s = self.width / 2, k["lower_depth"] / 2, k["upper_depth"] / 2, self.lower_height, self.upper_height, k["outlet_width"] / 2
        top = zf + 2.0 * hu  # side walls reach above the fill so the last batches cannot spill
        self.walls = {}
        self.walls["lower"] = sim.add_box((-w, -dl, 0.0), (w, dl, top), material=steel, inside=True)

        def rect(x0, x1, y0, y1, z0, z1, axis):
            if axis == "z":
                v = [[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0]]
            else:  # a wall of constant y
                v = [[x0, y0, z0], [x1, y0, z0], [x1, y0, z1], [x0, y0, z1]]
            return np.array(v, float), np.array([[0, 1, 2], [0, 2, 3]])

        for name, y in (("front", -du), ("back", du)):
            v, t = rect(-w, w, y, y, zf, top, "y")
            self.walls[name] = sim.add_mesh(v, t, material=steel)
        for name, (x0, x1) in (("floor_left", (-w, -s)), ("floor_right", (s, w))):
            v, t = rect(x0, x1, -du, du, zf, zf, "z")
            self.walls[name] = sim.add_mesh(v, t, material=steel)
        v, t = rect(-s, s, -du, du, zf, zf, "z")
        self.flap_vertices = v
        self.sim = sim
        self.material = pel
        self.flap_material = steel
        return sim

    def _add_flap(self, t_open: float | None) -> None:
        """The flap closing the outlet; it slides out along y from `t_open` (None: set later)."""
        assert self.sim is not None
        self.walls["flap"] = self.sim.add_mesh(self.flap_vertices, np.array([[0, 1, 2], [0, 2, 3]]), material=self.flap_material)
        if t_open is not None:
            self._reopen(t_open)

    # ---- running ----------------------------------------------------------------------------
    def run(self, progress: bool = True, vtk: Any = None, vtk_every: float = 0.5) -> DrawDownResult:
        """Fills, settles, opens the flap, runs until still (or t_max) and measures."""
        k = self.kw
        sim = self.build()
        t_wall = time.perf_counter()
        steps0 = 0
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=round(k["t_max"], 2), unit="s", desc="draw-down (simulated s)", bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]")
        last_frame = [-math.inf]
        max_overlap = [0.0]

        def tick() -> None:
            if bar is not None:
                bar.n = min(sim.time, k["t_max"])
                bar.refresh()
            c = sim.contacts()
            if len(c["overlap"]):
                r = sim.radii
                ids = sim.ids
                rmin = np.minimum(r[np.searchsorted(ids, c["i"])], np.where(c["j"] >= 0, r[np.searchsorted(ids, np.maximum(c["j"], 0))], np.inf))
                max_overlap[0] = max(max_overlap[0], float((c["overlap"] / rmin).max()))
            if vtk is not None and sim.time - last_frame[0] >= vtk_every - 1e-9:
                vtk.write(sim)
                last_frame[0] = sim.time

        diameters = self.psd.sample(self.n_particles, seed=k["seed"])
        w, du, zf = self.width / 2, k["upper_depth"] / 2, self.lower_height
        # The flap closes the outlet during filling.
        self._add_flap(k["t_open"])
        rain_fill(sim, diameters, self.material, (-w, -du, zf), (w, du, zf + self.upper_height), seed=k["seed"], on_batch=tick)
        settled = settle(sim, k["settle_time"], on_check=tick)
        t_open = k["t_open"] if k["t_open"] is not None else sim.time
        if k["t_open"] is None:
            # Re-create the flap with its opening time now known (same place, same material).
            self._reopen(t_open)
        if t_open >= k["t_max"]:
            raise _error("t_max", k["t_max"], f"filling and settling took {t_open:.2f} s: raise t_max")
        masses = sim.masses
        inserted = float(masses.sum())
        series: list[tuple[float, float]] = []
        still_since = None
        last_mass = -1.0
        while sim.time < k["t_max"] - 0.5 * k["dt"]:
            sim.run(min(0.05, k["t_max"] - sim.time))
            tick()
            if sim.time < t_open:
                continue
            lower = float(masses[sim.positions[:, 2] < zf].sum())
            series.append((sim.time - t_open, lower))
            ke = sum(sim.kinetic_energy()) / inserted
            if abs(lower - last_mass) < 0.5 * masses.min() and ke < 1e-4:
                still_since = sim.time if still_since is None else still_since
                if sim.time - still_since >= 1.0:
                    break
            else:
                still_since = None
            last_mass = lower
        if bar is not None:
            bar.close()
        if vtk is not None:
            vtk.write(sim)
        wall = time.perf_counter() - t_wall
        steps = sim.steps - steps0
        return self._measure(sim, series, inserted, wall, steps, max_overlap[0], settled, t_open)

    def _reopen(self, t_open: float) -> None:
        """Gives the closed flap its opening time, now that filling has ended."""
        assert self.sim is not None
        travel = 3.0 * self.kw["lower_depth"]
        self.sim.set_wall_motion(self.walls["flap"], demcal.motion.Translate(
            (0.0, self.kw["flap_speed"], 0.0), start=t_open, stop=t_open + travel / self.kw["flap_speed"]))

    def _measure(self, sim: Simulation, series: list[tuple[float, float]], inserted: float, wall: float, steps: int,
                 max_overlap: float, settled: bool, t_open: float) -> DrawDownResult:
        k = self.kw
        pos, rad, m = sim.positions, sim.radii, sim.masses
        zf, w = self.lower_height, self.width / 2
        dmax = 2 * float(rad.max())
        dmed = self.psd.quantile(0.5, by="number")
        band = (-k["outlet_width"] / 2, k["outlet_width"] / 2)
        lower = pos[:, 2] < zf
        upper = ~lower
        inside = (np.abs(pos[:, 0]) <= w + 1e-9) & (np.abs(pos[:, 1]) <= k["lower_depth"] / 2 + 1e-9) & (pos[:, 2] >= -1e-9)
        m_lower = float(m[lower & inside].sum())
        m_upper = float(m[upper & inside].sum())
        lost = float(m[~inside].sum())
        notes = []
        sel_l = lower & (np.abs(pos[:, 1]) < k["lower_depth"] / 2 - dmax)
        prof_l = measure.surface_profile(pos, rad, dmed, (-w, w), sel_l)
        bl, br = measure.flank_angles(prof_l, kind="heap", exclude=band, base=0.0)
        sel_u = upper & (np.abs(pos[:, 1]) < k["upper_depth"] / 2 - dmax)
        prof_u = measure.surface_profile(pos, rad, dmed, (-w, w), sel_u)
        pl, pr = measure.flank_angles(prof_u, kind="crater", exclude=band)
        flanks = {}
        for name, f in (("beta_left", bl), ("beta_right", br), ("phi_left", pl), ("phi_right", pr)):
            flanks[name] = FlankFit(f.angle_deg, f.r2, f.n_points, float(f.slope), float(f.intercept),
                                    (float(f.x.min()), float(f.x.max())) if f.n_points else (math.nan, math.nan))
            if not f.ok:
                notes.append(f"{name}: poor fit ({f.n_points} points, R² = {f.r2:.2f}); treat the angle with care")
        for prof, where in ((prof_l, "lower"), (prof_u, "upper")):
            if prof.strays:
                notes.append(f"{prof.strays} stray particle(s) left out of the {where} surface")
        t, mm = np.array([s[0] for s in series]), np.array([s[1] for s in series])
        rate, _, r2 = measure.flow_rate(t, mm)
        if max_overlap > 0.05:
            notes.append(f"largest overlap {100 * max_overlap:.1f} % of a radius: the particles are too soft for this load "
                         "(E = {:.3g} Pa); results may depend on stiffness".format(k["youngs_modulus"]))
        if not settled:
            notes.append("the filled bed had not come to rest when the flap opened")
        if lost > 0:
            notes.append(f"{lost:.3f} kg of particles left the boxes")
        for n in notes:
            warnings.warn(n, RuntimeWarning, stacklevel=3)
        return DrawDownResult(
            beta_dd_deg=float(np.nanmean([bl.angle_deg, br.angle_deg])), beta_dd_left_deg=bl.angle_deg, beta_dd_right_deg=br.angle_deg,
            phi_dd_deg=float(np.nanmean([pl.angle_deg, pr.angle_deg])), phi_dd_left_deg=pl.angle_deg, phi_dd_right_deg=pr.angle_deg,
            m_dd_kg=m_lower, mdot_dd_kg_s=rate, n_particles=sim.n_particles, simulated_time_s=sim.time, wall_time_s=wall,
            particle_steps_per_s=sim.n_particles * steps / wall if wall > 0 else math.nan, max_overlap_ratio=max_overlap,
            mass_upper_kg=m_upper, mass_lost_kg=lost, mass_inserted_kg=inserted, settled=settled, t_open_s=t_open,
            flanks=flanks, mass_flow=series, params=dict(k), warnings=notes)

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
        try:
            from demcal.scenes.pictures import drawdown_pictures
        except ImportError:
            return
        assert self.sim is not None
        drawdown_pictures(self, result, out)
