"""Calibration: config checks, the search on a known answer, nothing lost and nothing repeated on
resume, failures recorded, the grid strategy, the CLI, and a real DEM calibration on a Dask
LocalCluster with two workers."""

from __future__ import annotations

import csv
import math
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

import demcal
from demcal.calibrate import calibrate, load_config, misfit, within
from demcal.errors import ParameterError

sys.path.insert(0, str(Path(__file__).parent))
import calib_toy  # noqa: E402

TRUTH = {"mu_r": 0.0012, "mu_s": 0.6}
#: The seed's lab scatter (Table 3: sd of beta 1.0 deg, phi 1.1 deg, m 0.4 kg, mdot 0.5 kg/s),
#: with m_DD's widened to 1 % of the toy's larger mass.
STD = {"beta_dd_deg": 1.0, "phi_dd_deg": 1.1, "m_dd_kg": 0.45, "mdot_dd_kg_s": 0.5}


def toy_config(**over):
    truth = calib_toy.drawdown_like(**TRUTH)
    cfg = {
        "scene": "calib_toy:drawdown_like",
        "scene_options": {},
        "parameters": {"mu_r": {"min": 0.0, "max": 0.002, "resolution": 0.0001}, "mu_s": {"min": 0.3, "max": 1.0, "resolution": 0.05}},
        "targets": {k: {"mean": truth[k], "std": STD[k]} for k in STD},
        "budget": 15,
        "replicates": 0,
        "seed": 3,
        "executor": {"kind": "local", "workers": 2},
    }
    cfg.update(over)
    return cfg


def rows(out: Path) -> list[dict]:
    with open(out / "trials.csv", newline="") as f:
        return list(csv.DictReader(f))


# ---------------------------------------------------------------- config

@pytest.mark.parametrize("edit, key", [
    (lambda c: c.update(scene="chute"), "scene"),
    (lambda c: c.update(budgett=3), "budgett"),
    (lambda c: c["parameters"].update(mu_x={"min": 0, "max": 1, "resolution": 0.1}), "parameters.mu_x"),
    (lambda c: c["parameters"]["mu_r"].update(max=-1.0), "parameters.mu_r.max"),
    (lambda c: c["parameters"]["mu_s"].update(resolution=0.0), "parameters.mu_s.resolution"),
    (lambda c: c["targets"]["beta_dd_deg"].update(std=-1.0), "targets.beta_dd_deg.std"),
    (lambda c: c["targets"].update(angle_deg={"mean": 30, "std": 1}), "targets.angle_deg"),
    (lambda c: c.update(executor={"kind": "slurm"}), "executor.kind"),
    (lambda c: c.update(budget=0), "budget"),
    (lambda c: c["scene_options"].update(scael=0.4), "scene_options.scael"),
    (lambda c: c["targets"]["m_dd_kg"].pop("mean"), "targets.m_dd_kg.mean"),
])
def test_invalid_configs_are_refused_naming_the_key(edit, key):
    cfg = toy_config(scene="drawdown", scene_options={"quick": True})
    edit(cfg)
    with pytest.raises(ParameterError) as e:
        load_config(cfg)
    assert e.value.parameter == key, str(e.value)


def test_the_issue_example_config_is_valid(tmp_path):
    text = """
scene: drawdown            # or heap
scene_options: {quick: true}   # any keyword of the scene
parameters:
  mu_r: {min: 0.0, max: 0.002, resolution: 0.0001}
  mu_s: {min: 0.3, max: 1.0, resolution: 0.05}
targets:                   # keys are the criteria.json names
  beta_dd_deg: {mean: 28.5, std: 1.0}
  phi_dd_deg: {mean: 35.5, std: 1.1}
  m_dd_kg: {mean: 57.1, std: 0.4, weight: 1.0}
  mdot_dd_kg_s: {mean: 3.5, std: 0.5}
budget: 24                 # DEM runs at most
seed: 3
executor: {kind: local, workers: 2}   # or {kind: dask, address: "tcp://host:8786"}
"""
    (tmp_path / "c.yaml").write_text(text)
    cfg = load_config(tmp_path / "c.yaml")
    assert cfg.names == ["mu_r", "mu_s"] and cfg.budget == 24 and cfg.seed == 3 and cfg.scene_options == {"quick": True}
    assert [t.name for t in cfg.targets] == ["beta_dd_deg", "phi_dd_deg", "m_dd_kg", "mdot_dd_kg_s"]


