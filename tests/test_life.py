"""Life statistics on synthetic censored samples of known distributions: Kaplan-Meier
B-lives, censored maximum-likelihood fits recovering their parameters, AIC choosing the
true family, coverage of the B10 interval (seeded studies), the warnings, and Sobol indices
of an analytic function against their closed form."""

import numpy as np
import pytest
from scipy import stats

from taichi_wear.campaign import life as L
from taichi_wear.campaign.sobol import base_size, saltelli_unit, sobol_from_design

WEIBULL = dict(shape=2.5, scale=6e4)
LOGNORMAL = dict(sigma=0.5, median=5e4)


def draw(family, n, censored_fraction, rng, location=0.0):
    """n lives right-censored at the horizon that censors the given expected fraction."""
    if family == "weibull":
        dist = stats.weibull_min(WEIBULL["shape"], loc=location, scale=WEIBULL["scale"])
    else:
        dist = stats.lognorm(LOGNORMAL["sigma"], scale=LOGNORMAL["median"])
    t = dist.rvs(n, random_state=rng)
    horizon = dist.ppf(1 - censored_fraction)
    return np.minimum(t, horizon), t > horizon, dist


def test_kaplan_meier_b_lives_and_horizon():
    rng = np.random.default_rng(1)
    t, c, dist = draw("weibull", 2000, 0.3, rng)
    r = L.life_analysis(t, c)
    for key, p in L.B_FRACTIONS.items():
        b = r["kaplan_meier"][key]
        true = dist.ppf(p)
        assert b["ci"][0] <= true <= b["ci"][1], (key, b, true)
        assert b["estimate"] == pytest.approx(true, rel=0.08)  # n = 2000: a few % sampling error
    # a B-life the horizon censors is reported as such, not extrapolated
    t, c, dist = draw("weibull", 300, 0.95, rng)
    km = L.life_analysis(t, c)["kaplan_meier"]
    assert km["B50"]["censored_by_horizon"] and km["B50"]["estimate"] is None
    assert km["B50"]["exceeds"] == pytest.approx(t.max())


@pytest.mark.study  # 30 censored fits per family
@pytest.mark.parametrize("family,location", [("weibull_2p", 0.0), ("weibull_3p", 1.5e4), ("lognormal", 0.0)])
def test_fit_recovers_parameters(family, location):
    """Over 10 seeded samples (n = 600, 30 % censored) every true parameter lies inside the
    fit's 90 % interval at least 7 times (the odds of fewer for a correct 90 % interval
    are 1.3 %), and the 2-parameter Weibull optimum is scipy's own censored fit."""
    rng = np.random.default_rng(7)
    fam = next(f for f in L.FAMILIES if f.name == family)
    true = dict(LOGNORMAL) if family == "lognormal" else dict(WEIBULL)
    if family == "weibull_3p":
        true["location"] = location
    hits = dict.fromkeys(true, 0)
    for rep in range(10):
        t, c, _ = draw("lognormal" if family == "lognormal" else "weibull", 600, 0.3, rng, location)
        fit = L.fit_family(fam, t, c)
        iv = fit.param_intervals(0.9)
        for k, v in true.items():
            hits[k] += iv[k][0] <= v <= iv[k][1]
        if family == "weibull_2p" and rep == 0:
            beta, _, eta = stats.weibull_min.fit(stats.CensoredData(uncensored=t[~c], right=t[c]), floc=0)
            assert fit.params["shape"] == pytest.approx(beta, rel=1e-4)
            assert fit.params["scale"] == pytest.approx(eta, rel=1e-4)
    assert all(h >= 7 for h in hits.values()), hits


@pytest.mark.study  # 40 model selections
def test_aic_picks_the_true_family():
    """Seeded study: n = 300, 30 % censored, Weibull or lognormal truth, 20 repetitions of
    each; the chosen family (``life.choose``: AIC between the families, a Weibull location
    only by a likelihood-ratio test) is the true one in at least 90 % of the repetitions of
    each truth.  (Letting the 3-parameter Weibull compete by AIC alone failed this: it took
    28 % of the lognormal samples.)"""
    rng = np.random.default_rng(2023)
    for truth in ("weibull", "lognormal"):
        right = 0
        for _ in range(20):
            t, c, _ = draw(truth, 300, 0.3, rng)
            chosen = L.select_model(t, c)
            if _ == 0:  # the lazy selection is the analysis's choice among all candidates
                assert chosen.family.name == L.choose(L.fit_candidates(t, c)).family.name
            right += chosen.family.name.startswith(truth)
        assert right / 20 >= 0.9, (truth, right)


