"""Does a polydisperse bed cost more per particle than a monodisperse one? (issue: "polydisperse
beds, diameter ratio up to 3, stay efficient").

The same scene for each diameter ratio: 10 000 spheres with radii uniform in [r_max/ratio, r_max]
(r_max = 6 mm, glass-like, E = 5 MPa, e = 0.5, μ_s = 0.5, model C μ_r = 0.05) dropped from a
jittered lattice into a box, settled, then timed on one thread. Prints, per ratio, the wall time
per particle-step and per contact-step of the timed window, the contacts and neighbour-list
candidates per particle, the neighbour rebuilds and the time by phase. The cell grid's edge is
set by the largest sphere and the skin by the smallest (0.2 r_min), so the costs to watch are
the pair loop per contact and the rebuilds.

    python benchmarks/polydisperse.py                 # ratios 1, 2, 3; about 4 minutes
    python benchmarks/polydisperse.py --ratios 1 3 --n 5000
    python benchmarks/polydisperse.py --ratios 3 --skins 0.2 0.6 1.0   # the skin's trade-off

Never asserts; the machine is shared, so compare ratios within one run.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import demcal

R_MAX = 0.006
DT = 1.5e-5


def run(ratio: float, n: int, settle_steps: int, steps: int, seed: int, skin: float) -> dict:
    rng = np.random.default_rng(seed)
    r = rng.uniform(R_MAX / ratio, R_MAX, n)
    a = 2.05 * R_MAX
    nx, ny = 40, 20
    nz = int(np.ceil(n / (nx * ny)))
    k = np.arange(n)
    pos = np.stack([(k % nx + 0.5) * a, ((k // nx) % ny + 0.5) * a, (k // (nx * ny) + 0.5) * a], 1)
    pos += rng.uniform(-0.02, 0.02, (n, 3)) * a
    sim = demcal.Simulation(dt=DT, gravity=(0.0, 0.0, -9.81), threads=1)
    m = sim.add_material(density=2500.0, youngs_modulus=5e6, poisson_ratio=0.25)
    sim.set_interaction(m, m, restitution=0.5, sliding_friction=0.5, rolling=demcal.rolling.model("C", mu_r=0.05))
    sim.add_box((-0.01 * a, -0.01 * a, -0.01 * a), (nx * a, ny * a, nz * a + 0.1), material=m, inside=True)
    sim.add_particles(pos, r, material=m)
    sim.keep_pair_forces = False
    sim.skin = skin
    sim.step(settle_steps)
    sim.timings(reset=True)
    b0 = sim.neighbor_builds
    t0 = time.perf_counter()
    sim.step(steps)
    wall = time.perf_counter() - t0
    by_part = sim.memory_bytes(by_part=True)
    return {
        "ratio": ratio,
        "skin": skin,
        "ns_per_particle_step": wall / steps / n * 1e9,
        "ns_per_contact_step": sim.timings()["pairs"] / steps / max(sim.n_contacts, 1) * 1e9,
        "contacts_per_particle": sim.n_contacts / n,
        "list_bytes_per_particle": by_part["neighbor_list"] / n,
        "builds": sim.neighbor_builds - b0,
        "kinetic_energy": sum(sim.kinetic_energy()),
        "timings": {k: round(v, 2) for k, v in sim.timings().items() if k != "steps"},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ratios", type=float, nargs="+", default=[1.0, 2.0, 3.0])
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--settle-steps", type=int, default=20_000)
    ap.add_argument("--steps", type=int, default=3_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--skins", type=float, nargs="+", default=[0.2], help="skins to run, as fractions of the smallest radius")
    args = ap.parse_args()
    print(f"{args.n} spheres, r_max = {R_MAX * 1e3:.0f} mm, dt = {DT:g} s, {args.settle_steps} steps to settle, "
          f"{args.steps} timed, one thread")
    print("| ratio | skin | ns/particle-step | ns/contact-step (pair loop) | contacts/particle | list B/particle | rebuilds | KE J | phases s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for ratio in args.ratios:
        for skin in args.skins:
            res = run(ratio, args.n, args.settle_steps, args.steps, args.seed, skin)
            print(f"| {ratio:g} | {skin:g} | {res['ns_per_particle_step']:.0f} | {res['ns_per_contact_step']:.0f} | "
                  f"{res['contacts_per_particle']:.2f} | {res['list_bytes_per_particle']:.0f} | {res['builds']} | "
                  f"{res['kinetic_energy']:.2e} | {res['timings']} |", flush=True)


if __name__ == "__main__":
    main()
