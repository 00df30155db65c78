"""Measurement from particle data (SPEC §9): surface profiles, flank angles, mass in a region,
flow rate.

The top surface is the highest z + R in bins of about one median diameter along x, inside a
central slab away from the side walls. Each flank is fitted by a straight line over a relative
height window (15–85 % by default) that leaves out the toe, the apex and an excluded band (the
outlet). Bins with no particle, and stray particles standing clear above the surface, are
counted and reported, not averaged in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Profile", "Flank", "surface_profile", "flank_angles", "mass_in_region", "flow_rate", "radial_heap_angle"]


@dataclass
class Profile:
    """The top surface z(x) of a particle set."""

    x: np.ndarray
    z: np.ndarray
    strays: int = 0
    """Particles removed because they stood clear above their neighbours (not touching the bed)."""
    empty_bins: int = 0


@dataclass
class Flank:
    """One straight-line fit of a flank."""

    side: str
    angle_deg: float
    r2: float
    n_points: int
    slope: float = float("nan")
    intercept: float = float("nan")
    x: np.ndarray = field(default_factory=lambda: np.zeros(0))
    z: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def ok(self) -> bool:
        """At least four points and R² ≥ 0.8."""
        return bool(self.n_points >= 4 and self.r2 >= 0.8 and math.isfinite(self.angle_deg))


def surface_profile(positions: np.ndarray, radii: np.ndarray, bin_width: float, x_range: tuple[float, float],
                    select: np.ndarray | None = None) -> Profile:
    """Highest z + R per bin of `bin_width` along x over `x_range`, of the particles in `select`,
    placed at the x of the particle that defines it.

    A particle counts as a stray (and is left out) if its bottom lies more than one diameter above
    the top of every other particle in its bin and the neighbouring bins: a bouncing sphere or one
    stuck on a wall, not the bed's surface.
    """
    sel = np.ones(len(positions), bool) if select is None else np.asarray(select, bool)
    x, z, r = positions[sel, 0], positions[sel, 2], radii[sel]
    lo, hi = x_range
    n_bins = max(1, int(round((hi - lo) / bin_width)))
    edges = np.linspace(lo, hi, n_bins + 1)
    idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, n_bins - 1)
    inside = (x >= lo) & (x <= hi)
    top = z + r
    surface = np.full(n_bins, np.nan)
    where = 0.5 * (edges[1:] + edges[:-1])
    strays = 0
    # Particles of each bin, highest top first.
    keep = np.flatnonzero(inside)
    order = keep[np.lexsort((-top[keep], idx[keep]))]
    bounds = np.searchsorted(idx[order], np.arange(n_bins + 1))
    per_bin = [order[bounds[b]:bounds[b + 1]] for b in range(n_bins)]
    # The local surface level: the median of the three highest tops of this bin and of each
    # neighbouring bin, which a few strays nearby cannot shift.
    top3 = [top[p[:3]] for p in per_bin]
    for b in range(n_bins):
        if len(per_bin[b]) == 0:
            continue
        near = np.concatenate([top3[c] for c in (b - 1, b, b + 1) if 0 <= c < n_bins])
        level = float(np.median(near))
        for k in per_bin[b]:
            if z[k] - r[k] > level + 2 * r[k]:
                strays += 1  # floats clear of the bed: left out
                continue
            surface[b] = top[k]
            where[b] = x[k]  # the surface point sits above the particle that defines it
            break
    ok = np.isfinite(surface)
    return Profile(where[ok], surface[ok], strays, int((~ok).sum()))


def _fit(side: str, x: np.ndarray, z: np.ndarray, sign: float) -> Flank:
    if len(x) < 3:
        return Flank(side, float("nan"), float("nan"), len(x), x=x, z=z)
    slope, intercept = np.polyfit(x, z, 1)
    # One robust pass: drop points further than 3 robust standard deviations from the line
    # (a sphere lodged on the flank), then refit.
    res = z - (slope * x + intercept)
    mad = 1.4826 * float(np.median(np.abs(res - np.median(res))))
    good = np.abs(res) <= 3.0 * mad if mad > 0 else np.ones(len(x), bool)
    if good.sum() >= 3 and not good.all():
        x, z = x[good], z[good]
        slope, intercept = np.polyfit(x, z, 1)
    pred = slope * x + intercept
    ss_tot = float(((z - z.mean()) ** 2).sum())
    r2 = 1.0 - float(((z - pred) ** 2).sum()) / ss_tot if ss_tot > 0 else float("nan")
    return Flank(side, math.degrees(math.atan(sign * slope)), r2, len(x), slope, intercept, x, z)


def flank_angles(profile: Profile, kind: str = "heap", window: tuple[float, float] = (0.15, 0.85),
                 exclude: tuple[float, float] | None = None, base: float | None = None) -> tuple[Flank, Flank]:
    """Left and right flank fits of a heap (peak in the middle) or a crater (trough in the middle).

    The window is relative to the height between the profile's lowest and highest points (or
    `base` and the top); `exclude` is an x band left out (the outlet).
    """
    x, z = profile.x, profile.z
    if len(x) == 0:
        nan = Flank("left", float("nan"), float("nan"), 0)
        return nan, Flank("right", float("nan"), float("nan"), 0)
    z_lo = float(z.min()) if base is None else base
    z_hi = float(z.max())
    span = z_hi - z_lo
    keep = (z >= z_lo + window[0] * span) & (z <= z_lo + window[1] * span)
    if exclude is not None:
        keep &= (x < exclude[0]) | (x > exclude[1])
    half = z > z_lo + 0.5 * span
    if kind == "heap":
        # The apex: midway between the outermost bins above half height (robust to a flat or
        # rounded top whose highest bin is off centre).
        centre = 0.5 * (x[half].min() + x[half].max()) if exclude is None else 0.5 * (exclude[0] + exclude[1])
        # Left flank rises towards the centre (positive slope), right flank falls.
        return _fit("left", x[keep & (x < centre)], z[keep & (x < centre)], 1.0), _fit("right", x[keep & (x > centre)], z[keep & (x > centre)], -1.0)
    if kind == "crater":
        low = ~half
        centre = 0.5 * (x[low].min() + x[low].max()) if exclude is None else 0.5 * (exclude[0] + exclude[1])
        return _fit("left", x[keep & (x < centre)], z[keep & (x < centre)], -1.0), _fit("right", x[keep & (x > centre)], z[keep & (x > centre)], 1.0)
    raise ValueError(f"kind = {kind!r}: must be 'heap' or 'crater'")


def mass_in_region(positions: np.ndarray, masses: np.ndarray, lo: tuple[float, float, float], hi: tuple[float, float, float]) -> float:
    """Total mass of the particles whose centres lie in the box lo–hi, kg."""
    p = np.asarray(positions)
    inside = np.all((p >= np.asarray(lo)) & (p <= np.asarray(hi)), axis=1)
    return float(np.asarray(masses)[inside].sum())


def flow_rate(t: np.ndarray, m: np.ndarray, window: tuple[float, float] = (0.2, 0.8)) -> tuple[float, float, float]:
    """Mass flow rate (kg/s) from a discharged-mass series: the slope of a line fitted where the
    discharged mass lies between `window` fractions of its final value (the steady part).
    Returns (rate, intercept, R²)."""
    t, m = np.asarray(t, float), np.asarray(m, float)
    if len(t) < 3 or m.max() <= 0:
        return float("nan"), float("nan"), float("nan")
    final = m.max()
    sel = (m >= window[0] * final) & (m <= window[1] * final)
    if sel.sum() < 3:
        return float("nan"), float("nan"), float("nan")
    slope, intercept = np.polyfit(t[sel], m[sel], 1)
    pred = slope * t[sel] + intercept
    ss_tot = float(((m[sel] - m[sel].mean()) ** 2).sum())
    r2 = 1.0 - float(((m[sel] - pred) ** 2).sum()) / ss_tot if ss_tot > 0 else float("nan")
    return float(slope), float(intercept), r2


def radial_heap_angle(positions: np.ndarray, radii: np.ndarray, bin_width: float,
                      window: tuple[float, float] = (0.15, 0.85)) -> tuple[float, float, float]:
    """Angle (degrees), height and fit R² of an axisymmetric heap centred on the z axis.

    The fit window is relative to the height above one mean diameter, the top of the single
    layer that spheres rolling off the heap leave on the floor, so that layer is not taken for
    the heap's flank."""
    r = np.hypot(positions[:, 0], positions[:, 1])
    top = positions[:, 2] + radii
    bins = np.floor(r / bin_width).astype(int)
    n_bins = int(bins.max()) + 1
    surface = np.full(n_bins, -np.inf)
    np.maximum.at(surface, bins, top)
    centres = (np.arange(n_bins) + 0.5) * bin_width
    ok = np.isfinite(surface)
    centres, surface = centres[ok], surface[ok]
    height = float(surface.max())
    base = 2.0 * float(radii.mean())
    span = height - base
    sel = (surface >= base + window[0] * span) & (surface <= base + window[1] * span)
    if sel.sum() < 3:
        return float("nan"), height, float("nan")
    slope, intercept = np.polyfit(centres[sel], surface[sel], 1)
    pred = slope * centres[sel] + intercept
    ss_res = float(((surface[sel] - pred) ** 2).sum())
    ss_tot = float(((surface[sel] - surface[sel].mean()) ** 2).sum())
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")
    return math.degrees(math.atan(-slope)), height, r2
