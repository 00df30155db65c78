"""Every ```python block of the README runs as written, in order, in one Python process (as a
user pastes them one after another): a block that needs an earlier one says so in its first
line."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", README.read_text(), flags=re.S | re.M)


def test_the_readme_has_python_blocks_and_each_says_what_it_continues():
    blocks = python_blocks()
    assert len(blocks) >= 4
    for b in blocks[1:]:
        first = b.splitlines()[0]
        uses_earlier = re.search(r"^\s*(sim|glass)\b", b, flags=re.M) and "Simulation(" not in b
        assert not uses_earlier or first.startswith("# continues"), f"a block using an earlier one must say so: {first!r}"


def test_every_readme_python_block_runs_as_written(tmp_path):
    script = "\n\n".join(f"print('--- README block {k + 1}', flush=True)\n{b}" for k, b in enumerate(python_blocks()))
    res = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, f"{res.stdout[-2000:]}\n{res.stderr[-3000:]}"
    assert res.stdout.count("--- README block") == len(python_blocks())
