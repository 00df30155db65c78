"""Nothing lost under faults (issue 27): checksummed checkpoints, no Rust panic reaching Python,
walls checked against particles like particles against walls, truncated STL refused, resource
limits, and the messages a user acts on. Each test failed before its fix."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import numpy as np
import pytest

import demcal


def bed(n_side: int = 4, dt: float = 2e-5) -> tuple[demcal.Simulation, int]:
    """A small settled-ish bed on a floor: n_side² spheres of 5 mm on a grid just above z = 0."""
    sim = demcal.Simulation(dt, threads=1)
    m = sim.add_material(density=2500.0, youngs_modulus=5e6, poisson_ratio=0.25)
    sim.set_interaction(m, m, restitution=0.5, sliding_friction=0.5, rolling=demcal.rolling.model("C-modified", mu_r=0.1))
    sim.add_plane((0, 0, 0), (0, 0, 1), material=m)
    g = np.arange(n_side) * 0.011
    x, y = np.meshgrid(g, g)
    pos = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, 0.0051)])
    sim.add_particles(pos, np.full(len(pos), 0.005), material=m)
    sim.step(200)
    return sim, m


# ---------------------------------------------------------------- checkpoints

def test_every_flipped_byte_of_a_checkpoint_is_a_checkpoint_error(tmp_path):
    sim, _ = bed(3)
    path = tmp_path / "bed.ckpt"
    sim.save(path)
    good = path.read_bytes()
    rng = np.random.default_rng(0)
    picks = sorted(set(range(0, 64)) | set(rng.choice(len(good), size=min(400, len(good)), replace=False).tolist()))
    for k in picks:
        b = bytearray(good)
        b[k] ^= 0xFF
        path.write_bytes(bytes(b))
        with pytest.raises(demcal.CheckpointError) as e:
            demcal.Simulation.load(path)
        assert str(path) in str(e.value), e.value
    path.write_bytes(good)
    demcal.Simulation.load(path).step(10)  # the intact file still loads and runs


def test_a_save_never_touches_a_users_tmp_file_and_concurrent_saves_leave_one_whole(tmp_path):
    sim, _ = bed(3)
    path = tmp_path / "state.ckpt"
    mine = tmp_path / "state.ckpt.tmp"
    mine.write_text("my notes")
    sim.save(path)
    assert mine.read_text() == "my notes"
    others = [bed(3)[0] for _ in range(3)]
    for s in others:
        s.step(17)
    errors: list[BaseException] = []

    def save(s: demcal.Simulation) -> None:
        try:
            for _ in range(20):
                s.save(path)
        except BaseException as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=save, args=(s,)) for s in others]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    loaded = demcal.Simulation.load(path)
    assert any(np.array_equal(loaded.positions, s.positions) for s in others)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["state.ckpt", "state.ckpt.tmp"], "scratch files left behind"


# ---------------------------------------------------------------- panics, busy

def test_a_panic_in_the_engine_is_an_engine_fault_and_the_simulation_refuses_to_go_on(tmp_path):
    sim, _ = bed(3)
    sim.save(tmp_path / "before.ckpt")
    before = sim.positions.copy()
    with pytest.raises(demcal.EngineFault, match="internal error in the engine") as e:
        sim._inject_fault()
    assert isinstance(e.value, demcal.DemError) and isinstance(e.value, Exception)
    for call in (lambda: sim.step(1), lambda: sim.save(tmp_path / "after.ckpt"), lambda: sim.run(0.001),
                 lambda: sim.add_particles([[1, 1, 1]], [0.005], material=0)):
        with pytest.raises(demcal.EngineFault, match="refuses further steps"):
            call()
    assert not (tmp_path / "after.ckpt").exists()
    np.testing.assert_array_equal(sim.positions, before)  # still readable
    demcal.Simulation.load(tmp_path / "before.ckpt").step(5)


def test_a_second_thread_is_told_the_simulation_is_busy():
    sim, _ = bed(6)
    done = threading.Event()

    def run() -> None:
        sim.step(40_000)
        done.set()

    t = threading.Thread(target=run)
    t.start()
    busy = None
    while not done.is_set() and busy is None:
        try:
            sim.positions
        except demcal.SimulationBusy as e:
            busy = e
    t.join()
    assert busy is not None, "the run ended before a second call could be tried"
    assert "busy" in str(busy) and "another thread" in str(busy)
    assert sim.steps == 40_200  # the run was not disturbed


# ---------------------------------------------------------------- walls over particles

@pytest.mark.parametrize("add, what", [
    (lambda s, m: s.add_plane((0, 0, 0.008), (0, 0, -1), material=m), "plane"),
    (lambda s, m: s.add_mesh([[-1, -1, 0.0051], [1, -1, 0.0051], [0, 1, 0.0051]], [[0, 1, 2]], material=m), "mesh"),
    (lambda s, m: s.add_box((-0.1, -0.1, -0.1), (0.1, 0.1, 0.1), material=m, inside=False), "box"),
])
def test_a_wall_over_particles_is_refused_naming_the_particle(add, what):
    sim, m = bed(3)
    before = sim.n_walls
    with pytest.raises(demcal.ParameterError, match=f"new {what} 1: overlaps particle 0 by") as e:
        add(sim, m)
    assert e.value.parameter == "wall" and "max_overlap" in str(e.value)
    assert sim.n_walls == before
    sim.step(200)
    assert np.abs(sim.velocities).max() < 1.0  # nothing was launched


def test_a_wall_over_particles_is_accepted_with_max_overlap_inf_and_clear_walls_always():
    sim, m = bed(3)
    sim.add_plane((0, 0, 0.5), (0, 0, -1), material=m)  # a lid well above: fine
    sim.add_box((-1, -1, -0.5), (1, 1, 1), material=m)  # a container around them: fine
    sim.add_plane((0, 0, 0.008), (0, 0, -1), material=m, max_overlap=math.inf)
    assert sim.n_walls == 4


def test_the_draw_down_adds_its_walls_and_runs():
    from demcal.scenes import DrawDown

    # The rig's walls (the flap among them) are checked against the bed like any wall.
    res = DrawDown(scale=0.3, n_particles=300, t_max=4.0, settle_time=0.4, convention="per-radius", seed=1, threads=1).run(progress=False)
    assert res.m_dd_kg > 0 and res.n_particles == 300


# ---------------------------------------------------------------- STL

def test_a_truncated_ascii_stl_is_refused_naming_the_line(tmp_path):
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    from demcal._core import write_stl

    write_stl(tmp_path / "p.stl", v, np.array([[0, 1, 2], [1, 3, 2]]), binary=False)
    text = (tmp_path / "p.stl").read_text()
    sim = demcal.Simulation(1e-5)
    m = sim.add_material(density=1.0, youngs_modulus=1e7, poisson_ratio=0.2)
    refused = 0
    for cut in range(len("solid"), text.rindex("endsolid") + len("endsolid"), 7):
        (tmp_path / "cut.stl").write_text(text[:cut])
        with pytest.raises(demcal.GeometryError, match="truncated|line "):
            sim.add_stl(tmp_path / "cut.stl", material=m)
        refused += 1
    assert refused > 20 and sim.n_walls == 0
    sim.add_stl(tmp_path / "p.stl", material=m)
    assert sim.n_walls == 1


# ---------------------------------------------------------------- resource limits

def test_absurd_thread_counts_and_radii_are_refused():
    with pytest.raises(demcal.ParameterError, match=r"threads = 1000000: must be at most \d+ \(4 × the \d+ cores"):
        demcal.Simulation(1e-5, threads=10**6)
    sim = demcal.Simulation(1e-5)
    m = sim.add_material(density=1.0, youngs_modulus=1e7, poisson_ratio=0.2)
    with pytest.raises(demcal.ParameterError, match=r"radii = 1e-100 \(row 0\): must be at least 1e-9 m"):
        sim.add_particles([[0, 0, 0]], [1e-100], material=m)
    with pytest.raises(demcal.ParameterError, match=r"radii = from 1e-7 to 5e-1 m: span a ratio of 5.000e6, above 1e6"):
        sim.add_particles([[0, 0, 0], [1, 0, 0]], [1e-7, 0.5], material=m)
    assert sim.n_particles == 0


def test_a_bad_value_in_a_large_batch_names_its_row():
    sim = demcal.Simulation(1e-5)
    m = sim.add_material(density=1.0, youngs_modulus=1e7, poisson_ratio=0.2)
    pos = np.column_stack([np.arange(1000) * 0.1, np.zeros(1000), np.zeros(1000)])
    r = np.full(1000, 0.01)
    r[537] = -1.0
    with pytest.raises(demcal.ParameterError, match=r"radii = -1 \(row 537\)"):
        sim.add_particles(pos, r, material=m)
    pos[537, 2] = math.nan
    with pytest.raises(demcal.ParameterError, match=r"positions = .*\(row 537\)"):
        sim.add_particles(pos, np.full(1000, 0.01), material=m)


@pytest.mark.skipif(sys.platform != "linux", reason="RLIMIT_AS")
def test_an_allocation_that_cannot_be_had_is_a_memory_error_not_an_abort(tmp_path):
    script = textwrap.dedent("""
        import resource, numpy as np, demcal
        resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))
        sim = demcal.Simulation(1e-5, threads=1)
        m = sim.add_material(density=1.0, youngs_modulus=1e7, poisson_ratio=0.2)
        n = 10**8
        pos = np.broadcast_to(np.zeros(3), (n, 3))   # views: no memory of their own
        r = np.broadcast_to(np.array(0.01), (n,))
        try:
            sim.add_particles(pos, r, material=m)
        except MemoryError as e:
            print("MemoryError:", e)
        sim.add_particles([[0, 0, 0]], [0.01], material=m)
        print("still usable:", sim.n_particles)
    """)
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, (p.returncode, p.stderr[-2000:])
    assert "MemoryError: out of memory:" in p.stdout and "still usable: 1" in p.stdout, p.stdout


@pytest.mark.skipif(sys.platform != "linux", reason="RLIMIT_AS")
def test_contacts_that_cannot_be_had_are_a_memory_error_and_the_state_is_kept():
    """60 000 spheres heaped on one point (max_overlap=inf) would need ~1.8e9 neighbour pairs:
    under a 3 GiB cap the first step's neighbour search is refused with MemoryError, and the
    simulation keeps its state and takes the next call."""
    script = textwrap.dedent("""
        import resource, numpy as np, demcal
        resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))
        sim = demcal.Simulation(1e-5, threads=1)
        m = sim.add_material(density=2500.0, youngs_modulus=1e7, poisson_ratio=0.2)
        sim.set_interaction(m, m, restitution=0.5, sliding_friction=0.5)
        n = 60_000
        rng = np.random.default_rng(0)
        pos = rng.uniform(-1e-4, 1e-4, (n, 3))
        sim.add_particles(pos, np.full(n, 0.01), material=m, max_overlap=float("inf"))
        try:
            sim.step(1)
        except MemoryError as e:
            print("MemoryError:", e)
        print("steps:", sim.steps, "same:", bool(np.array_equal(sim.positions, pos)))
    """)
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, (p.returncode, p.stderr[-2000:])
    assert "MemoryError: out of memory: the neighbour search of 60000 particles" in p.stdout, p.stdout
    assert "steps: 0 same: True" in p.stdout, p.stdout


# ---------------------------------------------------------------- messages

def test_energy_without_tracking_names_the_python_switch():
    sim, _ = bed(2)
    with pytest.raises(demcal.ParameterError, match=r"set sim.track_energy = True") as e:
        sim.energy()
    assert "set_energy_tracking" not in str(e.value)


def test_an_overflowing_mesh_is_not_called_degenerate():
    sim = demcal.Simulation(1e-5)
    m = sim.add_material(density=1.0, youngs_modulus=1e7, poisson_ratio=0.2)
    with pytest.raises(demcal.GeometryError, match="overflow") as e:
        sim.add_mesh([[0, 0, 0], [1e200, 0, 0], [0, 1e200, 0]], [[0, 1, 2]], material=m)
    assert "degenerate" not in str(e.value)


def test_time_step_warnings_round_their_numbers():
    import warnings

    sim = demcal.Simulation(1e-2)
    m = sim.add_material(density=2500.0, youngs_modulus=5e9, poisson_ratio=0.25)
    sim.set_interaction(m, m, restitution=0.5, sliding_friction=0.5)
    sim.add_particles([[0, 0, 0.1], [0, 0, 0.2]], [1e-5, 1e-5], material=m)
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        try:
            sim.step(1)
        except demcal.DemError:
            pass
    msgs = [str(w.message) for w in got if issubclass(w.category, demcal.TimeStepWarning)]
    assert msgs, "no time-step warning"
    longest = max(len(tok) for tok in msgs[0].split())
    assert longest < 20, f"a number of {longest} characters in: {msgs[0]}"
