"""The README's Python blocks run as they stand, as a user would run them.

Every ```python block of README.md is written to a file and run as a script in a
fresh interpreter (its own working directory, so that the files it writes land
there), the way a user who copies it would run it; a block that fails, or that
prints a warning on the console, fails the test.  The blocks run two at a time
(this is a 2-core machine) so the module takes about as long as its slowest block.
"""

from __future__ import annotations

import concurrent.futures
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).parents[1] / "README.md"
#: Seconds a block may take (the closed-loop block is the slowest, about 35 s).
BLOCK_TIMEOUT = 300
#: Blocks run at once.
PARALLEL_BLOCKS = 2


def readme_blocks() -> list[str]:
    """The Python blocks of the README, in order."""
    return re.findall(r"^```python\n(.*?)^```", README.read_text(encoding="utf-8"), re.S | re.M)


def _run(block: str, folder: Path) -> subprocess.CompletedProcess:
    folder.mkdir(parents=True, exist_ok=True)
    script = folder / "block.py"
    script.write_text(block, encoding="utf-8")
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, str(script)], cwd=folder, capture_output=True, text=True,
                          timeout=BLOCK_TIMEOUT, env=env)


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> list[subprocess.CompletedProcess]:
    base = tmp_path_factory.mktemp("readme")
    blocks = readme_blocks()
    with concurrent.futures.ThreadPoolExecutor(PARALLEL_BLOCKS) as pool:
        return list(pool.map(lambda item: _run(item[1], base / f"block{item[0]}"), enumerate(blocks)))


def test_the_readme_has_its_examples():
    blocks = readme_blocks()
    assert len(blocks) >= 5
    assert any("ClosedLoopProblem" in block for block in blocks)
    assert any("SweepSpec" in block and "store=" in block for block in blocks)


@pytest.mark.parametrize("number", range(len(readme_blocks())))
def test_readme_block_runs_as_it_stands_without_console_warnings(results, number):
    result = results[number]
    assert result.returncode == 0, f"README block {number} failed:\n{result.stderr[-3000:]}"
    assert "Warning" not in result.stderr, f"README block {number} printed:\n{result.stderr[-3000:]}"
    assert "Traceback" not in result.stderr
