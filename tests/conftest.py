"""Shared fixtures: the repo's protocol files; one BLAS thread, as the prefex command runs.

The learner's reductions over 20,000 particles are BLAS products. A threaded BLAS (OpenBLAS
on some CPUs and numpy builds) sums them in another order: the same seeds then give other
last digits, and after a few answers another particle set and sometimes another choice. The
``prefex`` command and the benches run one thread (prefex_cli/cli/main.py); the tests run as
they do. Set before numpy loads: pytest imports this file before any test module.

OpenBLAS also chooses its kernels by the CPU (or OPENBLAS_CORETYPE), and other kernels sum in
another order too. The tests never depend on which: figures computed by different kernels or
libraries are compared within a stated tolerance, and bits only against this code's own output
in the same run (CI runs the suite a second time under another kernel family to prove it).
"""

from __future__ import annotations

import compileall
import os
from pathlib import Path

import pytest
from hypothesis import settings

# CI draws the same examples every run (a red CI blocks a landing: it must not hang on a new
# random draw); a developer's runs draw new ones, and a failure found there is fixed or kept
# as an explicit @example.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")


REPO = Path(__file__).resolve().parents[1]


def pytest_configure(config: pytest.Config) -> None:
    """Compile prefex_cli's bytecode once, in the controller. The suite starts about 170
    ``python -m prefex_cli`` processes from the source tree; where PYTHONDONTWRITEBYTECODE is
    set (as on this project's machines) each of them would compile every module it imports
    again, about 0.15 s of CPU apiece."""
    if not hasattr(config, "workerinput"):
        compileall.compile_dir(REPO / "prefex_cli", quiet=1)


@pytest.fixture(scope="session")
def paper_protocol_path() -> Path:
    return REPO / "protocols" / "ramella2024.yaml"


@pytest.fixture(scope="session")
def demo_protocol_path() -> Path:
    return REPO / "protocols" / "demo.yaml"
