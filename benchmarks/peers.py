"""demcal next to LIGGGHTS and LAMMPS on one scene, run one after another on this machine.

The scene (issue 5): N spheres of 14 mm (density 7860 kg/m³, E = 5 MPa, ν = 0.25, restitution
0.75, sliding friction 0.75 with particles and walls), rolling model C with the Iwashita
stiffness k_r = k_t R*² and no dashpot (LIGGGHTS `rolling_friction epsd2`; LAMMPS `rolling sds`
with k_roll = k_t at the median overlap of demcal's run, see below), μ_r = 0.0007,
Δt = 1e-4 s, falling from one jittered lattice (the same file for all codes) into a box of
0.6 m × 0.16 m and settling for 20,000 steps.

Each code runs at 1 and 2 cores (demcal: threads; the peers: MPI ranks). Reported: loop wall
time, particle-steps per second per core, the ratios demcal/peer, and as the physics
cross-check each code's final kinetic energy, mean coordination number (particle-particle
contacts per particle) and maximum particle-particle overlap, all computed by this script from
each code's final dump of positions, radii and velocities with the same routine.

    python benchmarks/peers.py                         # 10,000 and 32,000 spheres, 20,000 steps
    python benchmarks/peers.py --n 10000 --steps 2000  # a short look
    python benchmarks/peers.py --codes demcal          # ours only

Peers missing from PATH are installed with apt-get when this runs as root (``--no-install`` to
skip), or skipped with a message. Never asserts: this prints figures.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

D = 0.014                 # diameter, m
RHO = 7860.0              # density, kg/m^3
E = 5e6                   # Young's modulus, Pa
NU = 0.25                 # Poisson's ratio
REST = 0.75               # restitution
MU_S = 0.75               # sliding friction
MU_R = 0.0007             # rolling friction
DT = 1e-4                 # time step, s
BOX = (0.6, 0.16)         # box footprint, m
SKIN = 0.2 * 0.5 * D      # neighbour skin (demcal's 0.2 r_min, used for the peers too)


@dataclass
class Scene:
    n: int
    steps: int
    seed: int
    positions: np.ndarray = field(repr=False)
    height: float = 0.0


def lattice(n: int, seed: int) -> Scene:
    """n sites of a square lattice (spacing 1.1 d) filling the box from the floor up, jittered."""
    a = 1.1 * D
    nx = int((BOX[0] - D) // a) + 1
    ny = int((BOX[1] - D) // a) + 1
    layers = math.ceil(n / (nx * ny))
    x0 = 0.5 * (BOX[0] - (nx - 1) * a)
    y0 = 0.5 * (BOX[1] - (ny - 1) * a)
    k = np.arange(nx * ny * layers)
    pts = np.column_stack([x0 + a * (k % nx), y0 + a * ((k // nx) % ny), D + a * (k // (nx * ny))])[:n]
    rng = np.random.default_rng(seed)
    pts[:, :2] += rng.uniform(-0.05, 0.05, (n, 2)) * D
    return Scene(n=n, steps=0, seed=seed, positions=pts, height=float(pts[:, 2].max() + D))


def write_data(scene: Scene, path: Path) -> None:
    """A LAMMPS/LIGGGHTS data file (atom style sphere/granular: id type diameter density x y z)."""
    top = scene.height + 0.1
    with open(path, "w") as f:
        f.write(f"demcal peers benchmark, {scene.n} spheres\n\n{scene.n} atoms\n1 atom types\n\n")
        f.write(f"0 {BOX[0]} xlo xhi\n0 {BOX[1]} ylo yhi\n0 {top} zlo zhi\n\nAtoms\n\n")
        for i, (x, y, z) in enumerate(scene.positions, 1):
            f.write(f"{i} 1 {D} {RHO} {x:.12g} {y:.12g} {z:.12g}\n")


def read_dump(path: Path) -> dict[str, np.ndarray]:
    """The last frame of a LAMMPS-style custom dump, columns by name, sorted by id."""
    lines = Path(path).read_text().splitlines()
    starts = [k for k, line in enumerate(lines) if line.startswith("ITEM: ATOMS")]
    if not starts:
        raise RuntimeError(f"{path}: no ITEM: ATOMS frame")
    k = starts[-1]
    cols = lines[k].split()[2:]
    n = int(lines[k - 6]) if lines[k - 7].startswith("ITEM: NUMBER") else None
    body = lines[k + 1: k + 1 + n] if n else lines[k + 1:]
    a = np.array([[float(v) for v in line.split()] for line in body if line.strip()])
    out = {c: a[:, i] for i, c in enumerate(cols)}
    order = np.argsort(out["id"])
    return {c: v[order] for c, v in out.items()}


def cross_check(x: np.ndarray, r: np.ndarray, v: np.ndarray, w: np.ndarray) -> dict[str, float]:
    """Kinetic energy, mean coordination number and max overlap (particle pairs) of a final state."""
    from scipy.spatial import cKDTree

    m = RHO * 4.0 / 3.0 * math.pi * r ** 3
    ke_each = 0.5 * m * np.sum(v * v, axis=1) + 0.5 * 0.4 * m * r * r * np.sum(w * w, axis=1)
    ke = float(ke_each.sum())
    pairs = cKDTree(x).query_pairs(2.0 * r.max(), output_type="ndarray")
    d = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    ov = r[pairs[:, 0]] + r[pairs[:, 1]] - d
    touching = ov > 0
    ov_mm = 1e3 * ov[touching]
    top = int(np.argmax(ke_each))
    return {
        "kinetic_energy_J": ke,
        # A settled bed's energy can sit in one sphere: a sphere held between two neighbours and
        # spinning about the line through both contacts meets no resistance (a point contact
        # has no twisting friction, and the rolling models act on the rolling part only).
        "ke_top_share": float(ke_each[top] / ke) if ke > 0 else 0.0,
        "ke_top_spin_rad_s": float(np.linalg.norm(w[top])),
        "coordination": float(2.0 * touching.sum() / len(x)),
        "max_overlap_mm": float(ov_mm.max()) if ov_mm.size else 0.0,
        "median_overlap_mm": float(np.median(ov_mm)) if ov_mm.size else 0.0,
        # The maximum is one contact of one chaotic packing; the upper quantiles show whether
        # the whole tail agrees (the peers differ from each other by 15 % in the maximum at 10k).
        "p99_overlap_mm": float(np.quantile(ov_mm, 0.99)) if ov_mm.size else 0.0,
        "p999_overlap_mm": float(np.quantile(ov_mm, 0.999)) if ov_mm.size else 0.0,
    }


# ---------------------------------------------------------------- demcal

def demcal_scene(scene_file: Path, threads: int):  # -> demcal.Simulation
    """The scene of `scene_file` as a demcal simulation, before its first step."""
    import demcal

    data = np.load(scene_file)
    pos = data["positions"]
    sim = demcal.Simulation(dt=DT, gravity=(0.0, 0.0, -9.81), threads=threads)
    mat = sim.add_material(density=RHO, youngs_modulus=E, poisson_ratio=NU)
    sim.set_interaction(mat, mat, restitution=REST, sliding_friction=MU_S,
                        rolling=demcal.rolling.model("C", mu_r=MU_R, stiffness="iwashita", eta_r=0.0))
    sim.add_box((0.0, 0.0, 0.0), (BOX[0], BOX[1], float(data["height"]) + 0.1), material=mat, inside=True)
    sim.add_particles(pos, np.full(len(pos), 0.5 * D), material=mat)
    # Nothing here reads pair forces (the cross-check uses positions and velocities), and the
    # peers' decks keep none either (LIGGGHTS and LAMMPS compute them only for a `compute pair/local`).
    sim.keep_pair_forces = False
    return sim


def run_demcal_child(args: argparse.Namespace) -> None:
    """Runs the scene in this process and prints one JSON line (called in a subprocess)."""
    sim = demcal_scene(args.scene_file, args.threads)
    sim.step(1)  # compile the interactions, first neighbour list
    sim.timings(reset=True)
    t0 = time.perf_counter()
    sim.step(args.steps - 1)
    loop = time.perf_counter() - t0
    x, v, w = sim.positions, sim.velocities, sim.angular_velocities
    np.savez_compressed("final_demcal.npz", positions=x, radii=sim.radii, velocities=v, angular_velocities=w)
    res = {"loop_s": loop * args.steps / (args.steps - 1), "memory_bytes": sim.memory_bytes(),
           "neighbor_builds": sim.neighbor_builds, "contacts": sim.n_contacts,
           "timings": sim.timings(), "memory_by_part": sim.memory_bytes(by_part=True)}
    res.update(cross_check(x, sim.radii, v, w))
    print("RESULT " + json.dumps(res), flush=True)


def run_demcal(scene_file: Path, steps: int, cores: int, work: Path, env: dict[str, str] | None = None) -> dict:
    """One demcal run of the scene in a child process (`env`: its environment, e.g. a
    PYTHONPATH naming another build; default this one's)."""
    cmd = [sys.executable, __file__, "--_child", str(scene_file), "--steps", str(steps), "--threads", str(cores)]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=work, env=env)
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("RESULT ")]
    if out.returncode != 0 or not line:
        raise RuntimeError(f"demcal failed:\n{out.stderr[-2000:]}")
    return json.loads(line[0][7:])