def test_misfit_and_within():
    cfg = load_config(toy_config())
    at = {t.name: t.mean + 0.9 * t.std for t in cfg.targets}
    assert within(at, cfg.targets) and misfit(at, cfg.targets) == pytest.approx(0.81)
    at["m_dd_kg"] += 0.2 * cfg.targets[2].std
    assert not within(at, cfg.targets)


# ---------------------------------------------------------------- search

def test_gp_search_recovers_a_known_answer_in_at_most_15_runs(tmp_path):
    with ThreadPoolExecutor(2) as ex:
        res = calibrate(toy_config(), tmp_path, executor=ex, progress=False)
    assert res.within_scatter, res.table()
    assert res.runs_to_within is not None and res.runs_to_within <= 15
    # The truth lies in the acceptable region the surrogate reports.
    ext = res.acceptable_region["extent"]
    for k, v in TRUTH.items():
        assert ext[k][0] - 1e-12 <= v <= ext[k][1] + 1e-12, (k, v, ext)
    assert abs(res.best_params["mu_r"] - TRUTH["mu_r"]) <= 0.0004
    assert abs(res.best_params["mu_s"] - TRUTH["mu_s"]) <= 0.15
    for f in ("trials.csv", "best.json", "acceptable_region.csv", "criteria_vs_parameters.png", "misfit_map.png", "convergence.png"):
        assert (tmp_path / f).exists(), f
    best = json.loads((tmp_path / "best.json").read_text())
    assert best["best_params"] == res.best_params


def test_grid_strategy_walks_the_seed_steps(tmp_path):
    cfg = toy_config(strategy="grid", start={"mu_r": 0.0005, "mu_s": 0.8}, budget=40)
    with ThreadPoolExecutor(2) as ex:
        res = calibrate(cfg, tmp_path, executor=ex, progress=False)
    r = rows(tmp_path)
    # Every step is one resolution from the centre it was taken from: 0.0001 in mu_r, 0.05 in mu_s.
    pts = {(float(x["mu_r"]), float(x["mu_s"])) for x in r}
    assert (0.0005, 0.8) in pts
    for a, b in pts:
        assert abs(round(a / 0.0001) * 0.0001 - a) < 1e-12 and abs(round(b / 0.05) * 0.05 - b) < 1e-9
    assert res.best_misfit < misfit(calib_toy.drawdown_like(mu_r=0.0005, mu_s=0.8), load_config(cfg).targets)


def test_failed_runs_are_recorded_and_the_search_goes_on(tmp_path):
    cfg = toy_config(scene_options={"fail_above": 0.0016}, budget=10)
    with ThreadPoolExecutor(2) as ex:
        res = calibrate(cfg, tmp_path, executor=ex, progress=False)
    r = rows(tmp_path)
    failed = [x for x in r if x["status"] == "failed"]
    assert all("toy failure" in x["error"] for x in failed)
    assert all(float(x["mu_r"]) > 0.0016 for x in failed)
    assert res.runs == len(r) and any(x["status"] == "ok" for x in r)


def test_interrupted_calibration_resumes_without_repeating_a_run(tmp_path):
    cfg = toy_config(budget=10, replicates=2)
    seen = []

    def stop_after_four(t):
        seen.append(t)
        if len(seen) == 4:
            raise KeyboardInterrupt

    with ThreadPoolExecutor(1) as ex, pytest.raises(KeyboardInterrupt):
        calibrate(cfg, tmp_path, executor=ex, progress=False, on_trial=stop_after_four)
    assert len(rows(tmp_path)) == 4
    with ThreadPoolExecutor(2) as ex:
        res = calibrate(cfg, tmp_path, executor=ex, progress=False)
    r = rows(tmp_path)
    keys = [(x["mu_r"], x["mu_s"], x["seed"]) for x in r]
    assert len(keys) == len(set(keys)), "a finished run was repeated"
    assert [x["trial"] for x in r[:4]] == [str(t.trial) for t in seen]
    assert len(r) <= 10 and res.runs == len(r)
    reps = [x for x in r if x["kind"] == "replicate"]
    assert len(reps) == 2 and {x["seed"] for x in reps} == {"4", "5"}


