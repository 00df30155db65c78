"""The command line: every scene from a file and from --set, and bad input answered in one line
with exit status 2 before anything runs."""

from __future__ import annotations

import argparse
import subprocess
import sys

import numpy as np
import pytest

import demcal
from demcal.cli import _DRAWDOWN_FLAGS, _scene_options
from demcal.scenes.registry import SCENES, check_options, get_scene, scene_names


def run_cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "demcal.cli", *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize(("args", "says"), [
    (["drawdown", "--rolling", "Z"], "rolling = Z: unknown rolling model; valid: none, A, B, C, C-modified, D, E, F"),
    (["drawdown", "--scale", "0"], "scale = 0.0: must be finite and > 0"),
    (["drawdown", "--mu-s", "nan"], "mu_s = nan: must be finite"),
    (["drawdown", "--set", "youngs_modulus"], "--set 'youngs_modulus': must be key=value"),
    (["drawdown", "--set", "mur=1"], "mur = 1: is not a keyword of the drawdown scene"),
    (["drawdown", "--set", "dt=fast"], "dt = fast: must be a number"),
    (["drawdown", "--config", "/no/such/scene.yaml"], "--config /no/such/scene.yaml: no such file"),
    (["drawdown", "--vtk-every", "0"], "--vtk-every 0.0: must be > 0"),
    (["lifting-cylinder", "--set", "cylinder_radius=abc"], "cylinder_radius = abc: must be a number"),
    (["heap", "--mu-r", "-1"], "mu_r"),
])
def test_bad_input_is_one_line_and_exit_2(args, says):
    res = run_cli(*args, "--no-progress")
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2, res.stderr
    assert len(lines) == 1 and lines[0].startswith(f"demcal {args[0]}: error: "), res.stderr
    assert says in lines[0], lines[0]
    assert "Traceback" not in res.stderr


def test_out_that_is_a_file_is_refused(tmp_path):
    f = tmp_path / "a_file"
    f.write_text("x")
    res = run_cli("drawdown", "--out", str(f), "--no-progress")
    assert res.returncode == 2 and res.stderr.strip() == f"demcal drawdown: error: --out {f}: is a file, must be a folder (it is created if missing)"


def test_a_config_of_another_scene_is_refused(tmp_path):
    cfg = tmp_path / "scene.yaml"
    cfg.write_text("scene: lifting-cylinder\nn_particles: 300\n")
    res = run_cli("drawdown", "--config", str(cfg), "--no-progress")
    assert res.returncode == 2 and "scene = lifting-cylinder, but this command runs drawdown" in res.stderr


def test_lifting_cylinder_t_max_too_short_names_t_max_not_an_internal_quantity(tmp_path):
    res = run_cli("lifting-cylinder", "--t-max", "0.5", "--n-particles", "100", "--no-progress", "--out", str(tmp_path / "o"))
    assert res.returncode == 2, res.stderr
    line = res.stderr.strip()
    assert line.startswith("demcal lifting-cylinder: error: t_max = 0.5: must leave time to lift the cylinder") and "duration" not in line


def _args(**kw) -> argparse.Namespace:
    base = {dest: None for dest in _DRAWDOWN_FLAGS} | {"quick": False, "config": None, "set": []}
    return argparse.Namespace(**(base | kw))


def test_options_come_from_the_file_then_the_flags_then_set(tmp_path):
    cfg = tmp_path / "scene.yaml"
    # YAML 1.1 reads 1e7 (no dot) as a string: it is a number here.
    cfg.write_text("scene: drawdown\nyoungs_modulus: 1e7\nmu_s: 0.5\nn_particles: 400\nrig: my_rig.yaml\n")
    kw = _scene_options(_args(config=str(cfg), mu_s=0.6, set=["dt=1e-4", "fill=pour", "mu_r=0.001"]), "drawdown", _DRAWDOWN_FLAGS)
    assert kw["youngs_modulus"] == 1e7 and isinstance(kw["youngs_modulus"], float)
    assert kw["mu_s"] == 0.6, "a flag overrides the file"
    assert kw["dt"] == 1e-4 and kw["fill"] == "pour" and kw["mu_r"] == 0.001
    assert kw["n_particles"] == 400 and isinstance(kw["n_particles"], int)
    assert kw["rig"] == str((tmp_path / "my_rig.yaml").resolve()), "a rig file is found next to the config"


def test_check_options_converts_and_names_the_key():
    out = check_options("drawdown", {"youngs_modulus": "2.4e5", "n_particles": 300.0, "quick": "true", "t_open": None})
    assert out == {"youngs_modulus": 2.4e5, "n_particles": 300, "quick": True, "t_open": None}
    with pytest.raises(demcal.ParameterError) as e:
        check_options("drawdown", {"n_particles": 30.5}, where="scene_options.")
    assert e.value.parameter == "scene_options.n_particles" and "an integer" in str(e.value)
    with pytest.raises(demcal.ParameterError) as e:
        check_options("drawdown", {"mu_s": True})
    assert e.value.parameter == "mu_s"


def test_the_registry_is_the_one_list_of_scenes():
    from demcal.calibrate.config import SCENES as config_scenes
    from demcal.calibrate.config import scene_criteria

    assert config_scenes == scene_names() == ("drawdown", "lifting-cylinder", "heap")
    assert get_scene("heap") is SCENES["lifting-cylinder"], "heap is an alias"
    for name, info in SCENES.items():
        cls = info.load()
        assert scene_criteria(name) == list(cls.CRITERIA) and "quick" in info.parameters()
        assert set(cls.QUICK) <= set(info.parameters()), name


def test_state_getters_are_read_only(glass_sim):
    sim, m, _ = glass_sim
    sim.add_particles(np.array([[0.0, 0.0, 0.1], [0.1, 0.0, 0.1]]), np.array([0.01, 0.01]), material=m)
    for name in ("ids", "positions", "velocities", "angular_velocities", "forces", "radii", "masses", "materials"):
        a = getattr(sim, name)
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 1
    assert sim.positions[0, 2] == 0.1


def test_a_calibration_whose_every_run_failed_exits_1_and_says_why(tmp_path):
    import os
    from pathlib import Path

    import yaml

    cfg = {
        "scene": "calib_toy:drawdown_like",
        "scene_options": {"fail_above": -1.0},
        "parameters": {"mu_r": {"min": 0.0, "max": 0.002, "resolution": 0.0001}},
        "targets": {"m_dd_kg": {"mean": 60.0, "std": 1.0}},
        "budget": 3,
        "replicates": 0,
        "executor": {"kind": "local", "workers": 1},
    }
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parent) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    res = subprocess.run([sys.executable, "-m", "demcal.cli", "calibrate", "--config", str(tmp_path / "c.yaml"), "--out",
                          str(tmp_path / "o"), "--quiet"], capture_output=True, text=True, timeout=300, env=env)
    assert res.returncode == 1, res.stderr
    line = res.stderr.strip().splitlines()[-1]
    assert line.startswith("demcal calibrate: error: every one of the 3 runs failed; the first: RuntimeError: toy failure"), line
    assert "wrote" not in res.stdout
