"""``taichi-wear analyze DIR``: the life analysis of a campaign's result set, with plots and
a Markdown summary beside the data (keys: docs/outputs.md).

Distribution-free first: Kaplan-Meier reliability and B-lives with their interval; the
parametric candidates (:mod:`taichi_wear.campaign.life`) beside them, ranked by AIC, with
warnings when they do not describe the data; variance-based sensitivity when the campaign
was sampled with a Saltelli design, and rank correlations always.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import SpecError
from ..geometry import FLANK_NAMES
from . import life as lifelib


def load_result_set(directory) -> tuple[pd.DataFrame, pd.DataFrame | None, dict]:
    d = Path(directory)
    if not (d / "manifest.json").is_file() or not (d / "samples.parquet").is_file():
        raise SpecError("directory", str(d), "not a complete taichi-wear result set (no manifest.json/samples.parquet)")
    try:
        manifest = json.loads((d / "manifest.json").read_text())
        samples = pd.read_parquet(d / "samples.parquet")
        stages = pd.read_parquet(d / "stages") if (d / "stages").is_dir() else None
    except (ValueError, OSError) as exc:  # pyarrow's ArrowInvalid is a ValueError
        raise SpecError("directory", str(d), f"a result file is unreadable ({type(exc).__name__}: "
                        f"{str(exc).splitlines()[0][:200]}); finish or repair it with "
                        "taichi-wear campaign SPEC --resume") from None
    return samples, stages, manifest


def wear_curves(stages: pd.DataFrame, grid: np.ndarray) -> np.ndarray:
    """[samples, grid] largest wear over all flanks against cycles, each sample held at its
    end state after its life ends (so bands do not drop when fast-wearing samples stop)."""
    cols = [f"wear_max_{f}_m" for f in FLANK_NAMES if f"wear_max_{f}_m" in stages]
    curves = []
    for _, g in stages.groupby("sample_id", sort=True):
        g = g.sort_values("cycles")
        curves.append(np.interp(grid, g["cycles"].to_numpy(), g[cols].max(axis=1).to_numpy()))
    return np.array(curves)


def wear_bands(stages: pd.DataFrame, cycle_limit: float, n: int = 50) -> pd.DataFrame:
    """Median and 5-95 % band of the largest wear over all flanks against cycles, over every
    sample (those whose life ended held at their end state)."""
    grid = np.linspace(0, cycle_limit, n)
    c = wear_curves(stages, grid)
    return pd.DataFrame({"cycles": grid, "p05_m": np.percentile(c, 5, axis=0), "median_m": np.median(c, axis=0),
                         "p95_m": np.percentile(c, 95, axis=0)})


def uncensored_output(ok: pd.DataFrame) -> tuple[str, np.ndarray] | None:
    """(description, values) of an output every sample has: ln of the largest wear over all
    flanks at the latest milestone that every sample reached alive."""
    tags = sorted({c.rsplit("_at_", 1)[1] for c in ok.columns if c.startswith("wear_max_") and "_at_" in c},
                  key=float)
    for tag in reversed(tags):
        cols = [f"wear_max_{f}_m_at_{tag}" for f in FLANK_NAMES if f"wear_max_{f}_m_at_{tag}" in ok]
        w = ok[cols].max(axis=1).to_numpy(dtype=float)
        if np.all(np.isfinite(w)) and np.all(w > 0):
            return f"ln(largest wear depth over all flanks at {float(tag):g} cycles)", np.log(w)
    return None


def sobol_analysis(samples: pd.DataFrame, spec, confidence: float) -> dict:
    """Sobol indices of a Saltelli campaign (``spec`` its :class:`CampaignSpec`)."""
    from .sobol import sobol_from_design
    from .spec import drawn_inputs

    drawn = drawn_inputs(spec)
    if spec.sampling != "saltelli":
        return {"note": "the campaign was not sampled with sampling = \"saltelli\": no Sobol indices"}
    if (samples["status"] != "ok").any():
        return {"note": "diverged samples break the Saltelli design: no Sobol indices"}
    if len(samples) != spec.samples:  # a precision stop (campaign.precision) ran the first shards only
        return {"note": f"the campaign ran {len(samples)} of the design's {spec.samples} samples (a precision stop): "
                        "the Saltelli design is incomplete, no Sobol indices (--resume runs the rest)"}
    s = samples.sort_values("sample_id")
    out = {"inputs": drawn}
    found = uncensored_output(s)
    outputs = {} if found is None else {"wear": found}
    if not s["censored"].any():
        outputs["life"] = ("ln(life)", np.log(s["life_cycles"].to_numpy(dtype=float)))
    if not outputs:
        return {"note": "no output that every sample has uncensored: no Sobol indices"}
    for key, (desc, y) in outputs.items():
        out[key] = {"output": desc, **sobol_from_design(y, len(drawn), confidence)}
    exact = _k_free_life_split(s, spec, drawn, confidence)
    if exact is not None:
        out["k_free_life"] = exact
    return out


def _k_free_life_split(s: pd.DataFrame, spec, drawn: list, confidence: float) -> dict | None:
    """Sobol indices of ln life = ln Lambda - ln k (docs/model.md section 12) where k is
    integrable and no Lambda is censored: additive in an independent k, so k's first-order
    and total index are exact, Var ln k / (Var ln Lambda + Var ln k), and every other input's
    is its Saltelli index of ln Lambda scaled by Var ln Lambda / Var ln life."""
    from . import kscale
    from .sobol import sobol_from_design

    ok, _ = kscale.applicable(spec)
    if not ok or kscale.K_INPUT not in drawn or "k_life_m2_per_N" not in s or s["k_life_censored"].any():
        return None
    ln_lam = np.log(s["k_life_m2_per_N"].to_numpy(dtype=float))
    kd = kscale.k_distribution(spec.inputs[kscale.K_INPUT])
    v_lam, v_k = float(np.var(ln_lam)), float(kd.log_variance)
    share = v_lam / (v_lam + v_k)
    lam_split = sobol_from_design(ln_lam, len(drawn), confidence)
    j = drawn.index(kscale.K_INPUT)
    out = {"output": "ln(life) = ln(Lambda) - ln(k), k's share exact"}
    scaled = lambda x: None if x is None else x * share  # noqa: E731  None: no index or interval
    for key in ("first_order", "total_order"):
        v = [scaled(x) for x in lam_split[key]]
        v[j] = kscale.exact_k_share(kd, v_lam)
        ci = [[scaled(lo), scaled(hi)] for lo, hi in lam_split[f"{key}_ci"]]
        ci[j] = [v[j], v[j]]
        out[key], out[f"{key}_ci"] = v, ci
    return out | {"n": lam_split["n"], "confidence": confidence, "inert": [i for i in lam_split["inert"] if i != j],
                  "constant": False, "degenerate": lam_split["degenerate"]}


PRECISION_TARGETS = (0.01, 0.005)  # relative half-widths of the B10 interval the sizing is stated for


def k_integrated(ok: pd.DataFrame, spec, res: dict) -> dict:
    """The life distribution with the wear coefficient integrated out exactly (docs/model.md
    section 12, :mod:`taichi_wear.campaign.kscale`): B-lives with bootstrap intervals, the
    samples a stated B10 precision needs, and warnings where it disagrees with Kaplan-Meier;
    or why it does not apply (then the Kaplan-Meier and parametric estimates stand alone)."""
    from . import kscale

    ok_, why = kscale.applicable(spec)
    if ok_ and "k_life_m2_per_N" not in ok.columns:
        ok_, why = False, "the result set has no k-free lives (an older campaign)"
    if not ok_:
        return {"applied": False, "reason": why}
    kd = kscale.k_distribution(spec.inputs[kscale.K_INPUT])
    lam = ok["k_life_m2_per_N"].to_numpy(dtype=float)
    lives = kscale.b_lives(lam, ok["k_life_censored"].to_numpy(dtype=bool), kd, spec.life.cycle_limit,
                           confidence=res["confidence"])
    out = {"applied": True, **lives.as_dict(),
           "samples_for_b10_precision": {f"{t:g}": lives.samples_for_precision(t)["B10"] for t in PRECISION_TARGETS}}
    warnings = []
    for name, b in lives.lives.items():
        km = res["kaplan_meier"][name]
        if b["estimate"] is None or km.get("censored_by_horizon") or km["estimate"] is None:
            continue
        lo, hi = km["ci"]
        if lo is not None and hi is not None and not hi > lo:  # too few failures: Kaplan-Meier has no interval
            continue
        if not ((lo is None or lo <= b["estimate"]) and (hi is None or b["estimate"] <= hi)):
            low, high = lifelib.ci_text(km, _num)
            warnings.append(f"the k-integrated {name} {b['estimate']:.4g} lies outside the Kaplan-Meier interval "
                            f"[{low}, {high}]: the two disagree beyond their sampling error")
        if b["censoring_matters"]:
            warnings.append(f"the k-integrated {name} depends on how the samples censored at the k-free horizon "
                            "fail: raise [life] k_free_horizon_m2_per_N")
    res["warnings"] = warnings + res["warnings"]
    var_ln_lam = float(np.var(np.log(lam))) if not ok["k_life_censored"].any() else None
    out["k_share_of_ln_life_variance"] = (kscale.exact_k_share(kd, var_ln_lam) if var_ln_lam is not None else None)
    return out


def history_count(samples: pd.DataFrame, spec: dict, manifest: dict) -> int | None:
    """How many coupled histories the campaign integrated for ``samples``: rows that differ in
    the wear coefficient alone share one (k is an exact scale, :mod:`.sharing`), counted by
    the campaign's own grouping with the k-free horizon of its manifest; None for a result set
    older than shared histories (no ``k_free_horizon_m2_per_N`` in its manifest)."""
    from .sharing import history_of

    if "k_free_horizon_m2_per_N" not in manifest:
        return None
    inputs = [c for c in spec["inputs"] if c in samples.columns]  # a fixed input is the same in every row
    from ..wear.laws import linear_in_k

    heads = history_of(samples.reset_index(drop=True), inputs, spec["life"]["cycle_limit"],
                       manifest["k_free_horizon_m2_per_N"], linear_in_k(spec["simulation"]["wear_model"]))
    return int(len(np.unique(heads)))


def analyze(directory, plots: bool = True) -> dict:
    from ..io import atomic_path, json_safe

    d = Path(directory)
    samples, stages, manifest = load_result_set(d)
    spec = manifest["spec_resolved"]
    ok = samples[samples["status"] == "ok"]
    inputs = list(spec["inputs"])
    if len(ok) == 0:
        raise SpecError("directory", str(d), "every sample diverged: nothing to analyse")
    from .design import independent_draws
    from .spec import parse_spec

    parsed = parse_spec(spec, stored=True)  # the schema only: no gear set, no Taichi
    ok = independent_draws(ok, parsed)
    res = lifelib.life_analysis(ok["life_cycles"], ok["censored"], design=ok, inputs=inputs)
    res["samples_used"] = int(len(ok))
    res["k_integrated"] = k_integrated(ok, parsed, res)
    hours_per_cycle = float((ok["life_hours"] / ok["life_cycles"]).iloc[0])
    res["hours_per_cycle"] = hours_per_cycle
    all_ok = samples["status"] == "ok"
    summary = {"name": manifest["name"], "samples": int(len(samples)),
               "histories": history_count(samples, spec, manifest), "ok": int(all_ok.sum()),
               "diverged": int((~all_ok).sum()), "censored": int((all_ok & samples["censored"]).sum()),
               "saltelli": parsed.sampling == "saltelli", "cycle_limit": spec["life"]["cycle_limit"],
               "status": manifest.get("status", "complete"), "design_samples": int(spec["samples"]),
               "precision": manifest.get("precision"),
               "life": res,
               "failure_modes": {str(k): int(v) for k, v in ok.loc[~ok["censored"], "failure_mode"].value_counts().items()},
               "sensitivity": {"spearman": lifelib.sensitivity(ok, inputs),
                               "sobol": sobol_analysis(samples, parsed, res["confidence"])}}
    figures = _plots(d, ok, res, stages, spec) if plots else []
    summary = json_safe(summary)
    summary["figures"] = [p.name for p in figures]
    with atomic_path(d / "analysis.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=2, allow_nan=False))
    with atomic_path(d / "analysis.md") as tmp:
        tmp.write_text(_markdown(summary))
    return summary


def _plots(d: Path, ok, res, stages, spec) -> list[Path]:
    from matplotlib.figure import Figure

    from ..coupled.report import plot_load_sharing
    from ..io import save_figures

    figs = {}
    life, cens = ok["life_cycles"].to_numpy(dtype=float), ok["censored"].to_numpy(dtype=bool)
    km = lifelib.kaplan_meier(life, cens, res["confidence"])
    fits = lifelib.fit_candidates(life, cens) if res["failures"] >= 2 else []
    t_max = float(life.max())
    fig = Figure(figsize=(6.4, 4.2), constrained_layout=True)
    ax = fig.subplots()
    ax.step(np.r_[0, km.times], np.r_[1, km.reliability], where="post", color="k", label="Kaplan-Meier")
    ax.fill_between(np.r_[0, km.times], np.r_[1, km.low], np.r_[1, km.high], step="post", color="k", alpha=0.15,
                    label=f"{int(res['confidence'] * 100)} % band")
    tt = np.linspace(1e-6 * t_max, 1.05 * t_max, 300)
    for f in fits:
        chosen = f.family.name == res.get("chosen")
        ax.plot(tt, f.reliability(tt), lw=1.6 if chosen else 0.9, ls="-" if chosen else "--",
                label=f"{f.family.name} (AIC {f.aic:.1f}){' - chosen' if chosen else ''}")
    ax.axhline(0.9, color="0.6", lw=0.6, ls=":")
    ax.axvline(res["horizon"], color="0.6", lw=0.6, ls=":", label="horizon")
    ax.set(xlabel="life [sun revolutions]", ylabel="reliability", title="reliability", ylim=(-0.02, 1.02))
    ax.legend(fontsize=7)
    figs["reliability.png"] = fig
    fig = Figure(figsize=(6.4, 4.2), constrained_layout=True)
    ax = fig.subplots()
    F = 1 - km.reliability
    m = (F > 0) & (F < 1)
    ax.plot(np.log(km.times[m]), np.log(-np.log(1 - F[m])), "o", ms=2.5, color="k", label="Kaplan-Meier")
    tt = np.exp(np.linspace(np.log(life.min()) - 0.3, np.log(t_max) + 0.2, 200))
    for f in fits:
        chosen = f.family.name == res.get("chosen")
        R = f.reliability(tt)
        ok_ = (R > 0) & (R < 1)
        ax.plot(np.log(tt[ok_]), np.log(-np.log(R[ok_])), lw=1.4 if chosen else 0.9, ls="-" if chosen else "--",
                label=f.family.name)
    ax.set(xlabel="ln(life)", ylabel="ln(-ln(reliability))", title="Weibull probability plot: every candidate")
    ax.legend(fontsize=7)
    figs["probability.png"] = fig
    if stages is not None and len(stages):
        limit = spec["life"]["cycle_limit"]
        grid = np.linspace(0, limit, 80)
        curves = wear_curves(stages[stages["sample_id"].isin(ok["sample_id"])], grid)
        fig = Figure(figsize=(6.4, 4.2), constrained_layout=True)
        ax = fig.subplots()
        step = max(1, len(curves) // 400)  # at most ~400 lines drawn
        for c in curves[::step]:
            ax.plot(grid, c * 1e6, color="C0", lw=0.3, alpha=0.3)
        ax.plot(grid, np.median(curves, 0) * 1e6, color="k", lw=1.5, label="median (ended samples held)")
        ax.plot(grid, np.percentile(curves, 5, 0) * 1e6, color="k", lw=0.8, ls="--", label="5 % and 95 %")
        ax.plot(grid, np.percentile(curves, 95, 0) * 1e6, color="k", lw=0.8, ls="--")
        for key in ("wear_limit_m", "wear_limit_sun_m", "wear_limit_planet_m", "wear_limit_ring_m"):
            if spec["life"].get(key):
                ax.axhline(spec["life"][key] * 1e6, color="C3", lw=1, label=key.replace("_m", "") + " (limit)")
        ax.set(xlabel="sun revolutions", ylabel="largest wear depth [um]", title="wear of every sample")
        ax.legend(fontsize=7)
        figs["wear.png"] = fig
        if "load_sharing_factor_sp" in stages and (stages["load_sharing_factor_sp"] > 1 + 1e-3).any():
            figs["load_sharing.png"] = plot_load_sharing(stages[stages["sample_id"].isin(ok["sample_id"])])
    return save_figures(figs, d)



def _num(x, unit_scale: float = 1.0) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x * unit_scale:.4g}"


def _b_row(name: str, b: dict, hpc: float, horizon: float) -> str:
    if b.get("censored_by_horizon"):
        return f"| {name} | > {horizon:.4g} (horizon) | - | > {horizon * hpc:.4g} |"
    lo_s, hi_s = lifelib.ci_text(b, _num)
    return f"| {name} | {_num(b['estimate'])} | {lo_s} - {hi_s} | {_num(b['estimate'], hpc)} |"


def _sobol_notes(o: dict, inputs: list) -> list[str]:
    """What a Sobol table's exact zeros and missing intervals mean (:func:`sobol.sobol_from_design`)."""
    notes = []
    if o.get("constant"):
        notes.append("The output does not vary: there is no variance to split.")
    if o.get("inert"):
        notes.append(f"{', '.join(inputs[i] for i in o['inert'])}: the output does not change with it at all "
                     "(every AB_i row equals its A row): indices exactly 0.")
    if o.get("degenerate"):
        notes.append("'-': the bootstrap distribution of that index is degenerate (every jackknife value equal), "
                     "so it has no interval; more samples give one.")
    return notes