def test_replicates_give_a_noise_estimate(tmp_path):
    cfg = toy_config(scene_options={"noise": 0.5}, budget=12, replicates=3)
    with ThreadPoolExecutor(2) as ex:
        res = calibrate(cfg, tmp_path, executor=ex, progress=False)
    assert set(res.noise) == set(STD)
    assert 0.05 < res.noise["beta_dd_deg"] < 2.0


def test_the_noise_is_measured_early_and_pooled():
    from demcal.calibrate.search import noise_estimate
    from demcal.calibrate.trials import Trial

    cfg = load_config(toy_config(budget=16))
    assert cfg.noise_replicates == 3  # the default when the budget leaves room
    assert load_config(toy_config(budget=8)).noise_replicates == 0
    with pytest.raises(ParameterError) as e:
        load_config(toy_config(budget=8, noise_replicates=6, replicates=2))
    assert e.value.parameter == "noise_replicates"
    # Two points, replicated: the pooled sd over both groups, with 1 + 2 degrees of freedom.
    a = [Trial(k, "replicate", k, "ok", 1.0, {"mu_r": 0.001, "mu_s": 0.5}, {"m_dd_kg": v}) for k, v in enumerate([10.0, 12.0])]
    b = [Trial(k, "replicate", k, "ok", 1.0, {"mu_r": 0.0, "mu_s": 0.5}, {"m_dd_kg": v}) for k, v in enumerate([1.0, 2.0, 3.0])]
    sd, dof = noise_estimate(a + b, [t for t in cfg.targets if t.name == "m_dd_kg"], cfg.names)["m_dd_kg"]
    assert dof == 3 and sd == pytest.approx(math.sqrt((2.0 + 2.0) / 3))


def test_a_criterion_no_run_measured_reliably_is_left_out_of_the_surrogate():
    # e.g. beta_DD geometry-bound in every run of a small rig: the search goes on the others.
    import numpy as np

    from demcal.calibrate.search import Surrogate, propose

    cfg = load_config(toy_config())
    x = np.array([[0.0005, 0.5], [0.001, 0.7], [0.0015, 0.9], [0.0, 0.4], [0.002, 0.3]])
    y = np.array([[calib_toy.drawdown_like(*p)[t.name] for t in cfg.targets] for p in x])
    y[:, 0] = np.nan
    model = Surrogate(cfg, x, y)
    mu, sd = model.predict(x)
    assert np.all(mu[:, 0] == cfg.targets[0].mean) and np.all(sd[:, 0] == 0.0)
    assert list(model.modelled()) == [False, True, True, True]
    assert len(propose(cfg, x, y, 1.0, set(), 2)) == 2


def _region_hits(seed: int, tmp_path: Path) -> tuple[bool, float]:
    """A calibration of the toy with packing noise 0.5 (0.05 on the flow rate) against targets made
    from another packing at the truth: whether the reported region holds the truth, and its share
    of the parameter grid."""
    noise = 0.5
    truth = calib_toy.drawdown_like(**TRUTH, seed=1000 + seed, noise=noise)
    cfg = toy_config(scene_options={"noise": noise}, budget=16, seed=seed)
    cfg["targets"] = {k: {"mean": truth[k], "std": STD[k]} for k in STD}
    with ThreadPoolExecutor(2) as ex:
        res = calibrate(cfg, tmp_path / f"s{seed}", executor=ex, progress=False)
    with open(tmp_path / f"s{seed}" / "acceptable_region.csv", newline="") as f:
        pts = {(round(float(r["mu_r"]), 9), round(float(r["mu_s"]), 9)) for r in csv.DictReader(f)}
    return (TRUTH["mu_r"], TRUTH["mu_s"]) in pts, res.acceptable_region["fraction"]


def test_the_acceptable_region_holds_the_truth_under_packing_noise(tmp_path):
    # Three seeds here; ten in the slow test below.
    for seed in range(3):
        hit, frac = _region_hits(seed, tmp_path)
        assert hit and frac <= 0.25, (seed, hit, frac)


