"""The physics cross-check of benchmarks/peers.py on configurations whose answers are known.

The benchmark compares the three codes' final states through this one routine, so what it reports
(kinetic energy, coordination, overlaps and their quantiles, a sphere holding most of the energy)
is checked here against hand computations.
"""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location("peers", Path(__file__).resolve().parents[1] / "benchmarks" / "peers.py")
peers = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("peers", peers)  # its dataclasses look their module up
_spec.loader.exec_module(peers)

R = 0.007


def _chain(overlaps):
    """Spheres of radius R on the x axis, neighbours overlapping by the given amounts (m)."""
    x = [0.0]
    for ov in overlaps:
        x.append(x[-1] + 2 * R - ov)
    pos = np.zeros((len(x), 3))
    pos[:, 0] = x
    return pos


def test_overlaps_coordination_and_quantiles_of_a_chain():
    overlaps = np.linspace(1e-5, 1e-3, 101)  # 101 contacts, 102 spheres, nothing else touches
    # and a small sphere near the first, inside the search radius but 0.2 R clear of it.
    pos = np.vstack([_chain(overlaps), [0.0, 1.7 * R, 0.0]])
    r = np.append(np.full(len(pos) - 1, R), 0.5 * R)
    z = np.zeros_like(pos)
    out = peers.cross_check(pos, r, z, z)
    assert out["coordination"] == pytest.approx(2 * 101 / 103, rel=1e-12)
    assert out["max_overlap_mm"] == pytest.approx(1.0, rel=1e-9)
    assert out["median_overlap_mm"] == pytest.approx(1e3 * np.median(overlaps), rel=1e-9)
    # numpy's linear quantiles of evenly spaced values are the evenly spaced values.
    assert out["p99_overlap_mm"] == pytest.approx(1e3 * (1e-5 + 0.99 * (1e-3 - 1e-5)), rel=1e-9)
    assert out["p999_overlap_mm"] == pytest.approx(1e3 * (1e-5 + 0.999 * (1e-3 - 1e-5)), rel=1e-9)
    assert out["kinetic_energy_J"] == 0.0 and out["ke_top_share"] == 0.0


def test_kinetic_energy_and_the_sphere_that_holds_it():
    pos = _chain([1e-4, 1e-4, 1e-4])
    r = np.full(4, R)
    v = np.zeros((4, 3))
    w = np.zeros((4, 3))
    v[0] = (0.1, 0.0, 0.0)
    w[2] = (0.0, 0.0, 100.0)  # spinning about an axis across the chain, as the benchmark's rattler
    m = peers.RHO * 4.0 / 3.0 * math.pi * R**3
    translational = 0.5 * m * 0.01
    rotational = 0.5 * 0.4 * m * R * R * 1e4  # I = (2/5) m R² for a solid sphere
    out = peers.cross_check(pos, r, v, w)
    assert out["kinetic_energy_J"] == pytest.approx(translational + rotational, rel=1e-12)
    assert out["ke_top_share"] == pytest.approx(rotational / (translational + rotational), rel=1e-12)
    assert out["ke_top_spin_rad_s"] == pytest.approx(100.0, rel=1e-12)


def test_report_of_a_bed_without_contacts_says_n_a(tmp_path):
    """A short run (spheres still falling) has no overlaps: the ratios are "n/a", not a crash."""
    import argparse

    pos = _chain([])
    pos = np.vstack([pos, [1.0, 0.0, 0.0]])  # two spheres far apart
    r = np.full(2, R)
    z = np.zeros_like(pos)
    check = peers.cross_check(pos, r, z, z)
    assert check["coordination"] == 0.0 and check["max_overlap_mm"] == 0.0
    timings = {k: 1.0 for k in ("pairs", "reduce", "neighbor", "walls", "integrate", "other")} | {"total": 6.0}
    rows = [dict(check, code=c, n=2, cores=1, loop_s=1.0, psteps_per_s_core=2e4, memory_bytes=100, contacts=0,
                 neighbor_builds=1, timings=timings, memory_by_part={"particle_state": 100}) for c in ("demcal", "liggghts", "lammps")]
    peers.report(rows, argparse.Namespace(n=[2], cores=[1], out=tmp_path))
    text = (tmp_path / "peers.md").read_text()
    assert "max overlap demcal/LIGGGHTS n/a" in text and "99.9 % quantile LAMMPS/LIGGGHTS n/a" in text
