"""The one place that imports and initialises Taichi.

Taichi prints a banner on import and on ``ti.init`` to stdout; both are sent to stderr here
so that ``--json`` output stays parseable.  ``fast_math`` is off so float64 results are
bit-stable (engineering notes); the offline cache stays on (warm starts ~0.3 s).
"""

from __future__ import annotations

import contextlib
import os
import sys

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")  # no network check at import


@contextlib.contextmanager
def stdout_to_stderr():
    """Send Python's sys.stdout and file descriptor 1 (C++ writes) to stderr."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


with stdout_to_stderr():
    import taichi as ti  # noqa: E402

ARCHS = {"cpu": ti.cpu, "cuda": ti.cuda, "vulkan": ti.vulkan}
_state: dict = {}


def init(arch: str = "cpu", threads: int | None = None, offline_cache: bool = True) -> str:
    """Initialise Taichi once per process; later calls with the same settings are no-ops.

    ``threads`` sets ``cpu_max_num_threads`` (Taichi ignores OMP_NUM_THREADS).
    Returns the arch name in use.
    """
    if _state and _state["key"][0] == arch and threads in (None, _state["key"][1]):
        return arch  # already initialised so (threads=None: keep whatever was chosen)
    key = (arch, threads)
    if arch not in ARCHS:
        raise ValueError(f"arch = {arch!r}: must be one of {', '.join(ARCHS)}")
    kwargs = dict(arch=ARCHS[arch], default_fp=ti.f64, fast_math=False, log_level=ti.WARN,
                  offline_cache=offline_cache)
    if threads:
        kwargs["cpu_max_num_threads"] = int(threads)
    with stdout_to_stderr():
        if _state:
            ti.reset()
        ti.init(**kwargs)
    _state["key"] = key
    return arch


def cpu_threads() -> int:
    """Threads of Taichi's CPU pool: ``cpu_max_num_threads``, by default the CPU count."""
    return (_state.get("key") or (None, None))[1] or os.cpu_count() or 1


def ensure_init() -> None:
    """Initialise on the CPU with default settings unless already initialised."""
    if not _state:
        init()