@pytest.mark.slow
def test_the_acceptable_region_holds_the_truth_in_nine_of_ten_seeds(tmp_path):
    got = [_region_hits(seed, tmp_path) for seed in range(10)]
    # Measured: the truth inside in 10 of 10, the region 11-21 % of the box (median 15 %).
    assert sum(h for h, _ in got) >= 9, got
    assert sum(f <= 0.2 for _, f in got) >= 9 and max(f for _, f in got) <= 0.25, got


def test_a_trial_table_of_another_calibration_is_refused(tmp_path):
    with ThreadPoolExecutor(1) as ex:
        calibrate(toy_config(budget=2, replicates=0), tmp_path, executor=ex, progress=False)
        other = toy_config(budget=2, replicates=0)
        other["parameters"].pop("mu_s")
        with pytest.raises(ParameterError, match="another config"):
            calibrate(other, tmp_path, executor=ex, progress=False)


# ---------------------------------------------------------------- real DEM, executors, CLI

# The per-radius reading: with mu_r up to 0.002 as a length (0.3 of a radius) these 300 spheres
# barely flow and the flow-rate target has no steady part to fit.
TINY = {"scale": 0.3, "n_particles": 300, "t_max": 4.0, "settle_time": 0.4, "convention": "per-radius"}


def tiny_dem_config(executor):
    return {
        "scene": "drawdown",
        "scene_options": TINY,
        "parameters": {"mu_r": {"min": 0.0, "max": 0.002, "resolution": 0.0005}, "mu_s": {"min": 0.4, "max": 0.9, "resolution": 0.1}},
        "targets": {"m_dd_kg": {"mean": 3.0, "std": 0.5}, "mdot_dd_kg_s": {"mean": 20.0, "std": 5.0}},
        "budget": 4,
        "replicates": 0,
        "seed": 1,
        "executor": executor,
    }


def test_tiny_dem_calibration_on_a_dask_local_cluster(tmp_path):
    pytest.importorskip("distributed")
    res = calibrate(tiny_dem_config({"kind": "dask", "workers": 2}), tmp_path, progress=False)
    r = rows(tmp_path)
    assert len(r) == 4 and all(x["status"] == "ok" for x in r), [x["error"] for x in r]
    for x in r:
        assert 0.0 < float(x["m_dd_kg"]) and float(x["mdot_dd_kg_s"]) > 0.0
    assert res.runs == 4 and (tmp_path / "best.json").exists()


def test_cli_calibrate_runs_and_resumes(tmp_path):
    cfg = tiny_dem_config({"kind": "local", "workers": 2})
    cfg["budget"] = 2
    import yaml

    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    cmd = [sys.executable, "-m", "demcal.cli", "calibrate", "--config", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "o")]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert "best parameters" in p.stdout
    assert len(rows(tmp_path / "o")) == 2
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)  # nothing left to run
    assert p.returncode == 0, p.stderr
    assert len(rows(tmp_path / "o")) == 2


