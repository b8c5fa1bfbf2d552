"""Where a fresh process spends its first seconds (docs/performance.md, "Time to an answer"): the imports,
ti.init, the stage build and each kernel's first call, split into Taichi's materialize (the AST transform)
and the rest, then a warm second run of the same 8 histories of chen2023 to 8 um.
Run: python docs/studies/startup.py  (about 6 s on 2 cores with a warm kernel cache)."""
import time, json
t0 = time.perf_counter()
import taichi as ti
t1 = time.perf_counter()
import taichi_wear.cli  # noqa
t2 = time.perf_counter()
from taichi_wear.backend import init
init("cpu")
t3 = time.perf_counter()
from taichi.lang import kernel_impl
orig = kernel_impl.Kernel.materialize
spent = {}
def timed(self, key=None, args=None, arg_features=None):
    a = time.perf_counter()
    hit = key in self.compiled_kernels if key is not None else False
    r = orig(self, key, args, arg_features)
    if not hit:
        spent[self.func.__name__] = spent.get(self.func.__name__, 0.0) + time.perf_counter() - a
    return r
kernel_impl.Kernel.materialize = timed
orig_call = kernel_impl.Kernel.__call__
first = {}
def call(self, *args, **kw):
    a = time.perf_counter()
    r = orig_call(self, *args, **kw)
    first.setdefault(self.func.__name__, []).append(time.perf_counter() - a)
    return r
kernel_impl.Kernel.__call__ = call
import numpy as np
from taichi_wear.gearset import load_gearset
from taichi_wear.stage import Stage, SampleInputs
from taichi_wear.coupled.loop import run_coupled
from taichi_wear.coupled.settings import WearSettings
st = Stage.build(load_gearset("chen2023"))
t4 = time.perf_counter()
h = run_coupled(st, SampleInputs.from_gearset(st.gearset, 8), WearSettings(wear_limit_m=8e-6, cycle_limit=8e4))
t5 = time.perf_counter()
h = run_coupled(st, SampleInputs.from_gearset(st.gearset, 8), WearSettings(wear_limit_m=8e-6, cycle_limit=8e4))
t6 = time.perf_counter()
print(json.dumps({"import_taichi_s": t1 - t0, "import_taichi_wear_cli_s": t2 - t1, "ti_init_s": t3 - t2,
                  "stage_build_s": t4 - t3, "first_run_8_histories_s": t5 - t4, "second_run_s": t6 - t5,
                  "calls": {k: [len(v), round(v[0], 3), round(sorted(v)[len(v)//2], 4), round(sum(v), 3)] for k, v in first.items()}, "materialize_s": {k: round(v, 3) for k, v in sorted(spent.items(), key=lambda x: -x[1])}}, indent=1))
