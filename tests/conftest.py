import subprocess
import sys

import numpy as np
import pytest

from taichi_wear.gearset import load_gearset
from taichi_wear.geometry import PlanetaryGeometry


@pytest.fixture(scope="session")
def chen():
    return load_gearset("chen2023")


@pytest.fixture(scope="session")
def geo(chen):
    return PlanetaryGeometry.from_gearset(chen)


@pytest.fixture
def rng():
    return np.random.default_rng(20231986)


@pytest.fixture(scope="session")
def compiled_kernels():
    """Compile the kernels once in a subprocess: Taichi writes its offline cache when a
    process exits, so the subprocesses of later tests (threads, kill -9, Dask workers)
    load them instead of compiling each their own."""
    r = subprocess.run([sys.executable, "-m", "taichi_wear.warmup"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


@pytest.fixture(autouse=True)
def _kernels_for_subprocesses(request):
    """The tests that start Taichi in other processes are the ones marked slow: they get the
    warm offline cache; the fast lane (``-m "not slow and not study"``) compiles in-process
    only and skips the warm-up process."""
    if request.node.get_closest_marker("slow") is not None:
        request.getfixturevalue("compiled_kernels")
