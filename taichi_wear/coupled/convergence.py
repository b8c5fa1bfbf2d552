"""Convergence study of the coupled loop (``taichi-wear converge``): the resolution settings
refined each alone and all together around a base, and a reference with 4x the flank points,
4x the steps and a quarter of the stage, on friction 0.05 ... 0.30 (the wear coefficient is an
exact scale of the history, docs/model.md section 12, so one value stands for all), reporting
how much each refinement moves the life, the final wear profiles and the s-p DTE std, and
what it costs.

A setting is converged when refining it moves every sample's answer by less than the
tolerance one accepts; a default is chosen as the cheapest base whose answers lie within
that tolerance of a converged base (docs/model.md section 10).  Timing lives here, never in
tests.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from .history import stages_frame
from .loop import run_coupled
from .settings import CONVERGENCE_WEAR_LIMIT_M, WearSettings, settling_steps

STUDY_FRICTION = (0.05, 0.10, 0.15, 0.20, 0.30)
STUDY_WEAR_COEFFICIENT_M2_PER_N = 2e-15  # any value: life x k is the same (section 12)
WEAR_LIMIT_M = CONVERGENCE_WEAR_LIMIT_M  # the default campaign's limit, 8 um
CYCLE_LIMIT = 1e9         # every study sample reaches the limit (in oil at lambda ~ 2 lives reach ~500 x the dry, section 14)


def study_inputs(gs):
    """One sample per friction coefficient of ``STUDY_FRICTION``, one wear coefficient."""
    from ..stage import SampleInputs

    mu = np.array(STUDY_FRICTION)
    return SampleInputs.from_gearset(gs, len(mu), wear_coefficient_m2_per_N=np.full(len(mu), STUDY_WEAR_COEFFICIENT_M2_PER_N),
                                     friction_coefficient=mu)


def reference_settings(base: WearSettings) -> WearSettings:
    """4x the flank points (4 n - 3, nesting the grid), 4x the steps (recorded and settling), a
    quarter of the stage, and every planet's wear integrals (``WearSettings.one_planet_integrals``
    off)."""
    return replace(base, n_profile=4 * base.n_profile - 3, steps_per_period=4 * base.steps_per_period,
                   settle_steps_per_period=4 * settling_steps(base),
                   max_increment_m=base.max_increment_m / 4,
                   lubricated_max_increment_m=base.lubricated_max_increment_m / 4, one_planet_integrals=False)


def refinements(base: WearSettings) -> dict[str, WearSettings]:
    """Each resolution setting refined alone (doubled points, halved recorded and settling
    steps, halved stage, doubled periods), and all together."""
    pts = replace(base, n_profile=2 * base.n_profile - 1)  # nests the grid: every old point stays
    steps = replace(base, steps_per_period=2 * base.steps_per_period)
    settle_steps = replace(base, settle_steps_per_period=2 * settling_steps(base))
    stage = replace(base, max_increment_m=base.max_increment_m / 2,
                    lubricated_max_increment_m=base.lubricated_max_increment_m / 2)
    periods = replace(base, settle_periods=2 * base.settle_periods + 1, record_periods=2 * base.record_periods,
                      first_settle_periods=2 * base.first_settle_periods)
    together = replace(periods, n_profile=pts.n_profile, steps_per_period=steps.steps_per_period,
                       settle_steps_per_period=settle_steps.settle_steps_per_period,
                       max_increment_m=stage.max_increment_m,
                       lubricated_max_increment_m=stage.lubricated_max_increment_m)
    return {"base": base, "flank points x2": pts, "time step / 2": steps, "settle step / 2": settle_steps,
            "stage / 2": stage,
            "periods x2": periods, "all refined": together}


def _run(stage, inputs, settings: WearSettings) -> dict:
    t = time.perf_counter()
    h = run_coupled(stage, inputs, settings)
    wall = time.perf_counter() - t
    st = stages_frame(h)
    last = st.sort_values("cycles").groupby("sample").tail(1).set_index("sample").sort_index()  # at end of life
    return {"life": h.life_cycles.copy(), "profiles": h.profiles_m[-1].copy(), "roll": h.flank_roll_m,
            "dte_sp_std": last["dte_sp_m_std"].to_numpy(dtype=float), "wall_s": wall,
            "stages": len(h.cycles), "censored": int(np.isnan(h.life_cycles).sum())}


def _compare(ref: dict, run: dict) -> dict:
    """Largest relative change over the samples: life; final profile of every flank (largest
    pointwise difference on the reference grid over the profile's maximum); s-p DTE std at
    the last stage."""
    life = np.abs(run["life"] / ref["life"] - 1)
    prof = []
    for f in range(ref["profiles"].shape[1]):
        x = ref["roll"][f]
        p = np.array([np.interp(x, run["roll"][f], run["profiles"][b, f]) for b in range(len(ref["life"]))])
        prof.append(np.abs(p - ref["profiles"][:, f]).max(-1) / ref["profiles"][:, f].max(-1))
    return {"life_max": float(np.nanmax(life)), "life_per_sample": life.tolist(),
            "profile_max": float(np.nanmax(prof)), "dte_sp_std_max": float(np.nanmax(np.abs(run["dte_sp_std"] / ref["dte_sp_std"] - 1)))}


def convergence_study(stage, base: WearSettings | None = None, reference: WearSettings | None = None,
                      wear_limit_m: float = WEAR_LIMIT_M) -> dict:
    """Refine every setting of ``base`` alone and together; with ``reference`` (a converged
    base) also compare the base's answers to it; the lives to ``wear_limit_m`` [m] (the default
    campaign's 8 um unless given: a shorter limit is reached in fewer stages)."""
    base = base or WearSettings()
    base = replace(base, wear_limit_m=wear_limit_m, cycle_limit=CYCLE_LIMIT)
    inputs = study_inputs(stage.gearset)
    run_coupled(stage, inputs, replace(base, cycle_limit=1.0, max_stages=1))  # compile outside the timings
    runs = {name: _run(stage, inputs, s) for name, s in refinements(base).items()}
    ref = runs["base"]
    out = {"samples": int(len(ref["life"])), "wear_limit_m": wear_limit_m, "cycle_limit": CYCLE_LIMIT,
           "base": _settings_dict(base), "life_base": ref["life"].tolist(), "rows": []}
    for name, r in runs.items():
        row = {"setting": name, "wall_s": r["wall_s"], "cost_vs_base": r["wall_s"] / ref["wall_s"], "stages": r["stages"],
               "censored": r["censored"], "life": r["life"].tolist()}
        if name != "base":
            row.update(_compare(ref, r))
        out["rows"].append(row)
    if reference is not None:
        reference = replace(reference, wear_limit_m=wear_limit_m, cycle_limit=CYCLE_LIMIT)
        conv = _run(stage, inputs, reference)
        out["reference"] = {"settings": _settings_dict(reference), "wall_s": conv["wall_s"],
                            "life": conv["life"].tolist(), **_compare(conv, ref)}
    return out


def _settings_dict(s: WearSettings) -> dict:
    keys = ("n_profile", "steps_per_period", "settle_steps_per_period", "max_increment_m", "first_settle_periods",
            "settle_periods",
            "record_periods", "stage_update")
    return {k: getattr(s, k) for k in keys} | {"settle_steps_per_period": settling_steps(s)}  # the one that runs


def format_table(res: dict) -> str:
    b = res["base"]
    lines = [f"base: {b['n_profile']} flank points, {b['steps_per_period']} steps per mesh period "
             f"({b['settle_steps_per_period']} settling), "
             f"{b['max_increment_m'] * 1e6:g} um stages, {b['first_settle_periods']} + {b['settle_periods']} settle / "
             f"{b['record_periods']} recorded periods, "
             f"{b['stage_update']} stages; {res['samples']} samples to {res['wear_limit_m'] * 1e6:g} um",
             f"{'setting':18s} {'cost':>8s} {'x base':>7s} {'life':>9s} {'profile':>9s} {'DTE std':>9s}"]
    for r in res["rows"]:
        if r["setting"] == "base":
            lines.append(f"{r['setting']:18s} {r['wall_s']:7.1f}s {1.0:7.2f} {'-':>9s} {'-':>9s} {'-':>9s}")
        else:
            lines.append(f"{r['setting']:18s} {r['wall_s']:7.1f}s {r['cost_vs_base']:7.2f} {100 * r['life_max']:8.3f}% "
                         f"{100 * r['profile_max']:8.3f}% {100 * r['dte_sp_std_max']:8.3f}%")
    if "reference" in res:
        c = res["reference"]
        s = c["settings"]
        lines.append(f"base vs reference ({s['n_profile']} points, {s['steps_per_period']} steps, "
                     f"{s['max_increment_m'] * 1e6:g} um, {s['settle_periods']}/{s['record_periods']} periods; "
                     f"{c['wall_s']:.1f} s): life {100 * c['life_max']:.3f} %, profile {100 * c['profile_max']:.3f} %, "
                     f"DTE std {100 * c['dte_sp_std_max']:.3f} %")
    return "\n".join(lines)