# ---------------------------------------------------------------- peers

def shear_ratio() -> float:
    """sqrt(S_t / S_n) for one material: the tangential damping of Hertz–Mindlin relative to the normal one."""
    return math.sqrt(2.0 * (1.0 - NU) / (2.0 - NU))


def k_t_at(overlap: float) -> float:
    """Mindlin tangential stiffness 8 G* sqrt(R* δ) of two equal spheres at `overlap`, N/m."""
    g = E / (2.0 * (1.0 + NU))
    g_star = g / (2.0 * (2.0 - NU))
    return 8.0 * g_star * math.sqrt(0.25 * D * overlap)


def liggghts_deck(scene: Scene, steps: int) -> str:
    walls = "\n".join(
        f"fix w{k} all wall/gran model hertz tangential history rolling_friction epsd2 primitive type 1 {plane} {pos}"
        for k, (plane, pos) in enumerate([("xplane", 0.0), ("xplane", BOX[0]), ("yplane", 0.0), ("yplane", BOX[1]), ("zplane", 0.0)]))
    return f"""# demcal peers benchmark: LIGGGHTS deck
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
processors * 1 1
read_data data.lmp
neighbor {SKIN} bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype {E}
fix m2 all property/global poissonsRatio peratomtype {NU}
fix m3 all property/global coefficientRestitution peratomtypepair 1 {REST}
fix m4 all property/global coefficientFriction peratomtypepair 1 {MU_S}
fix m5 all property/global coefficientRollingFriction peratomtypepair 1 {MU_R}
pair_style gran model hertz tangential history rolling_friction epsd2
pair_coeff * *
timestep {DT}
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
{walls}
fix integr all nve/sphere
thermo 5000
thermo_modify lost ignore norm no
dump d all custom {steps} final.dump id radius x y z vx vy vz omegax omegay omegaz
run {steps}
"""


