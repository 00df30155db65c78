"""The hand-kept stub of demcal._core matches the compiled module (mypy.stubtest)."""

from __future__ import annotations

import subprocess
import sys

import pytest


def test_stub_matches_module():
    pytest.importorskip("mypy")
    out = subprocess.run([sys.executable, "-m", "mypy.stubtest", "demcal._core", "--ignore-missing-stub"], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
