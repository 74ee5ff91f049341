"""Run the test suite under forced numerical kernels, as another CPU would run it.

The OpenBLAS that numpy and scipy wheels ship carries kernels for several CPU
generations and picks one at start-up; ``OPENBLAS_CORETYPE`` forces an older one.
numpy's own SIMD loops are chosen the same way, and ``NPY_DISABLE_CPU_FEATURES``
turns the newer ones off.  A test that passes only with this machine's kernels
asserts digits, not properties (a different order of floating-point operations
changes the last bits, and ill-conditioned figures amplify them).

Usage::

    python benchmarks/portability.py                       # whole suite, every setting
    python benchmarks/portability.py --settings avx2 prescott -- tests/test_hinf.py -x

Each setting runs ``python -m pytest -q`` in a fresh interpreter with its environment;
the table gives the summary line pytest printed and the wall time.  The settings:

* ``native``: the kernels this machine selects;
* ``avx2``: OpenBLAS Haswell kernels and numpy without AVX-512 (an AVX2 machine
  such as most AMD EPYC and Intel desktop CPUs);
* ``sandybridge``: OpenBLAS Sandybridge kernels (AVX, no FMA) and numpy without AVX2;
* ``prescott``: OpenBLAS Prescott kernels (SSE3) and numpy at its baseline.

(``OPENBLAS_CORETYPE=SkylakeX`` needs AVX-512 and is what an AVX-512 machine selects
anyway.)  Unknown feature names are ignored by numpy, so the lists below hold the
names of numpy 1.26 and of numpy 2.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

AVX512 = "AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR X86_V4"
AVX2 = "AVX2 FMA3 X86_V3"
AVX = "AVX F16C"

SETTINGS: dict[str, dict[str, str]] = {
    "native": {},
    "avx2": {"OPENBLAS_CORETYPE": "Haswell", "NPY_DISABLE_CPU_FEATURES": AVX512},
    "sandybridge": {"OPENBLAS_CORETYPE": "Sandybridge",
                    "NPY_DISABLE_CPU_FEATURES": f"{AVX512} {AVX2}"},
    "prescott": {"OPENBLAS_CORETYPE": "Prescott",
                 "NPY_DISABLE_CPU_FEATURES": f"{AVX512} {AVX2} {AVX}"},
}


def run_setting(name: str, pytest_arguments: list[str], root: Path) -> tuple[str, float, int]:
    """Run pytest under one setting; return (pytest's summary line, seconds, exit code)."""
    environment = {**os.environ, **SETTINGS[name]}
    start = time.perf_counter()
    completed = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                                *pytest_arguments], cwd=root, env=environment,
                               capture_output=True, text=True, check=False)
    elapsed = time.perf_counter() - start
    lines = [line for line in completed.stdout.splitlines() if line.strip()]
    summary = lines[-1].strip("= ") if lines else completed.stderr.strip()[-200:]
    failed = [line for line in lines if line.startswith(("FAILED", "ERROR"))]
    if failed:
        summary += "\n    " + "\n    ".join(failed)
    return summary, elapsed, completed.returncode


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--settings", nargs="+", choices=sorted(SETTINGS), default=list(SETTINGS),
                        help="settings to run (default: all)")
    parser.add_argument("pytest_arguments", nargs="*", help="passed to pytest after '--'")
    options = parser.parse_args(argv)
    root = Path(__file__).resolve().parents[1]
    worst = 0
    for name in options.settings:
        environment = " ".join(f"{key}={value!r}" for key, value in SETTINGS[name].items()) or "-"
        print(f"{name:<12} {environment}", flush=True)
        summary, elapsed, code = run_setting(name, options.pytest_arguments, root)
        print(f"{'':<12} {summary}  [{elapsed:.0f} s]", flush=True)
        worst = max(worst, code)
    return worst


if __name__ == "__main__":
    raise SystemExit(main())
