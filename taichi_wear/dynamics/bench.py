"""Throughput of the dynamics kernel against the NumPy batch version of the same RHS
(``taichi-wear bench``; the coupled loop's cost per sample: ``coupled.cost``).  Timing lives
here, never in tests."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np

from ..layouts import MeshInfo


def flops_per_step(n_planets: int, slots: int) -> float:
    """Floating-point operations of one RK4 step, counted from the kernel source (add,
    multiply, divide, sqrt, floor, min/max; compares and selects not counted).  Every pair
    slot is evaluated, in contact or not (the kernel is branch-free).
    Per mesh and stage: deflection, its rate and the two sliding products (40), damping share
    (2), generalised-force update (30), per slot stiffness sums (2) and load, damping and
    friction (23); per planet bearing 35; central bearings 36; input torque 2; accelerations
    ndof; RK4 stage updates 8 ndof per stage and 4 ndof per step; contact geometry three times
    per step (just inside its start and end, and its middle), per mesh 6 and per slot 15 (roll,
    table index, two interpolations)."""
    ndof = 3 * (n_planets + 3)
    per_stage = 2 * n_planets * (72 + 25 * slots) + 35 * n_planets + 36 + 2 + 9 * ndof
    return 4 * per_stage + 4 * ndof + 3 * 2 * n_planets * (6 + 15 * slots)


def _problem(batch: int, precision: str = "f64", arch: str = "cpu"):
    from ..gearset import load_gearset
    from ..stage import SampleInputs, Stage
    from .simulate import DynamicsProblem, unworn_tables

    stage = Stage.build(load_gearset("chen2023"))
    rng = np.random.default_rng(1)
    inputs = SampleInputs.from_gearset(stage.gearset, batch, friction_coefficient=rng.uniform(0.1, 0.2, batch))
    return DynamicsProblem(stage, unworn_tables(stage, batch), inputs, precision=precision, arch=arch)


REPEATS = 3  # each rate is the best of this many timings: a shared machine only ever slows a run


def time_taichi(batch: int, precision: str = "f64", arch: str = "cpu", min_sample_steps: float = 4e6,
                repeats: int = REPEATS) -> float:
    """Sample-steps per second of the Taichi kernel (compiled beforehand) over periods that
    record nothing (``record_periods=0``), like the NumPy loop: best of ``repeats`` timings
    of at least ``min_sample_steps`` each."""
    p = _problem(batch, precision, arch)
    p.run(1, 1, steps_per_period=64)  # compile and warm up
    periods = max(1, int(np.ceil(min_sample_steps / batch / 256)))
    steps = len(p.schedule(256)) - 1  # 256 uniform steps with the contact events on their boundaries
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        p.run(periods, 0)
        if arch != "cpu":
            from ..backend import ti

            ti.sync()
        best = min(best, time.perf_counter() - t)
    return batch * periods * steps / best


def time_numpy(batch: int, min_sample_steps: float = 2e5, repeats: int = REPEATS, max_steps: int = 2000) -> float:
    """Sample-steps per second of :class:`NumpyDynamics` (same RHS, vectorised over batch)."""
    from .reference import NumpyDynamics

    p = _problem(batch)
    ref = NumpyDynamics(p)
    q, v = p.q.copy(), p.v.copy()
    dt = 1 / p.mesh_frequency_Hz[0] / 256
    steps = max(5, min(int(np.ceil(min_sample_steps / batch)), max_steps))
    ref.step(q, v, 0.0, dt)  # warm-up
    best = 0.0
    for _ in range(repeats):
        t = time.perf_counter()
        for s in range(steps):
            q, v = ref.step(q, v, s * dt, (s + 1) * dt)
        best = max(best, batch * steps / (time.perf_counter() - t))
    return best


_COMPILE_SNIPPET = """
import json, sys, time
t0 = time.perf_counter()
from taichi_wear import backend
t_import = time.perf_counter()
backend.init("cpu", offline_cache={cache})
t_init = time.perf_counter()
from taichi.lang import kernel_impl
built = [0.0]
materialize = kernel_impl.Kernel.materialize
def timed(self, *a, **k):  # Taichi's AST transform into its IR, before any cache lookup
    t = time.perf_counter()
    try:
        return materialize(self, *a, **k)
    finally:
        built[0] += time.perf_counter() - t
kernel_impl.Kernel.materialize = timed
from taichi_wear.dynamics.bench import _problem
p = _problem(1)
t1 = time.perf_counter()
p.run(1, 1, steps_per_period=8)
t2 = time.perf_counter()
p.run(1, 1, steps_per_period=8)
t3 = time.perf_counter()
print(json.dumps({{"import_s": t_import - t0, "init_s": t_init - t_import, "first_call_s": t2 - t1,
                  "second_call_s": t3 - t2, "materialize_s": built[0]}}))
"""


def compile_times() -> dict:
    """Kernel compile time, each in a fresh process: cold (offline cache off) and warm (cache on,
    already filled), and where a warm process's start-up goes (``warm_start``: importing the
    package's Taichi layer, ``ti.init``, and the first call's overhead split into Taichi's AST
    transform, which it repeats in every process, and the rest, the cache lookup and loading;
    docs/performance.md, *Time to an answer*).  The kernel is the dynamics without wear; a
    campaign's, with wear, takes about twice as long."""
    out = {}
    for label, cache in (("cold", "False"), ("warm_fill", "True"), ("warm", "True")):
        r = subprocess.run([sys.executable, "-c", _COMPILE_SNIPPET.format(cache=cache)],
                           capture_output=True, text=True, env=dict(os.environ, TI_SKIP_VERSION_CHECK="ON"))
        if r.returncode != 0:
            return {"error": r.stderr.strip().splitlines()[-1] if r.stderr else "failed"}
        out[label] = json.loads(r.stdout.strip().splitlines()[-1])
    w = out["warm"]
    overhead = w["first_call_s"] - w["second_call_s"]
    return {"cold_s": out["cold"]["first_call_s"] - out["cold"]["second_call_s"], "warm_s": overhead,
            "warm_start": {"import_s": w["import_s"], "init_s": w["init_s"], "kernel_ast_s": w["materialize_s"],
                           "kernel_load_s": overhead - w["materialize_s"]}}


DEFAULT_BATCHES = (1, 64, 1024, 8192)


def run_bench(batches=DEFAULT_BATCHES, arch: str = "cpu", precision: str = "f64",
              with_compile: bool = True) -> dict:
    from ..backend import cpu_threads, fast_math_enabled, init

    init(arch)
    p = _problem(1)
    tab = p.tables
    flops = flops_per_step(p.model.n_planets, int(tab.info[:, MeshInfo.SLOTS].max()))
    rows = []
    for B in batches:
        ti_rate = time_taichi(B, precision, arch)
        np_rate = time_numpy(B)
        rows.append({"batch": B, "taichi_sample_steps_per_s": ti_rate, "numpy_sample_steps_per_s": np_rate,
                     "speedup": ti_rate / np_rate, "taichi_GFLOP_per_s": ti_rate * flops / 1e9})
    out = {"arch": arch, "precision": precision, "fast_math": fast_math_enabled(), "flops_per_step": flops,
           "threads": cpu_threads(),
           "results": rows}
    if with_compile and arch == "cpu":
        out["compile"] = compile_times()
    return out
