"""A heap in a slab periodic in its depth: demcal next to LIGGGHTS on the same scene (issue 28).

6 000 spheres of 14 mm (the peers benchmark's material: 7860 kg/m³, E = 5 MPa, ν = 0.25,
restitution 0.75, sliding friction 0.75 with each other and the floor) are poured at 4 000 per
second from a slot |x| < 0.04 m, 0.45–0.55 m high, across the slab's whole depth, onto a
frictional floor 1.4 m long; the slab is periodic in y over 0.16 m. Rolling resistance: model C
with the Iwashita stiffness and no dashpot (LIGGGHTS `rolling_friction epsd2`), μ_r = 0.1 and
0.3. Δt = 5·10⁻⁵ s, 3.5 s simulated; a batch of 10 spheres every 50 steps (LAMMPS, at μ_r = 0
only: one every 5 steps). Spheres leaving the floor's ends are removed (demcal: sinks;
LIGGGHTS: its box is not periodic in x, and lost atoms are dropped).

The slot cannot hold 4 000 spheres a second at rest: each code places what fits, and the
effective pour rate sets the angle (with 100 spheres every 500 steps demcal placed 15 % fewer per
second than LIGGGHTS and its heap stood 3.5° steeper at μ_r = 0; with batches of 10 the rates
agree). Each code's heap angle comes from its final positions through the same routine
(`demcal.measure.surface_profile` and `flank_angles`). Both codes insert at random places, so
the heaps are two realisations of one experiment: the angles should agree within a couple of
degrees, not bit for bit.

    python benchmarks/periodic_heap.py                  # both μ_r, both codes, 2 cores
    python benchmarks/periodic_heap.py --seeds 3        # three realisations of each, with their mean
    python benchmarks/periodic_heap.py --n 2000 --t-end 2.0 --codes demcal

Prints a table and writes `benchmarks/results/periodic_heap.json`. Never asserts.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from peers import ensure_peer, read_dump  # noqa: E402

from demcal.measure import flank_angles, surface_profile  # noqa: E402
from demcal.scenes.slab_heap import SLAB_MATERIAL, slab_heap  # noqa: E402

D = 0.014
DEPTH = 0.16
FLOOR = 1.4
SLOT = 0.04
DROP = (0.45, 0.55)
RATE = 4000.0
DT = 5e-5
EVERY = 50
# Insertion seeds (LIGGGHTS wants primes above 10 000).
SEEDS = [86028157, 15485867, 32452867, 49979687, 67867967]


def liggghts_deck(n: int, mu_r: float, t_end: float, seed: int, side_walls: bool = False) -> str:
    """The same scene for LIGGGHTS: box periodic in y (or between two walls), insertion of
    whole spheres in the slot."""
    m = SLAB_MATERIAL
    r = 0.5 * D
    steps = int(round(t_end / DT))
    half = 0.5 * FLOOR
    walls = "".join(f"fix side{k} all wall/gran model hertz tangential history rolling_friction epsd2 primitive type 1 yplane {y}\n"
                    for k, y in enumerate((0.0, DEPTH))) if side_walls else ""
    # (`insert/rate/region` places centres in the region: the slot shrunk by a radius, as
    # demcal's source keeps whole spheres inside its box.)
    return f"""# demcal periodic_heap benchmark: LIGGGHTS deck