def lammps_deck(scene: Scene, steps: int, k_roll: float) -> str:
    coeffs = (f"hertz/material {E} {REST} {NU} tangential mindlin NULL {shear_ratio():.6f} {MU_S} "
              f"rolling sds {k_roll:.6g} 0.0 {MU_R} damping tsuji")
    return f"""# demcal peers benchmark: LAMMPS deck
units si
atom_style sphere
atom_modify map array
boundary f f f
newton off
comm_modify vel yes
processors * 1 1
read_data data.lmp
neighbor {SKIN} bin
neigh_modify delay 0 every 1 check yes
pair_style granular
pair_coeff * * {coeffs}
timestep {DT}
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
fix wx all wall/gran granular {coeffs} xplane 0.0 {BOX[0]}
fix wy all wall/gran granular {coeffs} yplane 0.0 {BOX[1]}
fix wz all wall/gran granular {coeffs} zplane 0.0 NULL
fix integr all nve/sphere
thermo 5000
dump d all custom {steps} final.dump id radius x y z vx vy vz omegax omegay omegaz
run {steps}
"""


def run_peer(exe: str, deck: str, cores: int, work: Path) -> dict:
    work.mkdir(parents=True, exist_ok=True)
    (work / "in.deck").write_text(deck)
    cmd = [exe, "-in", "in.deck", "-log", "log.txt"]
    if cores > 1:
        cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(cores)] + cmd
    env = dict(os.environ, OMP_NUM_THREADS="1")
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=work, env=env)
    log = (work / "log.txt").read_text() if (work / "log.txt").exists() else out.stdout
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs", log)
    if out.returncode != 0 or not loops:
        raise RuntimeError(f"{exe} failed (exit {out.returncode}):\n{(out.stdout + out.stderr)[-2000:]}")
    f = read_dump(work / "final.dump")
    x = np.column_stack([f["x"], f["y"], f["z"]])
    res = {"loop_s": float(loops[-1][0])}
    res.update(cross_check(x, f["radius"], np.column_stack([f["vx"], f["vy"], f["vz"]]),
                           np.column_stack([f["omegax"], f["omegay"], f["omegaz"]])))
    res["lost"] = scene_lost(len(x))
    return res