def _markdown(s: dict) -> str:
    r = s["life"]
    c = int(r["confidence"] * 100)
    hpc = r["hours_per_cycle"]
    hist = "" if s.get("histories") is None else f" ({s['histories']} coupled histories)"
    used = (f"the {r['n']} independent draws (the ok rows of the Saltelli design's A and B blocks; its AB_i "
            "rows repeat all but one input of A)" if s.get("saltelli") else f"the {r['n']} ok samples")
    L = [f"# Life analysis: {s['name']}\n",
         f"{s['samples']} samples{hist}, {s['ok']} ok, {s['diverged']} diverged, {s['censored']} censored at the "
         f"cycle limit of {s['cycle_limit']:.4g} sun revolutions. The life statistics use {used}: "
         f"{r['failures']} failures, {r['censored']} censored.\n"]
    if s.get("status") == "precision_reached":
        p = s["precision"]
        L.append(f"The campaign stopped at its precision (`--precision {p['target_percent']:g}`): {s['samples']} of the "
                 f"design's {s['design_samples']} samples ran, {p['shards_used']} of {p['shards']} shards; "
                 "`taichi-wear campaign SPEC --resume` runs the rest.\n")
    if r["warnings"]:
        L.append("## Warnings\n")
        L += [f"- **{w}**" for w in r["warnings"]]
        L.append("")
    ki = r.get("k_integrated", {})
    if ki.get("applied"):
        L.append(f"## Wear coefficient integrated out (exact, docs/model.md section 12)\n\n"
                 f"{ki['n']} samples of the other inputs, each standing for its whole wear-coefficient line "
                 f"(life = Lambda / k, k's distribution taken exactly); {c} % bootstrap intervals over the samples.\n\n"
                 f"| B-life | sun revolutions | {c} % interval | hours |\n|---|---|---|---|")
        for k in lifelib.B_FRACTIONS:
            L.append(_b_row(k, ki[k], hpc, r["horizon"]))
        sizing = ", ".join(f"+-{float(t) * 100:g} %: {n if n is not None else '-'} samples"
                           for t, n in ki["samples_for_b10_precision"].items())
        L.append(f"\nSamples of the other inputs for a B10 interval of half-width {sizing} (1/sqrt(n) from the "
                 "bootstrap spread).\n")
    elif ki:
        L.append(f"Wear coefficient not integrated out: {ki['reason']}.\n")
    L.append(f"## Kaplan-Meier (distribution-free)\n\n| B-life | sun revolutions | {c} % interval | hours |\n|---|---|---|---|")
    for k, b in r["kaplan_meier"].items():
        L.append(_b_row(k, b, hpc, r["horizon"]))
    if r["candidates"]:
        L.append(f"\n## Parametric candidates (censored maximum likelihood)\n\n| family | parameters | ln L | AIC | "
                 f"delta AIC | B10 [rev] | {c} % interval |\n|---|---|---|---|---|---|---|")
        for cand in r["candidates"]:
            p = ", ".join(f"{k} {v:.4g}" for k, v in cand["params"].items())
            b = cand["B10"]
            L.append(f"| {cand['family']} | {p} | {cand['loglik']:.2f} | {cand['aic']:.2f} | {cand['delta_aic']:.2f} | "
                     f"{_num(b['estimate'])} | {_num(b['ci'][0])} - {_num(b['ci'][1])} |")
        ch = next(cand for cand in r["candidates"] if cand["family"] == r["chosen"])
        L.append(f"\nChosen: **{ch['family']}** (the family of lower AIC; a Weibull location only where a "
                 f"likelihood-ratio test asks for it).\n\n| B-life | sun revolutions | {c} % interval (Wald, log scale) "
                 "| hours |\n|---|---|---|---|")
        for k in lifelib.B_FRACTIONS:
            L.append(_b_row(k, ch[k], hpc, r["horizon"]))
    if s["failure_modes"]:
        L.append("\nFailure modes: " + ", ".join(f"{k} {v}" for k, v in s["failure_modes"].items()) + ".")
    sob = s["sensitivity"]["sobol"]
    L.append("\n## Sensitivity\n")
    if "note" in sob:
        L.append(f"Sobol indices: {sob['note']}.")
    for key in ("k_free_life", "wear", "life"):
        if key in sob:
            o = sob[key]
            L.append(f"Sobol indices of {o['output']} (Saltelli design, n = {o['n']}, {c} % bootstrap intervals):\n")
            L.append("| input | first order | interval | total order | interval |\n|---|---|---|---|---|")
            f3 = lambda x: "-" if x is None else f"{x:.3f}"  # noqa: E731  None: a degenerate bootstrap
            for i, name in enumerate(sob["inputs"]):
                lo1, hi1 = o["first_order_ci"][i]
                lo2, hi2 = o["total_order_ci"][i]
                L.append(f"| {name} | {f3(o['first_order'][i])} | {f3(lo1)} - {f3(hi1)} | "
                         f"{f3(o['total_order'][i])} | {f3(lo2)} - {f3(hi2)} |")
            L += [f"\n{note}" for note in _sobol_notes(o, sob["inputs"])]
            L.append("")
    sp = s["sensitivity"]["spearman"]
    if sp:
        L.append("| input | Spearman rho with life (biased toward 0 by censoring) | p |\n|---|---|---|")
        for k, v in sp.items():
            L.append(f"| {k} | {v['spearman']:+.3f} | {v['p_value']:.2g} |")
    if ki.get("applied"):
        L.append("\nRead first the B-lives with the wear coefficient integrated out: exact in k, their intervals carry "
                 "only the sampling of the other inputs; Kaplan-Meier is the distribution-free check beside them.")
    L.append("\nRead first the Kaplan-Meier B-lives among the sampled estimates: they assume no distribution. "
             "A parametric B-life is worth more "
             "only where its candidate follows the Kaplan-Meier curve (reliability.png, probability.png) and no "
             "warning above says otherwise; a B-life beyond the horizon is not known from this campaign.")
    if s["figures"]:
        L.append("\nFigures: " + ", ".join(f"`{f}`" for f in s["figures"]) + ".")
    return "\n".join(L) + "\n"