atom_style granular
atom_modify map array
boundary f {"f" if side_walls else "p"} f
newton off
communicate single vel yes
units si
region domain block {-half} {half} 0.0 {DEPTH} -0.01 0.7 units box
create_box 1 domain
neighbor {0.2 * r} bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype {m["youngs_modulus"]}
fix m2 all property/global poissonsRatio peratomtype {m["poisson_ratio"]}
fix m3 all property/global coefficientRestitution peratomtypepair 1 {m["restitution"]}
fix m4 all property/global coefficientFriction peratomtypepair 1 {m["sliding_friction"]}
fix m5 all property/global coefficientRollingFriction peratomtypepair 1 {mu_r}
pair_style gran model hertz tangential history rolling_friction epsd2
pair_coeff * *
timestep {DT}
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
fix floor all wall/gran model hertz tangential history rolling_friction epsd2 primitive type 1 zplane 0.0
{walls}fix pts all particletemplate/sphere 15485863 atom_type 1 density constant {m["density"]} radius constant {r}
fix pdd all particledistribution/discrete 32452843 1 pts 1.0
region slot block {-SLOT + r} {SLOT - r} {r} {DEPTH - r} {DROP[0] + r} {DROP[1] - r} units box
fix ins all insert/rate/region seed {seed} distributiontemplate pdd nparticles {n} particlerate {RATE} insert_every {EVERY} overlapcheck yes vel constant 0. 0. 0. region slot ntry_mc 10000
fix integr all nve/sphere
thermo 10000
thermo_modify lost ignore norm no
run {steps}
write_dump all custom final.dump id radius x y z vx vy vz omegax omegay omegaz
"""


def lammps_deck(n: int, t_end: float, seed: int, side_walls: bool = False) -> str:
    """The same scene for LAMMPS (μ_r = 0 only: its rolling models are not LIGGGHTS' epsd2):
    `pair_style granular` Hertz with Mindlin (the history rotated with its length kept, as
    demcal's), one sphere deposited every 5 steps in the slot (4 000 per second)."""
    m = SLAB_MATERIAL
    r = 0.5 * D
    steps = int(round(t_end / DT))
    half = 0.5 * FLOOR
    ratio = (2.0 * (1.0 - m["poisson_ratio"]) / (2.0 - m["poisson_ratio"])) ** 0.5
    coeffs = f"hertz/material {m['youngs_modulus']} {m['restitution']} {m['poisson_ratio']} tangential mindlin NULL {ratio:.6f} {m['sliding_friction']} damping tsuji"
    walls = "".join(f"fix side{k} all wall/gran granular {coeffs} yplane {lo} {hi}\n" for k, (lo, hi) in enumerate([(0.0, "NULL"), ("NULL", DEPTH)])) if side_walls else ""
    return f"""# demcal periodic_heap benchmark: LAMMPS deck
units si
atom_style sphere
atom_modify map array
boundary f {"f" if side_walls else "p"} f
newton off
comm_modify vel yes
region domain block {-half} {half} 0.0 {DEPTH} -0.01 0.7 units box
create_box 1 domain
neighbor {0.2 * r} bin
neigh_modify delay 0 every 1 check yes
pair_style granular
pair_coeff * * {coeffs}
timestep {DT}
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
fix floor all wall/gran granular {coeffs} zplane 0.0 NULL
{walls}molecule sph sphere.mol
region slot block {-SLOT + r} {SLOT - r} {r} {DEPTH - r} {DROP[0] + r} {DROP[1] - r} units box
fix ins all deposit {n} 0 {int(round(1.0 / (RATE * DT)))} {seed} region slot near {D} attempt 200 vz 0.0 0.0 mol sph units box
fix integr all nve/sphere
thermo 10000
thermo_modify lost ignore norm no
run {steps}
write_dump all custom final.dump id radius x y z vx vy vz
"""


def sphere_molecule() -> str:
    """A one-atom molecule file: the sphere `fix deposit` inserts (diameter and mass)."""
    m = SLAB_MATERIAL["density"] * np.pi / 6.0 * D ** 3
    return f"# one sphere\n\n1 atoms\n\nCoords\n\n1 0 0 0\n\nTypes\n\n1 1\n\nDiameters\n\n1 {D}\n\nMasses\n\n1 {m:.9e}\n"


def measure(x: np.ndarray, r: np.ndarray) -> dict:
    profile = surface_profile(x, r, D, (-0.5 * FLOOR, 0.5 * FLOOR))
    left, right = flank_angles(profile, kind="heap")
    return {"angle_deg": 0.5 * (left.angle_deg + right.angle_deg), "left_deg": left.angle_deg, "right_deg": right.angle_deg,
            "height_m": float(profile.z.max()), "n_particles": int(len(x))}


def run_peer(code: str, exe: str, n: int, mu_r: float, t_end: float, cores: int, seed: int, side_walls: bool = False) -> dict:
    with tempfile.TemporaryDirectory(prefix="demcal_slab_") as tmp:
        work = Path(tmp)
        if code == "liggghts":
            (work / "in.deck").write_text(liggghts_deck(n, mu_r, t_end, seed, side_walls))
        else:
            (work / "in.deck").write_text(lammps_deck(n, t_end, seed, side_walls))
            (work / "sphere.mol").write_text(sphere_molecule())
        cmd = [exe, "-in", "in.deck", "-log", "log.txt"]
        if cores > 1:
            cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(cores)] + cmd
        t0 = time.perf_counter()
        out = subprocess.run(cmd, capture_output=True, text=True, cwd=work, env=dict(os.environ, OMP_NUM_THREADS="1"))
        wall = time.perf_counter() - t0
        if out.returncode != 0 or not (work / "final.dump").exists():
            raise RuntimeError(f"{code} failed (exit {out.returncode}):\n{(out.stdout + out.stderr)[-2000:]}")
        f = read_dump(work / "final.dump")
        res = measure(np.column_stack([f["x"], f["y"], f["z"]]), f["radius"])
        res["wall_s"] = wall
        return res


def run_demcal(n: int, mu_r: float, t_end: float, cores: int, seed: int, side_walls: bool = False) -> dict:
    r = slab_heap(n=n, mu_r=mu_r, diameter=D, depth=DEPTH, floor_length=FLOOR, slot_half=SLOT, drop=DROP, rate=RATE,
                  t_end=t_end, dt=DT, threads=cores, seed=seed, side_walls=side_walls, every=EVERY)
    return {"angle_deg": r.angle_deg, "left_deg": r.left_deg, "right_deg": r.right_deg, "height_m": r.height,
            "n_particles": r.n_particles, "wall_s": r.wall_time, "removed": r.removed, "crossed": r.crossed,
            "kinetic_energy_J": r.kinetic_energy}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=6000)
    ap.add_argument("--mu-r", type=float, nargs="+", default=[0.1, 0.3])
    ap.add_argument("--t-end", type=float, default=3.5)
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=1, help="realisations of each run (insertion seeds), reported with their mean")
    ap.add_argument("--codes", nargs="+", default=["demcal", "liggghts", "lammps"], choices=["demcal", "liggghts", "lammps"],
                    help="LAMMPS runs only at μ_r = 0 (its rolling models are not LIGGGHTS' epsd2)")
    ap.add_argument("--side-walls", action="store_true", help="the slab between two walls (y = 0, 0.16 m) instead of periodic: "
                    "the same comparison without periodic boundaries")
    ap.add_argument("--no-install", action="store_true")
    args = ap.parse_args()
    exes = {code: ensure_peer(name, code, not args.no_install) for code, name in [("liggghts", "liggghts"), ("lammps", "lmp")] if code in args.codes}
    rows = []
    for seed in SEEDS[:args.seeds]:
        for mu_r in args.mu_r:
            for code in args.codes:
                if code != "demcal" and (exes.get(code) is None or (code == "lammps" and mu_r != 0.0)):
                    continue
                print(f"{code}, mu_r = {mu_r}, seed {seed} ...", flush=True)
                res = run_demcal(args.n, mu_r, args.t_end, args.cores, seed, args.side_walls) if code == "demcal" else \
                    run_peer(code, exes[code], args.n, mu_r, args.t_end, args.cores, seed, args.side_walls)
                res.update(code=code, mu_r=mu_r, seed=seed)
                rows.append(res)
                print(f"  angle {res['angle_deg']:.2f}° (left {res['left_deg']:.2f}, right {res['right_deg']:.2f}), "
                      f"height {res['height_m']:.3f} m, {res['n_particles']} spheres, {res['wall_s']:.1f} s", flush=True)
    slab = f"between walls {DEPTH} m apart" if args.side_walls else f"periodic in y over {DEPTH} m"
    print(f"\n{args.n} spheres of {D * 1e3:.0f} mm, slab {slab}, {args.t_end} s, {args.cores} cores")
    print("| μ_r | code | seed | heap angle ° | left ° | right ° | height m | spheres | wall s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['mu_r']} | {r['code']} | {r['seed']} | {r['angle_deg']:.2f} | {r['left_deg']:.2f} | {r['right_deg']:.2f} | "
              f"{r['height_m']:.3f} | {r['n_particles']} | {r['wall_s']:.1f} |")
    for mu_r in args.mu_r:
        by = {c: v for c in ("demcal", "liggghts", "lammps") if (v := [r for r in rows if r["mu_r"] == mu_r and r["code"] == c])}
        mean = {c: float(np.mean([r["angle_deg"] for r in v])) for c, v in by.items()}
        sd = {c: float(np.std([r["angle_deg"] for r in v], ddof=1)) if len(v) > 1 else float("nan") for c, v in by.items()}
        wall = {c: float(np.median([r["wall_s"] for r in v])) for c, v in by.items()}
        line = ", ".join(f"{c} {mean[c]:.2f} ± {sd[c]:.2f}° (wall {wall[c]:.0f} s)" for c in by)
        print(f"μ_r = {mu_r} (mean ± sd of {len(by['demcal']) if 'demcal' in by else 0}): {line}")
        for peer in ("liggghts", "lammps"):
            if "demcal" in by and peer in by:
                print(f"  demcal − {peer} = {mean['demcal'] - mean[peer]:+.2f}°; median wall time {peer}/demcal {wall[peer] / wall['demcal']:.2f}")
    out = Path(__file__).resolve().parent / "results" / ("slab_heap_walls.json" if args.side_walls else "periodic_heap.json")
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"args": vars(args), "rows": rows}, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
