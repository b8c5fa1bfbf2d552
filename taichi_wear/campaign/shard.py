"""One shard of a campaign: a pure function of (resolved spec, shard index), so that an executor
can map shards to processes or machines (:mod:`.run`, :mod:`.distributed`).

The shard integrates its coupled histories once each, in k-free time, and every one of its
samples reads its answers from its history with its own wear coefficient (:mod:`.sharing`).
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from .design import build_design
from .plan import history_heads, run_settings, shard_members, stage_of
from .spec import parse_spec


def run_shard(resolved_spec: dict, shard: int, arch: str = "cpu", progress=None, stage=None):
    """Run shard ``shard``: (samples, stages, profiles or None, timings) DataFrames/dict.

    ``stage``: the campaign's checked :class:`~taichi_wear.stage.Stage` (:func:`check_campaign`)
    where the shard runs in the process that checked it, so the geometry and the dynamic model
    are built once per run; None where it runs elsewhere (a Dask worker: a stage does not
    travel between processes, and building one costs milliseconds), then built here.

    The shard integrates its coupled histories once each, in k-free time, and every one of its
    samples reads its answers from its history with its own wear coefficient
    (:mod:`taichi_wear.campaign.sharing`)."""
    from ..coupled.history import profiles_frame, stages_frame
    from ..coupled.loop import run_coupled
    from ..stage import SampleInputs
    from .sharing import milestone_columns

    spec = parse_spec(resolved_spec, stored=True)
    stage = stage_of(spec) if stage is None else stage
    full = build_design(spec)
    history = history_heads(spec, full)
    ids = shard_members(spec, history)[shard]
    design = full.iloc[ids].reset_index(drop=True)
    heads = np.unique(history[ids])                  # the histories this shard integrates
    rows = np.searchsorted(heads, history[ids])      # each sample's history
    B = len(design)
    columns = lambda d: {k: d[k].to_numpy() for k in spec.inputs}  # noqa: E731
    inputs = SampleInputs.from_gearset(stage.gearset, B, **columns(design))
    timings: dict = {"histories": int(len(heads))}
    t0 = time.perf_counter()
    duty = spec.duty.cycle() if spec.duty is not None else None
    hist = run_coupled(stage, SampleInputs.from_gearset(stage.gearset, len(heads), **columns(full.iloc[heads])),
                       run_settings(spec), precision=spec.simulation.precision, arch=arch, progress=progress,
                       timings=timings, duty=duty)
    timings["wall_s"] = time.perf_counter() - t0
    k = inputs.wear_coefficient_m2_per_N
    # a history in k-free time lam; a sample's cycles are lam / k, as in the loop (coupled.loop)
    lam_end = hist.k_cycles[-1][rows]
    eol = ~np.isnan(hist.life_cycles[rows])             # an end of life within the k-free end
    end_cycles = lam_end / k
    life = np.where(eol, end_cycles, np.nan)
    stages = stages_frame(hist)
    per = pd.DataFrame({"sample_id": design["sample_id"].to_numpy(), "sample": rows, "_k": k})
    stages = per.merge(stages, on="sample", how="inner", sort=False)
    stages["cycles"] = stages["k_cycles_m2_per_N"] / stages["_k"]
    stages = stages.sort_values(["stage", "sample_id"], kind="stable").drop(columns=["sample", "_k"])
    stages = stages.reset_index(drop=True)
    samples = design.copy()
    limit = spec.life.cycle_limit
    failed = eol & (life <= limit * (1 + 1e-12))        # ... within the cycle limit (to rounding)
    samples["life_cycles"] = np.where(failed, life, np.minimum(end_cycles, limit))
    samples["life_hours"] = samples["life_cycles"] * duty.hours_per_cycle if duty is not None else \
        samples["life_cycles"] / (inputs.input_speed_rpm * 60.0)
    samples["censored"] = ~failed
    mode = hist.failure_mode[rows]
    samples["failure_mode"] = pd.array(np.where(failed, mode, "").astype(str), dtype="string")
    samples["k_life_m2_per_N"] = k * np.where(eol, life, end_cycles)  # Lambda = k x cycles
    samples["k_life_censored"] = ~eol
    samples["k_life_failure_mode"] = pd.array(np.where(eol, mode, "").astype(str), dtype="string")
    samples["status"] = pd.array(np.where(hist.diverged[rows], "diverged", "ok"), dtype="string")
    samples["stages"] = design["sample_id"].map(stages["sample_id"].value_counts()).fillna(0).astype(np.int64)
    # the planets' load sharing of the unworn set (docs/model.md section 13)
    first = stages[stages["stage"] == 0].drop_duplicates("sample_id").set_index("sample_id")
    samples["load_sharing_factor_sp_initial"] = design["sample_id"].map(first["load_sharing_factor_sp"]).to_numpy(float)
    for col, v in milestone_columns(stages, samples["sample_id"].to_numpy(), spec.outputs.milestones, limit).items():
        samples[col] = v
    profiles = None
    if spec.outputs.profiles:
        profiles = profiles_frame(hist)
        keep = profiles.groupby(["sample", "stage", "flank"]).cumcount() % spec.outputs.profile_decimation == 0
        profiles = per.merge(profiles[keep], on="sample", how="inner", sort=False)
        lam_stage = np.stack(hist.k_cycles)[profiles["stage"].to_numpy(), profiles["sample"].to_numpy()]
        profiles["cycles"] = lam_stage / profiles["_k"].to_numpy()
        profiles = profiles.sort_values(["stage", "sample_id"], kind="stable").drop(columns=["sample", "_k"])
        profiles = profiles.reset_index(drop=True)
    return samples, stages, profiles, timings
