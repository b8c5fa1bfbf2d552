"""Twin experiments of ``taichi-wear update``: does the posterior find a known gearbox?

A seeded study (docs/model.md section 11): truths are drawn from the prior (a second
campaign of the same spec with another seed, kept when alive at the last observation, as
a gearbox in service is); each truth's own stage history gives noisy observations; each
set of observations updates the prior campaign.  Reported per scenario: how often the 90 %
posterior interval of the wear coefficient holds the truth, how much narrower it is than
the prior's, and how much closer the posterior median remaining life comes to the truth's
than the prior's does.

Scenarios: ``wear`` observes the sun's largest wear depth at 2e4 and 4e4 cycles with a
0.2 um standard deviation (profilometry of a flank replica resolves ~0.1-0.5 um);
``vibration`` observes only the s-p DTE standard deviation at the same cycles with a 5 %
relative error (a repeatability assumed for an rms feature at a steady operating point);
``mass`` observes only the set's weighed total mass loss (sun, planets and ring, docs/model.md
section 15) at the same cycles with a multiplicative error of log-std 0.4, a factor 1.5 per
standard deviation: an assumed scatter of the order of the gear wear tests' reproducibility
(tens of percent between laboratories; the ASTM D4998 figures were not checked here).

The truth and the prior come from the same model, so the study checks the statistics, not
the physics; it runs at a coarse resolution (81 flank points, 256 steps per period, 2 um
stages) to keep 2 x 32 updates within minutes on two cores.

    taichi-wear twin --out results/twin [--truths 32] [--json]
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputWarning

PRIOR_SPEC = """
name = "{name}"
description = "twin-experiment prior: the default campaign's inputs at a coarse resolution"
samples = {samples}
seed = {seed}
sampling = "random"
[inputs.wear_coefficient_m2_per_N]
distribution = "lognormal"
median = 1.7229884375486127e-15
sigma = 0.2181076821025136
[inputs.friction_coefficient]
distribution = "uniform"
low = 0.10
high = 0.20
[life]
wear_limit_m = 8e-6
cycle_limit = 2e5
[simulation]
n_profile = 81
steps_per_period = 256
max_increment_m = 2e-6
[outputs]
milestones = [2e4, 4e4]
[execution]
histories_per_shard = {batch}
"""
OBSERVED_AT = (2e4, 4e4)
SCENARIOS = {"wear": {"quantity": "wear_max_sun_m", "std": 2e-7},
             "vibration": {"quantity": "dte_sp_m_std", "relative_std": 0.05},
             "mass": {"quantity": "mass_loss_total_mg", "log_std": 0.4}}
KEY = "wear_coefficient_m2_per_N"


def _campaign(text: str, out: Path, arch: str):
    from ..campaign.run import open_campaign
    from ..campaign.spec import parse_spec

    import tomllib

    spec = parse_spec(tomllib.loads(text))
    if not (out / spec.name / "manifest.json").is_file():
        with warnings.catch_warnings():
            # the twins run a coarse resolution on purpose (81 points, 2 um stages: the study compares
            # posteriors with their own truths, all at that resolution), so the few-stages note is expected
            warnings.filterwarnings("ignore", message=".*stage increments", category=InputWarning)
            with open_campaign(spec, text, out, resume=True) as c:
                c.execute(arch)
    return out / spec.name


def run(out: Path, truths: int = 32, prior_samples: int = 1024, particles: int = 256, min_ess: int = 100,
        seed: int = 2026, arch: str = "cpu", log=lambda s: None, scenarios: tuple = tuple(SCENARIOS)) -> dict:
    """The study over ``scenarios`` (names of :data:`SCENARIOS`); see the module docstring."""
    from ..campaign.analyze import load_result_set
    from .observations import synthesize
    from .run import open_update
    from .settings import SMCSettings

    out = Path(out)
    prior_dir = _campaign(PRIOR_SPEC.format(name="twin_prior", samples=prior_samples, seed=seed, batch=512), out, arch)
    truth_dir = _campaign(PRIOR_SPEC.format(name="twin_truths", samples=2 * truths, seed=seed + 1, batch=2 * truths),
                          out, arch)
    tsamples, tstages, _ = load_result_set(truth_dir)
    alive = (tsamples["life_cycles"] > max(OBSERVED_AT)) | tsamples["censored"]
    chosen = tsamples[alive & (tsamples["status"] == "ok")].head(truths)
    if chosen.empty:
        from ..errors import SpecError

        raise SpecError("--truths", truths, f"none of the {len(tsamples)} truths drawn is alive at the last inspection "
                        f"({max(OBSERVED_AT):g} cycles): ask for more")
    log(f"{len(chosen)} truths alive at {max(OBSERVED_AT):g} cycles ({int((~alive).sum())} of the first "
        f"{len(tsamples)} failed before)")
    settings = SMCSettings(min_ess=min_ess, particles=particles, seed=seed)
    results = {}
    for scenario in scenarios:
        obs_kw = SCENARIOS[scenario]
        rows = []
        for _, t in chosen.iterrows():
            i = int(t["sample_id"])
            path = out / "observations" / f"{scenario}-{i:03d}.toml"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(synthesize(tstages[tstages["sample_id"] == i], [obs_kw["quantity"]], OBSERVED_AT,
                                       seed=seed * 1000 + i, std=obs_kw.get("std"),
                                       relative_std=obs_kw.get("relative_std"), log_std=obs_kw.get("log_std"),
                                       description=f"twin {scenario} {i}"))
            with open_update(prior_dir, path, out / "posteriors", f"{scenario}-{i:03d}", settings, resume=True) as up:
                m = json.loads((up.rs.dir / "manifest.json").read_text()) if (
                    up.rs.dir / "manifest.json").is_file() else up.execute(arch)
            k = m["inputs"][KEY]
            rl_true = float(t["life_cycles"]) - max(OBSERVED_AT) if not t["censored"] else np.nan
            rows.append({"truth": i, "k_true": float(t[KEY]), "post_lo": k["posterior"]["interval"][0],
                         "post_hi": k["posterior"]["interval"][1], "post_median": k["posterior"]["median"],
                         "prior_lo": k["prior"]["interval"][0], "prior_hi": k["prior"]["interval"][1],
                         "rl_true": rl_true, "rl_post": m["remaining_life"]["posterior"]["B50"]["estimate"],
                         "rl_prior": m["remaining_life"]["prior"]["B50"]["estimate"],
                         "ess": m["effective_sample_size"], "prior_ess": m["prior_effective_sample_size"],
                         "rounds": sum(len(s.get("moves", [])) for s in m["steps"])})
            log(f"{scenario} truth {i}: k {t[KEY]:.4g} in [{rows[-1]['post_lo']:.4g}, {rows[-1]['post_hi']:.4g}], "
                f"ESS {m['effective_sample_size']:.0f}, {rows[-1]['rounds']} rounds")
        df = pd.DataFrame(rows)
        results[scenario] = {"observations": obs_kw | {"cycles": list(OBSERVED_AT)}, **metrics(df),
                             "table": df.to_dict(orient="records")}
    return {"truths": int(len(chosen)), "prior_samples": prior_samples, "particles": particles, "min_ess": min_ess,
            "seed": seed, "scenarios": results}


def metrics(df: pd.DataFrame) -> dict:
    """Coverage of the 90 % interval, width ratios, and remaining-life errors."""
    inside = (df["k_true"] >= df["post_lo"]) & (df["k_true"] <= df["post_hi"])
    ratio = (df["prior_hi"] - df["prior_lo"]) / (df["post_hi"] - df["post_lo"])
    e = df.dropna(subset=["rl_true", "rl_post", "rl_prior"])
    post_err = np.sqrt(np.mean((e["rl_post"] - e["rl_true"]) ** 2))
    prior_err = np.sqrt(np.mean((e["rl_prior"] - e["rl_true"]) ** 2))
    from scipy import stats

    n, hits = len(df), int(inside.sum())
    ci = stats.binomtest(hits, n).proportion_ci(0.9)
    return {"coverage": hits / n, "coverage_ci90": [ci.low, ci.high], "covered": hits, "n": n,
            "width_ratio_median": float(ratio.median()), "width_ratio_min": float(ratio.min()),
            "remaining_life_rms_error_posterior": float(post_err), "remaining_life_rms_error_prior": float(prior_err),
            "remaining_life_error_ratio": float(prior_err / post_err), "remaining_life_n": int(len(e)),
            "rounds_mean": float(df["rounds"].mean()), "ess_min": float(df["ess"].min())}
