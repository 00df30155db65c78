"""The single-contact verification benchmarks (Chung & Ooi 2011 and sliding-to-rolling), run
through the public API: each measured value must lie within its stated tolerance of the
analytical one (the table `demcal verify` prints)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from demcal import verify


@pytest.mark.parametrize("name", list(verify.BENCHMARKS))
def test_benchmark_within_tolerance(name):
    checks = verify.BENCHMARKS[name]()
    assert checks
    bad = [c for c in checks if not c.ok]
    assert not bad, verify.format_table(bad)


def test_check_can_fail():
    # The comparison itself: a 1 % error fails a 0.5 % tolerance.
    assert not verify.Check("x", "y", 1.01, 1.0, 5e-3).ok
    assert verify.Check("x", "y", 1.004, 1.0, 5e-3).ok


def test_cli_verify_prints_the_table():
    out = subprocess.run([sys.executable, "-m", "demcal.cli", "verify", "--only", "test1", "hooke"], capture_output=True, text=True, check=True)
    assert "max overlap" in out.stdout and "checks within tolerance" in out.stdout
    bad = subprocess.run([sys.executable, "-m", "demcal.cli", "verify", "--only", "nope"], capture_output=True, text=True)
    assert bad.returncode == 2 and "valid:" in bad.stderr
