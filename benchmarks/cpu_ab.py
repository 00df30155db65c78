"""CPU time of one thread stepping a dense bed: for A/B comparisons of two builds on a busy machine.

A 22 x 22 x 21 lattice (10 164 spheres, R = 4.9-5.05 mm, E = 5 MPa) in a box, settled for 1 500
steps, then timed for 1 500 more with `time.process_time()` (the process's own CPU time, so other
jobs on the machine matter little). Prints the CPU time, contacts per particle and the engine's
memory per particle for each rolling model named.

    python benchmarks/cpu_ab.py C none C-modified
    PYTHONPATH=/path/to/other/build python benchmarks/cpu_ab.py C      # the other build, same machine

Alternate the two builds a few times and compare means; never asserts.
"""
import math
import sys
import time
import warnings

import numpy as np

import demcal

warnings.simplefilter("ignore")


def run(model: str) -> tuple[float, float, float]:
    sim = demcal.Simulation(1e-5, threads=1)
    m = sim.add_material(density=2500.0, youngs_modulus=5e6, poisson_ratio=0.25)
    w = sim.add_material(density=1.0, youngs_modulus=math.inf, poisson_ratio=0.25)
    rm = None if model == "none" else demcal.rolling.model(model, mu_r=0.1)
    for b in (m, w):
        sim.set_interaction(m, b, restitution=0.5, sliding_friction=0.5, rolling=rm)
    n = 22
    g = np.arange(n) * 0.0099
    x, y, z = np.meshgrid(g, g, g[:21], indexing="ij")
    pts = np.stack([x.ravel(), y.ravel(), z.ravel()], 1) + 0.006
    rng = np.random.default_rng(0)
    pts += rng.uniform(-5e-5, 5e-5, pts.shape)
    sim.add_box((0, 0, 0), (n * 0.0099 + 0.002, n * 0.0099 + 0.002, 1.0), material=w, inside=True)
    r = rng.uniform(0.0049, 0.00505, len(pts))
    try:
        sim.add_particles(pts, r, material=m, max_overlap=0.1)
    except TypeError:  # builds before the insertion check
        sim.add_particles(pts, r, material=m)
    sim.step(1500)  # settle into contact
    c0 = time.process_time()
    sim.step(1500)
    return time.process_time() - c0, sim.n_contacts / sim.n_particles, sim.memory_bytes() / sim.n_particles


for model in sys.argv[1:] or ["C"]:
    t, c, mem = run(model)
    print(f"{model:12s} cpu {t:.2f} s  contacts/particle {c:.2f}  memory {mem:.0f} B/particle", flush=True)