def test_cli_refuses_a_bad_config_before_running(tmp_path):
    (tmp_path / "c.yaml").write_text("scene: drawdown\nparameters: {mu_q: {min: 0, max: 1, resolution: 0.1}}\ntargets: {m_dd_kg: {mean: 1, std: 1}}\n")
    p = subprocess.run([sys.executable, "-m", "demcal.cli", "calibrate", "--config", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "parameters.mu_q" in p.stderr
    assert not (tmp_path / "o").exists()
    assert demcal  # the package imports


@pytest.mark.parametrize("name", ["seed_table3.yaml", "quick_drawdown.yaml"])
def test_the_documented_example_configs_are_valid(name):
    cfg = load_config(Path(__file__).parent.parent / "docs" / "examples" / name)
    assert cfg.scene == "drawdown" and cfg.names == ["mu_r", "mu_s"] and len(cfg.targets) == 4


# ---------------------------------------------------------------- nothing mixed, nothing lost

def _small(**over):
    """A calibration of four design points with a noisy toy (ms per run)."""
    cfg = toy_config(budget=4, replicates=0, noise_replicates=0, scene_options={"noise": 0.1})
    cfg.update(over)
    return cfg


@pytest.mark.parametrize("edit, change", [
    (lambda c: c["scene_options"].update(noise=0.2), "scene_options.noise 0.1 → 0.2"),
    (lambda c: c["parameters"]["mu_r"].update(max=0.003), "parameters.mu_r.max 0.002 → 0.003"),
    (lambda c: c["parameters"]["mu_s"].update(resolution=0.1), "parameters.mu_s.resolution 0.05 → 0.1"),
    (lambda c: c.update(seed=4), "seed 3 → 4"),
])
def test_resuming_with_a_config_that_changes_runs_is_refused_naming_the_change(tmp_path, edit, change):
    with ThreadPoolExecutor(2) as ex:
        calibrate(_small(), tmp_path, executor=ex, progress=False)
    before = (tmp_path / "trials.csv").read_bytes(), (tmp_path / "config.json").read_bytes()
    other = _small()
    edit(other)
    with ThreadPoolExecutor(2) as ex, pytest.raises(ParameterError) as e:
        calibrate(other, tmp_path, executor=ex, progress=False)
    msg = str(e.value)
    assert e.value.parameter == "out" and change in msg and "--new" in msg and "\n" not in msg, msg
    assert ((tmp_path / "trials.csv").read_bytes(), (tmp_path / "config.json").read_bytes()) == before


def test_a_new_results_format_is_not_mixed_with_old_runs(tmp_path, monkeypatch):
    with ThreadPoolExecutor(2) as ex:
        calibrate(_small(), tmp_path, executor=ex, progress=False)
    import demcal.fingerprint

    old = demcal.fingerprint.RESULTS_FORMAT
    monkeypatch.setattr(demcal.fingerprint, "RESULTS_FORMAT", old + 1)
    with ThreadPoolExecutor(2) as ex, pytest.raises(ParameterError, match=rf"results\.results_format {old} → {old + 1}"):
        calibrate(_small(), tmp_path, executor=ex, progress=False)


def test_new_starts_a_fresh_table_beside_the_old_one_and_resumes_it(tmp_path):
    out = tmp_path / "cal"
    with ThreadPoolExecutor(2) as ex:
        calibrate(_small(), out, executor=ex, progress=False)
        old = (out / "trials.csv").read_bytes()
        other = _small(seed=5)
        res = calibrate(other, out, executor=ex, progress=False, new=True)
        fresh = Path(res.out)
        assert fresh.parent == tmp_path and fresh.name.startswith("cal-") and fresh != out
        assert (out / "trials.csv").read_bytes() == old
        assert {x["seed"] for x in rows(fresh)} == {"5"} and len(rows(fresh)) == 4
        again = calibrate(other, out, executor=ex, progress=False, new=True)  # the same fresh table, resumed
    assert Path(again.out) == fresh and len(rows(fresh)) == 4


def test_a_table_without_fingerprint_is_refused(tmp_path):
    with ThreadPoolExecutor(2) as ex:
        calibrate(_small(), tmp_path, executor=ex, progress=False)
        (tmp_path / "fingerprint.json").unlink()
        with pytest.raises(ParameterError, match="without a fingerprint.json"):
            calibrate(_small(), tmp_path, executor=ex, progress=False)


def test_targets_may_change_on_resume_and_the_report_says_so(tmp_path):
    with ThreadPoolExecutor(2) as ex:
        calibrate(_small(), tmp_path, executor=ex, progress=False)
        first = json.loads((tmp_path / "config.json").read_text())
        moved = _small(budget=6)
        moved["targets"]["beta_dd_deg"]["mean"] += 1.0
        moved["targets"].pop("mdot_dd_kg_s")
        res = calibrate(moved, tmp_path, executor=ex, progress=False)
    assert len(res.notes) == 1 and "targets.beta_dd_deg.mean" in res.notes[0] and "config.1.json" in res.notes[0], res.notes
    assert "note: the config changed on resume" in res.table()
    assert json.loads((tmp_path / "config.1.json").read_text()) == first
    assert json.loads((tmp_path / "config.json").read_text())["targets"]["beta_dd_deg"]["mean"] == first["targets"]["beta_dd_deg"]["mean"] + 1.0
    assert json.loads((tmp_path / "best.json").read_text())["notes"] == res.notes
    r = rows(tmp_path)
    assert len(r) == 6 and len({(x["mu_r"], x["mu_s"], x["seed"]) for x in r}) == 6


def test_a_torn_last_line_is_moved_aside_at_every_cut(tmp_path):
    """A crash can cut the table's last line at any byte: whatever the cut, the table reopens
    well formed with every complete row, and the fragment is in trials.csv.rejected."""
    from demcal.calibrate.trials import TrialTable

    ref = tmp_path / "ref"
    with ThreadPoolExecutor(2) as ex:
        calibrate(_small(), ref, executor=ex, progress=False)
    full = (ref / "trials.csv").read_bytes()
    head = full[: full.rstrip(b"\n").rfind(b"\n") + 1]  # all but the last row
    complete = len(rows(ref)) - 1
    names, cols = ["mu_r", "mu_s"], ["beta_dd_deg", "phi_dd_deg", "m_dd_kg", "mdot_dd_kg_s"]
    cuts = range(len(head), len(full))  # the cut keeps head and a prefix of the last row
    for cut in cuts:
        d = tmp_path / f"c{cut}"
        d.mkdir()
        (d / "trials.csv").write_bytes(full[:cut])
        if cut > len(head):
            with pytest.warns(RuntimeWarning, match="cut by a crash"):
                t = TrialTable(d / "trials.csv", names, cols)
            assert (d / "trials.csv.rejected").read_bytes().rstrip(b"\r\n") == full[len(head):cut].rstrip(b"\r\n")
        else:
            t = TrialTable(d / "trials.csv", names, cols)
        assert len(t.trials) == complete and (d / "trials.csv").read_bytes() == head
    assert len(cuts) > 100


@pytest.mark.parametrize("fraction", [0.05, 0.3, 0.6, 0.97, 0.999])
def test_a_calibration_resumes_after_a_torn_last_line_without_losing_or_duplicating_a_run(tmp_path, fraction):
    ref = tmp_path / "ref"
    with ThreadPoolExecutor(2) as ex:
        calibrate(_small(), ref, executor=ex, progress=False)
    full = (ref / "trials.csv").read_bytes()
    head = full[: full.rstrip(b"\n").rfind(b"\n") + 1]
    cut = len(head) + max(1, int(fraction * (len(full) - len(head))))
    out = tmp_path / "out"
    out.mkdir()
    for name in ("fingerprint.json", "config.json"):
        (out / name).write_bytes((ref / name).read_bytes())
    (out / "trials.csv").write_bytes(full[:cut])
    with ThreadPoolExecutor(2) as ex, pytest.warns(RuntimeWarning, match="moved to"):
        res = calibrate(_small(), out, executor=ex, progress=False)
    r, want = rows(out), rows(ref)
    assert [(x["mu_r"], x["mu_s"], x["seed"]) for x in r] == [(x["mu_r"], x["mu_s"], x["seed"]) for x in want]
    assert all(x["beta_dd_deg"] == y["beta_dd_deg"] for x, y in zip(r, want))
    assert any("trials.csv.rejected" in n for n in res.notes)


def _children(pid: int) -> list[int]:
    out = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                if int((p / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(p.name))
            except (OSError, IndexError, ValueError):
                pass
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_pool_workers_exit_when_the_calibration_is_killed(tmp_path):
    import os
    import signal
    import time
    import yaml

    cfg = toy_config(scene="calib_toy:slow", budget=4, replicates=0)
    cfg["targets"] = {k: {"mean": float(v["mean"]), "std": v["std"]} for k, v in cfg["targets"].items()}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parent)}
    p = subprocess.Popen([sys.executable, "-m", "demcal.cli", "calibrate", "--config", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "o"), "--quiet"],
                         env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        workers: list[int] = []
        for _ in range(300):  # the pool's workers start (spawned: a fresh interpreter each)
            workers = [c for c in _children(p.pid) if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()]
            if len(workers) == 2:
                break
            time.sleep(0.1)
        assert len(workers) == 2, "the pool did not start"
        time.sleep(1.0)  # the workers are running their first trial
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait()
    deadline = time.time() + 10.0
    alive = workers
    while alive and time.time() < deadline:
        time.sleep(0.1)
        alive = [w for w in workers if Path(f"/proc/{w}").exists() and b"spawn_main" in Path(f"/proc/{w}/cmdline").read_bytes()]
    assert not alive, f"orphaned workers {alive} still run 10 s after their calibration was killed"