_expected_n = 0


def scene_lost(n_final: int) -> int:
    return _expected_n - n_final


def ensure_peer(exe: str, package: str, install: bool) -> str | None:
    """The peer's executable, installed with apt-get if allowed; None (with a message) if missing."""
    path = shutil.which(exe)
    if path:
        return path
    if install and os.geteuid() == 0 and shutil.which("apt-get"):
        print(f"installing {package} with apt-get ...", flush=True)
        env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
        subprocess.run(["apt-get", "install", "-y", "-qq", package, "openmpi-bin"], env=env, capture_output=True)
        path = shutil.which(exe)
    if not path:
        print(f"skipping {exe}: not on PATH (Debian package '{package}'; apt-get install -y {package})", flush=True)
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[10000, 32000], help="sphere counts")
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--cores", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--codes", nargs="+", default=["demcal", "liggghts", "lammps"], choices=["demcal", "liggghts", "lammps"])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=1,
                    help="rounds of every run (each round runs all codes and core counts once, in the same order); "
                         "the table takes each run's fastest round, and lists every round's loop time")
    ap.add_argument("--no-install", action="store_true", help="do not apt-get missing peers")
    ap.add_argument("--out", type=Path, default=Path("out/peers"))
    ap.add_argument("--_child", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--threads", type=int, default=1, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args._child:
        args.scene_file = args._child
        run_demcal_child(args)
        return
    global _expected_n
    args.out.mkdir(parents=True, exist_ok=True)
    exes = {"demcal": "demcal"}
    if "liggghts" in args.codes:
        exes["liggghts"] = ensure_peer("liggghts", "liggghts", not args.no_install)
    if "lammps" in args.codes:
        exes["lammps"] = ensure_peer("lmp", "lammps", not args.no_install)
    if any(c > 1 for c in args.cores) and not shutil.which("mpirun"):
        print("mpirun missing (Debian package openmpi-bin): peers run on one core only", flush=True)
    rows = []
    for n in args.n:
        _expected_n = n
        scene = lattice(n, args.seed)
        scene.steps = args.steps
        work = Path(tempfile.mkdtemp(prefix=f"peers{n}_", dir=args.out))
        np.savez(work / "scene.npz", positions=scene.positions, height=scene.height)
        write_data(scene, work / "data.lmp")
        median_overlap = None
        best: dict[tuple[str, int], dict] = {}
        for rnd, code, cores in ((rnd, code, cores) for rnd in range(max(args.repeat, 1)) for code in args.codes for cores in args.cores):
            if not exes.get(code):
                continue
            if code != "demcal" and cores > 1 and not shutil.which("mpirun"):
                continue
            print(f"{code:8s} n={n} cores={cores} steps={args.steps} round {rnd + 1} ...", flush=True)
            try:
                if code == "demcal":
                    r = run_demcal(work / "scene.npz", args.steps, cores, work)
                    median_overlap = median_overlap or r["median_overlap_mm"] * 1e-3
                else:
                    wd = work / f"{code}_{cores}_{rnd + 1}"
                    wd.mkdir()
                    shutil.copy(work / "data.lmp", wd / "data.lmp")
                    if code == "liggghts":
                        deck = liggghts_deck(scene, args.steps)
                    else:
                        # LAMMPS' sds rolling spring is constant: k_roll = k_t at demcal's median
                        # overlap (k_r = k_roll R*^2, the Iwashita k_t R*^2 of a typical contact).
                        k_roll = k_t_at(median_overlap or 1e-4)
                        deck = lammps_deck(scene, args.steps, k_roll)
                    r = run_peer(exes[code], deck, cores, wd)
            except RuntimeError as e:
                print(f"  failed: {e}", flush=True)
                continue
            r.update(code=code, n=n, cores=cores, steps=args.steps)
            r["psteps_per_s_core"] = n * args.steps / r["loop_s"] / cores
            prev = best.get((code, cores))
            r["loop_s_rounds"] = (prev["loop_s_rounds"] if prev else []) + [r["loop_s"]]
            if prev is None or r["loop_s"] < prev["loop_s"]:
                best[(code, cores)] = r
            else:
                prev["loop_s_rounds"] = r["loop_s_rounds"]
            print(f"  loop {r['loop_s']:.1f} s, {r['psteps_per_s_core'] / 1e6:.3f} M particle-steps/s/core, "
                  f"KE {r['kinetic_energy_J']:.3e} J, Z {r['coordination']:.3f}, max overlap {r['max_overlap_mm']:.4f} mm "
                  f"(99.9 % quantile {r['p999_overlap_mm']:.4f} mm)", flush=True)
        rows.extend(best[(code, cores)] for code in args.codes for cores in args.cores if (code, cores) in best)
    report(rows, args)


def _ratio(a: float, b: float) -> str:
    """a/b to three decimals, or "n/a" when b is zero (a short run whose bed has no contacts yet)."""
    return f"{a / b:.3f}" if b else "n/a"


def report(rows: list[dict], args: argparse.Namespace) -> None:
    by = {(r["code"], r["n"], r["cores"]): r for r in rows}
    lines = ["| n | cores | code | loop s | M p-steps/s/core | demcal / code | KE J | Z | max overlap mm | 99.9 % overlap mm |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ours = by.get(("demcal", r["n"], r["cores"]))
        ratio = f"{ours['psteps_per_s_core'] / r['psteps_per_s_core']:.2f}" if ours and r["code"] != "demcal" else "—"
        lines.append(f"| {r['n']} | {r['cores']} | {r['code']} | {r['loop_s']:.1f} | {r['psteps_per_s_core'] / 1e6:.3f} | {ratio} | "
                     f"{r['kinetic_energy_J']:.3e} | {r['coordination']:.3f} | {r['max_overlap_mm']:.4f} | {r['p999_overlap_mm']:.4f} |")
    extra = []
    if getattr(args, "repeat", 1) > 1:
        extra.append(f"loop s of each round ({args.repeat} rounds, each running every code and core count once; the table takes the fastest): "
                     + "; ".join(f"{r['code']} n = {r['n']} {r['cores']}c " + " / ".join(f"{t:.1f}" for t in r["loop_s_rounds"]) for r in rows))
    for n in args.n:
        one, two = by.get(("demcal", n, 1)), by.get(("demcal", n, 2))
        if one and two:
            extra.append(f"demcal speed-up 1 → 2 threads at n = {n}: {one['loop_s'] / two['loop_s']:.2f}×")
        if one:
            extra.append(f"demcal memory at n = {n}: {one['memory_bytes'] / n:.0f} bytes per particle "
                         f"(particles, neighbour list, contacts and their histories; {one['contacts']} contacts)")
        for cores in args.cores:
            r = by.get(("demcal", n, cores))
            if r and "timings" in r:
                t = r["timings"]
                parts = ", ".join(f"{k} {100 * t[k] / t['total']:.0f} %" for k in ("pairs", "reduce", "neighbor", "walls", "integrate", "other"))
                extra.append(f"demcal time by phase at n = {n}, {cores} thread(s): {parts} ({r['neighbor_builds']} list builds)")
        if one and "memory_by_part" in one:
            extra.append(f"demcal memory by part at n = {n} (bytes per particle): "
                         + ", ".join(f"{k} {v / n:.0f}" for k, v in one["memory_by_part"].items()))
        for r in (x for x in rows if x["n"] == n and x.get("ke_top_share", 0.0) > 0.5):
            extra.append(f"{r['code']} at n = {n}, {r['cores']} core(s): {100 * r['ke_top_share']:.1f} % of the final KE is one sphere "
                         f"(spinning at {r['ke_top_spin_rad_s']:.0f} rad/s)")
        lg = by.get(("liggghts", n, 1))
        if one and lg:
            extra.append(f"cross-check at n = {n}: coordination demcal/LIGGGHTS {_ratio(one['coordination'], lg['coordination'])}, "
                         f"max overlap demcal/LIGGGHTS {_ratio(one['max_overlap_mm'], lg['max_overlap_mm'])}, "
                         f"99.9 % quantile of the overlaps demcal/LIGGGHTS {_ratio(one['p999_overlap_mm'], lg['p999_overlap_mm'])}")
        lm = by.get(("lammps", n, 1))
        if lg and lm:
            extra.append(f"the peers against each other at n = {n}: max overlap LAMMPS/LIGGGHTS {_ratio(lm['max_overlap_mm'], lg['max_overlap_mm'])}, "
                         f"99.9 % quantile LAMMPS/LIGGGHTS {_ratio(lm['p999_overlap_mm'], lg['p999_overlap_mm'])}")
    text = "\n".join(lines + [""] + extra)
    print("\n" + text)
    (args.out / "peers.md").write_text(text + "\n")
    (args.out / "peers.json").write_text(json.dumps(rows, indent=1, default=str))


if __name__ == "__main__":
    main()