@pytest.mark.study  # 100 censored fits
def test_b10_interval_coverage():
    """Seeded study: the 90 % Wald interval of the Weibull B10 (delta method on log B10)
    covers the true B10 in 80-97 % of 100 repetitions (n = 300, 30 % censored); the
    binomial standard error of a 90 % coverage over 100 draws is 3 %."""
    rng = np.random.default_rng(11)
    fam = next(f for f in L.FAMILIES if f.name == "weibull_2p")
    true = stats.weibull_min(WEIBULL["shape"], scale=WEIBULL["scale"]).ppf(0.1)
    hits = 0
    n_rep = 100
    for _ in range(n_rep):
        t, c, _ = draw("weibull", 300, 0.3, rng)
        lo, hi = L.fit_family(fam, t, c).b_life(0.1, 0.9)["ci"]
        hits += lo <= true <= hi
    assert 0.80 <= hits / n_rep <= 0.97, hits / n_rep


def test_warnings_on_clustered_lives():
    """Lives from a discrete input (8 wear coefficients, as the paper's Table 3) fall in
    clusters: the analysis names the input, and the Weibull B10 lies outside the
    Kaplan-Meier interval, which reads the B10 off the fastest cluster."""
    rng = np.random.default_rng(3)
    table3 = np.array([2.74, 1.67, 1.19, 1.83, 1.79, 1.67, 1.75, 1.49]) * 1e-15
    k = table3[rng.integers(0, 8, 1024)]
    life = 1.07e-10 / k * (1 + 0.01 * rng.standard_normal(1024))  # life ~ 1/k, 1 % scatter
    horizon = 8e4
    cens = life > horizon
    life = np.minimum(life, horizon)
    design = {"wear_coefficient_m2_per_N": k, "friction_coefficient": rng.uniform(0.1, 0.2, 1024)}
    r = L.life_analysis(life, cens, design=design, inputs=list(design))
    text = " ".join(r["warnings"])
    assert "wear_coefficient_m2_per_N" in text and "clusters" in text
    assert "friction_coefficient" not in text
    assert "outside the Kaplan-Meier" in text
    b10 = r["kaplan_meier"]["B10"]["estimate"]
    fastest = 1.07e-10 / 2.74e-15  # 1/8 of the samples have the largest coefficient
    assert b10 == pytest.approx(fastest, rel=0.05)
    # a continuous input draws no cluster warning
    k2 = stats.lognorm(0.218, scale=1.72e-15).rvs(1024, random_state=rng)
    life2 = 1.07e-10 / k2
    r2 = L.life_analysis(np.minimum(life2, 2e5), life2 > 2e5, design={"wear_coefficient_m2_per_N": k2},
                         inputs=["wear_coefficient_m2_per_N"])
    assert not r2["warnings"], r2["warnings"]
    assert r2["chosen"] == "lognormal"  # life ~ 1/k with k lognormal is lognormal


def test_sobol_indices_of_ishigami_match_closed_form():
    """Ishigami function (a = 7, b = 0.1, inputs uniform on [-pi, pi]): the indices have a
    closed form (Ishigami & Homma 1990; Saltelli et al. 2010); each estimate's 90 %
    bootstrap interval, widened by 0.02 for the bias of the estimator at n = 1024, holds it."""
    a, b, d, n = 7.0, 0.1, 3, 1024
    x = -np.pi + 2 * np.pi * saltelli_unit(n * (d + 2), d, seed=5)
    y = np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])
    V = a**2 / 8 + b * np.pi**4 / 5 + b**2 * np.pi**8 / 18 + 0.5
    V1 = 0.5 * (1 + b * np.pi**4 / 5) ** 2
    V2 = a**2 / 8
    V13 = b**2 * np.pi**8 * (1 / 18 - 1 / 50)
    first, total = [V1 / V, V2 / V, 0.0], [(V1 + V13) / V, V2 / V, V13 / V]
    r = sobol_from_design(y, d)
    for i in range(d):
        lo, hi = r["first_order_ci"][i]
        assert lo - 0.02 <= first[i] <= hi + 0.02, (i, first[i], lo, hi)
        lo, hi = r["total_order_ci"][i]
        assert lo - 0.02 <= total[i] <= hi + 0.02, (i, total[i], lo, hi)
    assert base_size(1024, 2) == 256 and base_size(1000, 2) is None


def test_saltelli_design_blocks():
    u = saltelli_unit(8 * 4, 2, seed=1)
    A, B, AB0, AB1 = u[:8], u[8:16], u[16:24], u[24:]
    assert np.array_equal(AB0[:, 0], B[:, 0]) and np.array_equal(AB0[:, 1], A[:, 1])
    assert np.array_equal(AB1[:, 1], B[:, 1]) and np.array_equal(AB1[:, 0], A[:, 0])
