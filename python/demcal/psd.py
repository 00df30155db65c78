"""Particle size distributions from sieve tables (SPEC §8: the seed's Table 1 is by mass).

>>> d = PSD.by_mass({17e-3: 8, 15e-3: 13, 14e-3: 39, 11e-3: 28, 10e-3: 12})   # diameters in m, %
>>> diam = d.sample(1000, seed=1)
>>> print(d.report(diam))                                                     # doctest: +SKIP

Each class is a single diameter (the seed lists sieve classes by their size); ``spread`` widens
each class uniformly by ± that fraction of its diameter, which keeps a polydisperse bed from
crystallising. Mass and number fractions convert through d³ (spheres of one density).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from demcal.errors import parameter_error as _error

__all__ = ["PSD", "SEED_PELLETS"]


@dataclass(frozen=True)
class PSD:
    """Diameters (m) with their number fractions (summing to 1)."""

    diameters: tuple[float, ...]
    number_fractions: tuple[float, ...]
    spread: float = 0.0

    @staticmethod
    def _check(table: dict[float, float], spread: float) -> tuple[np.ndarray, np.ndarray]:
        if not table:
            raise _error("table", "{}", "needs at least one size class")
        d = np.array(list(table.keys()), dtype=float)
        f = np.array(list(table.values()), dtype=float)
        if np.any(~np.isfinite(d)) or np.any(d <= 0):
            raise _error("diameter", d[(~np.isfinite(d)) | (d <= 0)][0], "sizes must be finite and > 0 (in m)")
        if np.any(~np.isfinite(f)) or np.any(f < 0):
            raise _error("fraction", f[(~np.isfinite(f)) | (f < 0)][0], "fractions must be finite and >= 0")
        total = f.sum()
        if abs(total - 100.0) > 1e-6 and abs(total - 1.0) > 1e-9:
            raise _error("fractions", f"sum {total:g}", "must sum to 100 (percent) or 1")
        if not (0.0 <= spread < 1.0):
            raise _error("spread", spread, "must lie in [0, 1)")
        order = np.argsort(d)
        return d[order], f[order] / total

    @classmethod
    def by_mass(cls, table: dict[float, float], spread: float = 0.0) -> "PSD":
        """From {diameter (m): mass fraction (% or fraction)}."""
        d, fm = cls._check(table, spread)
        fn = fm / d**3
        return cls(tuple(d), tuple(fn / fn.sum()), spread)

    @classmethod
    def by_number(cls, table: dict[float, float], spread: float = 0.0) -> "PSD":
        """From {diameter (m): number fraction (% or fraction)}."""
        d, fn = cls._check(table, spread)
        return cls(tuple(d), tuple(fn), spread)

    @property
    def mass_fractions(self) -> tuple[float, ...]:
        """Mass fractions of the classes (summing to 1)."""
        d, fn = np.array(self.diameters), np.array(self.number_fractions)
        m = fn * d**3
        return tuple(m / m.sum())

    def mean_volume(self) -> float:
        """Number-mean particle volume, m³."""
        d, fn = np.array(self.diameters), np.array(self.number_fractions)
        # Uniform ± spread within a class: E[d³] = d³ (1 + s²).
        return float(np.pi / 6 * (fn * d**3).sum() * (1 + self.spread**2))

    def sample(self, n: int, seed: int) -> np.ndarray:
        """`n` diameters (m) drawn with `seed`: class counts by largest remainder (so the
        sampled number fractions are as close as `n` allows), order shuffled."""
        if n < 0:
            raise _error("n", n, "must be >= 0")
        rng = np.random.default_rng(seed)
        fn = np.array(self.number_fractions)
        exact = fn * n
        counts = np.floor(exact).astype(int)
        for k in np.argsort(-(exact - counts))[: n - counts.sum()]:
            counts[k] += 1
        d = np.repeat(np.array(self.diameters), counts)
        if self.spread > 0:
            d = d * (1 + rng.uniform(-self.spread, self.spread, len(d)))
        rng.shuffle(d)
        return d

    def quantile(self, q: float, by: str = "mass") -> float:
        """The diameter at which the cumulative mass (or number) fraction reaches `q` (d10, d50,
        d90): the smallest class whose cumulative fraction is at least `q`."""
        d = np.array(self.diameters)
        f = np.array(self.mass_fractions if by == "mass" else self.number_fractions)
        return _quantile(d, f, q)

    def report(self, diameters: np.ndarray) -> str:
        """The sampled distribution against this one (mass-weighted), with d10/d50/d90."""
        d = np.array(self.diameters)
        edges = np.concatenate([[0.0], 0.5 * (d[1:] + d[:-1]), [np.inf]])
        cls_idx = np.clip(np.searchsorted(edges, diameters, side="right") - 1, 0, len(d) - 1)
        mass = np.bincount(cls_idx, weights=diameters**3, minlength=len(d))
        got = mass / mass.sum()
        lines = [f"{'class (mm)':>10} {'requested %':>12} {'sampled %':>10}"]
        for k in range(len(d)):
            lines.append(f"{1e3 * d[k]:>10.2f} {100 * self.mass_fractions[k]:>12.2f} {100 * got[k]:>10.2f}")
        sd = np.sort(diameters)
        w = np.cumsum(sd**3) / (sd**3).sum()
        q = {p: float(np.interp(p, w, sd)) for p in (0.1, 0.5, 0.9)}
        lines.append(f"d10/d50/d90 by mass (mm): requested {1e3 * self.quantile(0.1):.2f}/{1e3 * self.quantile(0.5):.2f}/"
                     f"{1e3 * self.quantile(0.9):.2f}, sampled {1e3 * q[0.1]:.2f}/{1e3 * q[0.5]:.2f}/{1e3 * q[0.9]:.2f}")
        return "\n".join(lines)


def _quantile(d: np.ndarray, f: np.ndarray, q: float) -> float:
    if not 0.0 <= q <= 1.0:
        raise _error("q", q, "must lie in [0, 1]")
    c = np.cumsum(f)
    return float(d[min(int(np.searchsorted(c, q - 1e-12)), len(d) - 1)])


#: The seed paper's iron-ore pellets (Table 1, by mass).
SEED_PELLETS = PSD.by_mass({17e-3: 8, 15e-3: 13, 14e-3: 39, 11e-3: 28, 10e-3: 12})
