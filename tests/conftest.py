"""Shared fixtures of the Python test suite."""

from __future__ import annotations

import math

import numpy as np
import pytest

import demcal


@pytest.fixture
def glass_sim() -> tuple[demcal.Simulation, int, int]:
    """A simulation with one particle material, one rigid wall material and both interactions."""
    sim = demcal.Simulation(1e-5, gravity=(0, 0, -9.81), threads=1)
    m = sim.add_material(density=2500.0, youngs_modulus=1e7, poisson_ratio=0.25)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.25)
    for b in (m, w):
        sim.set_interaction(m, b, restitution=0.5, sliding_friction=0.5)
    return sim, m, w


def jittered_lattice(n_side: int, spacing: float, seed: int) -> np.ndarray:
    """Centres on an n_side³ lattice, jittered by ±5 % of the spacing."""
    rng = np.random.default_rng(seed)
    g = np.arange(n_side) * spacing
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    pts = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    return pts + rng.uniform(-0.05, 0.05, pts.shape) * spacing


def square_mesh(n: int = 4, size: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    """The square [−size/2, size/2]² at z = 0 as 2n² triangles (vertices (i, j) on an n×n grid)."""
    g = np.linspace(-size / 2, size / 2, n + 1)
    v = np.array([[x, y, 0.0] for y in g for x in g])
    t = []
    for j in range(n):
        for i in range(n):
            a, b, c, d = j * (n + 1) + i, j * (n + 1) + i + 1, (j + 1) * (n + 1) + i + 1, (j + 1) * (n + 1) + i
            t += [[a, b, c], [a, c, d]]
    return v, np.array(t)
