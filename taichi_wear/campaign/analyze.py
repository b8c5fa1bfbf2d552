"""``taichi-wear analyze DIR``: life distribution, reliability, wear progression bands and
sensitivity of a campaign's result set, with plots and a Markdown summary beside the data."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import SpecError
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


def wear_bands(stages: pd.DataFrame, cycle_limit: float, n: int = 50) -> pd.DataFrame:
    """Median and 5-95 % band of the maximum wear (over all flanks) against cycles."""
    cols = [c for c in stages.columns if c.startswith("wear_max_") and c.endswith("_m")]
    grid = np.linspace(0, cycle_limit, n)
    curves = []
    for _, g in stages.groupby("sample_id"):
        g = g.sort_values("cycles")
        w = g[cols].max(axis=1).to_numpy()
        c = g["cycles"].to_numpy()
        curves.append(np.where(grid <= c[-1], np.interp(grid, c, w), np.nan))
    curves = np.array(curves)
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return pd.DataFrame({"cycles": grid, "p05_m": np.nanpercentile(curves, 5, axis=0),
                                 "median_m": np.nanmedian(curves, axis=0),
                                 "p95_m": np.nanpercentile(curves, 95, axis=0),
                                 "samples_alive": np.sum(~np.isnan(curves), axis=0)})


def analyze(directory, plots: bool = True) -> dict:
    from ..io import atomic_path

    d = Path(directory)
    samples, stages, manifest = load_result_set(d)
    spec = manifest["spec_resolved"]
    ok = samples[samples["status"] == "ok"]
    res = lifelib.life_analysis(ok["life_cycles"], ok["censored"])
    hours_per_cycle = float((ok["life_hours"] / ok["life_cycles"]).iloc[0]) if len(ok) else np.nan
    for key in ("B10", "B50"):
        if key in res:
            res[f"{key}_hours"] = res[key] * hours_per_cycle
            res[f"{key}_hours_ci"] = [x * hours_per_cycle for x in res[f"{key}_ci"]]
    inputs = list(spec["inputs"])
    summary = {"name": manifest["name"], "samples": int(len(samples)), "ok": int(len(ok)),
               "diverged": int((samples["status"] != "ok").sum()), "life": res,
               "failure_modes": {str(k): int(v) for k, v in ok.loc[~ok["censored"], "failure_mode"].value_counts().items()},
               "sensitivity": lifelib.sensitivity(ok, inputs), "cycle_limit": spec["life"]["cycle_limit"]}
    bands = wear_bands(stages, spec["life"]["cycle_limit"]) if stages is not None else None
    figures = []
    if plots:
        figures = _plots(d, ok, res, bands)
    summary["figures"] = [p.name for p in figures]
    with atomic_path(d / "analysis.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=2))
    with atomic_path(d / "analysis.md") as tmp:
        tmp.write_text(_markdown(summary, bands))
    return summary


def _plots(d: Path, ok, res, bands) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io import save_figures

    figs = {}
    life, cens = ok["life_cycles"].to_numpy(), ok["censored"].to_numpy()
    if "shape" in res:
        t, s = lifelib.kaplan_meier(life, cens)
        fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
        ax.step(t, s, where="post", label="Kaplan-Meier")
        tt = np.linspace(0, max(life.max(), res["B50"]) * 1.2, 200)
        ax.plot(tt, np.exp(-(tt / res["scale"]) ** res["shape"]), label=f"Weibull beta={res['shape']:.2f}, eta={res['scale']:.3g}")
        ax.axvline(res["B10"], ls=":", color="k", label=f"B10 = {res['B10']:.3g}")
        ax.set(xlabel="life [sun revolutions]", ylabel="reliability", title="reliability")
        ax.legend(fontsize=8)
        figs["reliability.png"] = fig
        fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
        F = 1 - s
        m = (F > 0) & (F < 1)
        ax.plot(np.log(t[m]), np.log(-np.log(1 - F[m])), "o", ms=3, label="Kaplan-Meier")
        tt = np.linspace(np.log(life.min()), np.log(life.max()), 50)
        ax.plot(tt, res["shape"] * (tt - np.log(res["scale"])), label="Weibull fit")
        ax.set(xlabel="ln(life)", ylabel="ln(-ln(1 - F))", title="Weibull plot")
        ax.legend(fontsize=8)
        figs["weibull.png"] = fig
    if bands is not None:
        fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
        ax.fill_between(bands["cycles"], bands["p05_m"] * 1e6, bands["p95_m"] * 1e6, alpha=0.3, label="5-95 %")
        ax.plot(bands["cycles"], bands["median_m"] * 1e6, label="median")
        ax.set(xlabel="sun revolutions", ylabel="max wear depth [um]", title="wear progression")
        ax.legend()
        figs["wear_bands.png"] = fig
    return save_figures(figs, d)


def _markdown(s: dict, bands) -> str:
    L = [f"# Life analysis: {s['name']}\n",
         f"{s['samples']} samples, {s['ok']} ok, {s['diverged']} diverged; cycle limit {s['cycle_limit']:.3g} sun revolutions.\n"]
    r = s["life"]
    L.append(f"Failures {r['failures']}, censored {r['censored']}.")
    if "shape" in r:
        c = int(r["confidence"] * 100)
        L.append("\n| quantity | estimate | " + f"{c} % interval (bootstrap) |\n|---|---|---|")
        L.append(f"| Weibull shape beta | {r['shape']:.3f} | {r['shape_ci'][0]:.3f} - {r['shape_ci'][1]:.3f} |")
        L.append(f"| Weibull scale eta [rev] | {r['scale']:.4g} | {r['scale_ci'][0]:.4g} - {r['scale_ci'][1]:.4g} |")
        L.append(f"| B10 [rev] | {r['B10']:.4g} | {r['B10_ci'][0]:.4g} - {r['B10_ci'][1]:.4g} |")
        L.append(f"| B50 [rev] | {r['B50']:.4g} | {r['B50_ci'][0]:.4g} - {r['B50_ci'][1]:.4g} |")
        L.append(f"| B10 [h] | {r['B10_hours']:.4g} | {r['B10_hours_ci'][0]:.4g} - {r['B10_hours_ci'][1]:.4g} |")
    else:
        L.append(f"\n{r.get('error', '')}")
    if s["failure_modes"]:
        L.append("\nFailure modes: " + ", ".join(f"{k} {v}" for k, v in s["failure_modes"].items()) + ".")
    if s["sensitivity"]:
        L.append("\n| input | Spearman rho with life | p |\n|---|---|---|")
        for k, v in s["sensitivity"].items():
            L.append(f"| {k} | {v['spearman']:+.3f} | {v['p_value']:.2g} |")
    if bands is not None and (bands["samples_alive"] > 0).any():
        last = bands[bands["samples_alive"] > 0].iloc[-1]
        L.append(f"\nWear progression (maximum over flanks, samples still running): median "
                 f"{last['median_m'] * 1e6:.2f} um at {last['cycles']:.3g} revolutions ({int(last['samples_alive'])} samples).")
    if s["figures"]:
        L.append("\nFigures: " + ", ".join(f"`{f}`" for f in s["figures"]) + ".")
    return "\n".join(L) + "\n"
