"""``taichi-wear analyze`` on a posterior result set: prior against posterior for every
sampled input and for life, and the remaining-life curve (keys: docs/outputs.md)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from ..campaign.life import ci_text
from ..errors import SpecError
from .likelihood import reliability_curve


def load_posterior(directory) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    d = Path(directory)
    try:
        manifest = json.loads((d / "manifest.json").read_text())
        post = pd.read_parquet(d / "posterior.parquet")
        prior = pd.read_parquet(d / "prior_weights.parquet")
    except (OSError, ValueError) as exc:
        raise SpecError("directory", str(d), f"not a complete posterior result set ({type(exc).__name__}: "
                        f"{str(exc).splitlines()[0][:200]}); finish it with taichi-wear update ... --resume") from None
    if manifest.get("kind") != "posterior" or manifest.get("status") != "complete":
        raise SpecError("directory", str(d), "not a complete posterior result set")
    return post, prior, manifest


def _fmt(v, scale=1.0, digits=4) -> str:
    return "-" if v is None else f"{v * scale:.{digits}g}"


def summary_lines(m: dict) -> list[str]:
    """The posterior's headline figures, one per line."""
    lines = [f"{m['name']}: {len(m['observations'])} observations, effective sample size "
             f"{m['effective_sample_size']:.0f} ({m['particles']} particles, "
             f"{sum(len(s.get('moves', [])) for s in m['steps'])} refinement rounds)"]
    for k, v in m["inputs"].items():
        p, q = v["prior"], v["posterior"]
        lines.append(f"  {k}: prior median {_fmt(p['median'])} [{_fmt(p['interval'][0])}, {_fmt(p['interval'][1])}]"
                     f" -> posterior {_fmt(q['median'])} [{_fmt(q['interval'][0])}, {_fmt(q['interval'][1])}]")
    alive = m["alive_at_cycles"]
    for which in ("prior", "posterior"):
        r = m["remaining_life"][which]
        parts = []
        for b in ("B10", "B50"):
            x = r[b]
            est = "> horizon" if x["beyond_horizon"] else f"{_fmt(x['estimate'])} cycles ({_fmt(x['estimate_hours'])} h)"
            low, high = ci_text(x, _fmt)
            parts.append(f"{b} {est} [{low}, {high}]")
        lo, hi = r["predictive_interval"]
        parts.append(f"{int(100 * r['confidence'])} % of gearboxes like it between {_fmt(lo)} and "
                     f"{'> horizon' if hi is None else _fmt(hi)} cycles")
        lines.append(f"  remaining life after {alive:g} cycles, {which}: " + "; ".join(parts))
    lines += [f"  warning: {w}" for w in m.get("warnings", [])]
    return lines


def prior_changed(m: dict) -> str | None:
    """Why the prior result set a posterior was computed from is no longer the one on disk
    (a campaign replaced or removed it since: its spec hash differs or it is gone), or None."""
    d, was = Path(m["prior"]["directory"]), m["prior"]["spec_hash"]
    try:
        now = json.loads((d / "manifest.json").read_text()).get("spec_hash")
    except (OSError, ValueError):
        now = None
    if now == was:
        return None
    if now is None:
        return (f"the prior result set {d} is gone or incomplete: this posterior is of the prior of spec hash {was}, "
                "which is no longer on disk")
    return (f"the prior result set {d} was replaced after this posterior was computed (spec hash {was}, now {now}): "
            "the posterior is of the old prior, not of the result set there now; run taichi-wear update again")


def analyze_posterior(directory, plots: bool = True) -> dict:
    """Write analysis.json, analysis.md and the figures of a posterior result set; where its
    prior has been replaced since (:func:`prior_changed`), say so (a warning on stderr and in
    the analysis)."""
    import warnings

    from ..errors import InputWarning
    from ..io import atomic_path

    d = Path(directory)
    post, prior, m = load_posterior(d)
    changed = prior_changed(m)
    if changed is not None:
        warnings.warn(changed, InputWarning, stacklevel=2)
        m = m | {"warnings": [*m.get("warnings", []), changed]}
    summary = {"name": m["name"], "kind": "posterior", "prior": m["prior"], "observations": m["observations"],
               "alive_at_cycles": m["alive_at_cycles"], "effective_sample_size": m["effective_sample_size"],
               "prior_effective_sample_size": m["prior_effective_sample_size"], "log_evidence": m["log_evidence"],
               "inputs": m["inputs"], "remaining_life": m["remaining_life"], "warnings": m["warnings"],
               "confidence": m["confidence"]}
    figures = _plots(d, post, prior, m) if plots else []
    summary["figures"] = [p.name for p in figures]
    with atomic_path(d / "analysis.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=2, allow_nan=False))
    with atomic_path(d / "analysis.md") as tmp:
        tmp.write_text("\n".join([f"# Posterior {m['name']}", "", f"Prior: `{m['prior']['directory']}`, "
                                  f"{m['prior']['samples_used']} samples.", "", "```", *summary_lines(m), "```", ""]))
    return summary


def _plots(d: Path, post, prior, m) -> list[Path]:
    from matplotlib.figure import Figure

    from ..io import save_figures

    inputs = list(m["inputs"])
    w = post["weight"].to_numpy()
    ok = (prior["status"] == "ok").to_numpy()
    figs = {}
    if inputs:
        fig = Figure(figsize=(4.5 * len(inputs), 3.6))
        axes = fig.subplots(1, len(inputs), squeeze=False)
        for ax, k in zip(axes[0], inputs):
            x0, x1 = prior[k].to_numpy(), post[k].to_numpy()
            lo, hi = min(x0.min(), x1.min()), max(x0.max(), x1.max())
            if not hi > lo:  # one value only (a fixed or one-level input)
                lo, hi = lo - 0.5 * abs(lo) - 1e-300, hi + 0.5 * abs(hi) + 1e-300
            bins = np.linspace(lo, hi, 41)
            ax.hist(x0, bins=bins, density=True, alpha=0.45, label="prior")
            ax.hist(x1, bins=bins, weights=w, density=True, alpha=0.6, label="posterior")
            ax.set_xlabel(k)
            ax.legend()
        axes[0][0].set_ylabel("density")
        fig.tight_layout()
        figs["posterior_inputs.png"] = fig
    alive = m["alive_at_cycles"]
    fig = Figure(figsize=(10, 3.8))
    a1, a2 = fig.subplots(1, 2)
    for label, frame, weights in (("prior", prior[ok], np.ones(ok.sum())), ("posterior", post, w)):
        t, R = reliability_curve(frame["life_cycles"], frame["censored"], weights, 0.0)
        a1.step(t, R, where="post", label=label)
        t, R = reliability_curve(frame["life_cycles"], frame["censored"], weights, alive)
        a2.step(t, R, where="post", label=f"{label} (alive at {alive:g})")
    a1.axvline(alive, color="k", lw=0.8, ls=":", label="last observation")
    for b in ("B10", "B50"):
        x = m["remaining_life"]["posterior"][b]
        if x["estimate"] is not None:
            a2.axvline(x["estimate"], color="C1", lw=0.8, ls="--")
    a1.set(xlabel="life [sun revolutions]", ylabel="reliability", title="life")
    a2.set(xlabel="remaining life [sun revolutions]", ylabel="reliability", title="remaining life (posterior B10, B50 dashed)")
    a1.legend()
    a2.legend()
    fig.tight_layout()
    figs["remaining_life.png"] = fig
    return save_figures(figs, d)
