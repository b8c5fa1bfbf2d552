"""The k-integrated life statistics of :mod:`taichi_wear.campaign.kscale` on synthetic k-free
lives: exactness for a fixed and an empirical k, the estimate and its bootstrap interval
against a truth by quadrature (a seeded coverage study), the censoring edges, when the
integration applies, and k's exact share of the variance of ln(life) against a brute-force
pick-freeze split.  No Taichi: every input is drawn here.

Units: life in sun revolutions, Lambda (k-free life) in m^2 rev/N, k in m^2/N.
"""

import math

import numpy as np
import pytest
from scipy import integrate, optimize

from taichi_wear.campaign import kscale as K
from taichi_wear.campaign.spec import Empirical, Fixed, LogNormal, Normal, TruncatedNormal, Uniform, parse_spec
from taichi_wear.choices import WEAR_MODELS

TABLE3 = [2.74e-15, 1.67e-15, 1.19e-15, 1.83e-15, 1.79e-15, 1.67e-15, 1.75e-15, 1.49e-15]  # a repeated value
K_LOGNORMAL = LogNormal(distribution="lognormal", median=1.7e-15, sigma=0.22)
HORIZON = 1e9  # a cycle limit [rev] far beyond every life here, unless a test says otherwise

# The synthetic law of the k-free life: Lambda = A (1 + B mu), mu ~ U(0.1, 0.2) standing for
# the friction coefficient; it spans 9 %, k's lognormal about +-40 % (2 sigma).
A, B, MU = 1e-10, 1.0, (0.1, 0.2)


def synthetic_lambda(n, rng):
    return A * (1 + B * rng.uniform(*MU, n))


def true_cdf(L, kd):
    """F(L) = E_mu[P(k >= Lambda(mu) / L)] by quadrature over mu."""
    f = lambda mu: kd.sf(A * (1 + B * mu) / L) / (MU[1] - MU[0])  # noqa: E731
    return integrate.quad(f, *MU, epsabs=1e-14, epsrel=1e-13)[0]


def true_b_life(p, kd):
    lo, hi = A * (1 + B * MU[0]) / kd.isf(p), A * (1 + B * MU[1]) / kd.isf(p)
    return optimize.brentq(lambda L: true_cdf(L, kd) - p, lo, hi, xtol=1e-9, rtol=1e-14)


def delta_sd(p, n, kd):
    """Standard deviation of the k-integrated B_p from n independent mu (delta method):
    F_hat(L*) is a mean of n terms P(k >= Lambda_i / L*), and B_p moves by dF / f(L*)."""
    L = true_b_life(p, kd)
    g = lambda mu, e=1: kd.sf(A * (1 + B * mu) / L) ** e / (MU[1] - MU[0])  # noqa: E731
    var = integrate.quad(lambda mu: g(mu, 2), *MU)[0] - integrate.quad(g, *MU)[0] ** 2
    h = 1e-6 * L
    dens = (true_cdf(L + h, kd) - true_cdf(L - h, kd)) / (2 * h)
    return math.sqrt(var / n) / dens


# --- the distribution of k ----------------------------------------------------------------

def test_k_distributions_sf_includes_the_atom_and_log_variance():
    kd = K.k_distribution(Empirical(distribution="empirical", values=TABLE3))
    v = np.array(TABLE3)
    for x in [*TABLE3, 1e-16, 1.7e-15, 3e-15]:
        assert kd.sf(x) == pytest.approx(np.mean(v >= x), abs=1e-15)   # P(k >= x), the atom included
    for q in (0.1, 0.25, 0.5, 0.9, 1.0):
        assert kd.ppf(q) == np.quantile(v, q, method="inverted_cdf")
    assert kd.log_variance == pytest.approx(np.var(np.log(v)), rel=1e-14)
    fx = K.k_distribution(Fixed(distribution="fixed", value=2e-15))
    assert fx.sf(2e-15) == 1.0 and fx.sf(np.nextafter(2e-15, 1)) == 0.0 and fx.log_variance == 0.0

    # the quadrature of Var(ln k) against closed forms: lognormal sigma^2; uniform on [a, b]
    ln = K.k_distribution(K_LOGNORMAL)
    assert K.ContinuousK(ln.dist).log_variance == pytest.approx(0.22 ** 2, rel=1e-9)
    a, b = 1e-15, 3e-15
    mean = lambda F: (F(b) - F(a)) / (b - a)  # noqa: E731
    m1 = mean(lambda x: x * np.log(x) - x)
    m2 = mean(lambda x: x * np.log(x) ** 2 - 2 * x * np.log(x) + 2 * x)
    un = K.k_distribution(Uniform(distribution="uniform", low=a, high=b))
    assert un.log_variance == pytest.approx(m2 - m1 * m1, rel=1e-9)
    # normal and truncated normal: against a large sample, to 5 standard errors of its variance
    rng = np.random.default_rng(7)
    for d in (Normal(distribution="normal", mean=1.8e-15, std=3e-16),
              TruncatedNormal(distribution="truncated_normal", mean=1.8e-15, std=6e-16, low=1e-15, high=3e-15)):
        kd = K.k_distribution(d)
        y = np.log(kd.dist.rvs(400_000, random_state=rng))
        se = np.sqrt(np.var((y - y.mean()) ** 2) / len(y))
        assert abs(kd.log_variance - np.var(y)) < 5 * se
    with pytest.raises(ValueError, match="grid"):
        K.k_distribution(parse_spec(_spec({"distribution": "grid", "values": [1e-15]})).inputs[K.K_INPUT])


# --- exactness for a discrete k ----------------------------------------------------------------

def test_fixed_k_is_the_plain_ecdf():
    rng = np.random.default_rng(1)
    lam = A * np.exp(rng.normal(0, 0.3, 40))
    k = 1.9e-15
    kd = K.k_distribution(Fixed(distribution="fixed", value=k))
    res = K.b_lives(lam, None, kd, HORIZON, n_boot=300, seed=3)
    for name, p in K.B_FRACTIONS.items():
        ecdf_q = np.quantile(lam / k, p, method="inverted_cdf")      # inf{L : ECDF(L) >= p}
        assert res.lives[name]["estimate"] == pytest.approx(ecdf_q, rel=1e-12)
        # every bootstrap replicate is the ECDF quantile of its resampled lives
        counts = K.bootstrap_counts(len(lam), 300, 3)
        rep = [np.quantile(np.repeat(lam / k, c), p, method="inverted_cdf") for c in counts]
        np.testing.assert_allclose(res.replicates[name], rep, rtol=1e-12)
    L = np.sort(lam / k)
    mid = np.r_[L[0] / 2, (L[1:] + L[:-1]) / 2, 2 * L[-1]]
    np.testing.assert_allclose(K.integrated_reliability(lam, None, kd, mid),
                               1 - np.mean(L[None, :] <= mid[:, None], axis=1), atol=1e-12)


def test_empirical_k_is_the_exact_mixture():
    rng = np.random.default_rng(2)
    n = 25
    lam = synthetic_lambda(n, rng)
    kd = K.k_distribution(Empirical(distribution="empirical", values=TABLE3))
    lives = (lam[:, None] / np.array(TABLE3)[None, :]).ravel()          # all n x m combinations
    F_bf = lambda L: np.mean(lives[None, :] <= np.atleast_1d(L)[:, None], axis=1)  # noqa: E731
    atoms = np.unique(lives)
    L = np.r_[atoms[0] / 2, (atoms[1:] + atoms[:-1]) / 2, 2 * atoms[-1], rng.uniform(atoms[0], atoms[-1], 50)]
    R = K.integrated_reliability(lam, None, kd, L)
    np.testing.assert_allclose(R, 1 - F_bf(L), atol=1e-12)
    # ... which is the defining sum (1/n) sum_i P(k >= Lambda_i / L) away from the atoms
    np.testing.assert_allclose(R, 1 - kd.sf(lam[None, :] / L[:, None]).mean(axis=1), atol=1e-12)
    res = K.b_lives(lam, None, kd, HORIZON, n_boot=200)
    b10 = res.lives["B10"]["estimate"]
    assert b10 in lives                                                 # an atom of the mixture
    assert F_bf(b10)[0] >= 0.1 > F_bf(atoms[atoms < b10][-1])[0]          # ... the first reaching 10 %
    assert b10 == np.quantile(lives, 0.1, method="inverted_cdf")
    lo, hi = res.lives["B10"]["ci"]
    assert lo <= b10 <= hi and lo in lives and hi in lives


# --- continuous k: the estimate, the vectorised bootstrap, the horizon and censoring -----------

def test_lognormal_estimate_from_16_samples_against_quadrature():
    """Tolerance: 4 standard deviations of the estimate (delta method from the law itself,
    about 0.3 % here), which a normal estimate exceeds with probability 6e-5; the seeded draw
    is one such estimate.  The bootstrap's relative standard error estimates that same
    deviation; from 16 samples it lies within a factor 2 of it (a standard deviation from 15
    degrees of freedom is below half or above twice its value with probability ~1e-3)."""
    kd = K.k_distribution(K_LOGNORMAL)
    n = 16
    lam = synthetic_lambda(n, np.random.default_rng(3))
    res = K.b_lives(lam, None, kd, HORIZON)
    for name, p in K.B_FRACTIONS.items():
        truth, sd = true_b_life(p, kd), delta_sd(p, n, kd)
        est = res.lives[name]["estimate"]
        assert abs(est - truth) < 4 * sd, (name, est, truth, sd)
        assert 0.5 < res.lives[name]["rel_se"] * est / sd < 2.0
    np.testing.assert_allclose(K.integrated_reliability(lam, None, kd, [res.lives["B10"]["estimate"]]), 0.9,
                               atol=1e-12)


@pytest.mark.parametrize("dist", [K_LOGNORMAL, Uniform(distribution="uniform", low=1.2e-15, high=2.6e-15),
                                  TruncatedNormal(distribution="truncated_normal", mean=1.8e-15, std=6e-16,
                                                  low=1e-15, high=3e-15)])
def test_vectorised_replicates_equal_brentq_on_each(dist):
    """The shared-grid bootstrap solves each replicate's F_b(L) = p as brentq does, including
    a uniform or truncated k, whose sf has kinks, and widely spread k-free lives."""
    kd = K.k_distribution(dist)
    rng = np.random.default_rng(4)
    for lam in (synthetic_lambda(64, rng), A * np.exp(rng.normal(0, 0.8, 200))):
        counts = K.bootstrap_counts(len(lam), 12, 5)
        counts[0] = 1                                                   # the sample itself
        for p in (0.01, 0.1, 0.5):
            fast = K._continuous_quantiles(lam, counts, kd, p, HORIZON)
            slow = [K._continuous_estimate(lam, c.astype(float), kd, p, HORIZON) for c in counts]
            np.testing.assert_allclose(fast, slow, rtol=1e-7)


def test_b_lives_beyond_the_horizon_and_censoring_edges():
    kd = K.k_distribution(K_LOGNORMAL)
    lam = synthetic_lambda(32, np.random.default_rng(6))
    full = K.b_lives(lam, None, kd, HORIZON, n_boot=200)
    # a cycle limit between B10 and B50: B50 is reported as "> horizon", as Kaplan-Meier does
    limit = 0.5 * (full.lives["B10"]["ci"][1] + full.lives["B50"]["ci"][0])
    cut = K.b_lives(lam, None, kd, limit, n_boot=200)
    assert cut.lives["B50"] == {**cut.lives["B50"], "estimate": None, "censored_by_horizon": True, "exceeds": limit}
    assert cut.lives["B50"]["ci"][1] is None
    assert cut.lives["B10"]["estimate"] == pytest.approx(full.lives["B10"]["estimate"], rel=1e-12)

    # censored at the horizon of k_free_horizon (cycle_limit * k_(1 - 1e-6)): F's two edges
    # differ by at most 1e-6 below the cycle limit, and no B-life moves noticeably
    cycle_limit = 8e4
    lam_max = K.k_free_horizon(kd, cycle_limit)
    lc = lam.copy()
    cens = np.zeros(len(lam), bool)
    cens[:4] = True
    lc[cens] = lam_max
    res = K.b_lives(lc, cens, kd, cycle_limit, n_boot=200)
    assert 0 < res.censored_gap <= 1e-6 * 4 / 32 * (1 + 1e-9)
    assert not any(b["censoring_matters"] for b in res.lives.values())
    L = np.linspace(1e4, cycle_limit, 30)
    gap = K.integrated_reliability(lc, cens, kd, L, edge="optimistic") - K.integrated_reliability(lc, cens, kd, L)
    assert np.all(gap >= 0) and gap.max() <= res.censored_gap * (1 + 1e-9)
    # censored early (at half their k-free life): the conservative B-lives come out shorter
    lc[cens] = lam[cens] / 2
    res = K.b_lives(lc, cens, kd, cycle_limit, n_boot=200)
    b = res.lives["B10"]
    assert b["estimate"] < b["estimate_optimistic"] and b["censoring_matters"]
    # an empirical k: the two edges are the exact mixtures with the censored samples' lives at
    # their horizon (conservative) and at infinity (optimistic)
    kd8 = K.k_distribution(Empirical(distribution="empirical", values=TABLE3))
    res = K.b_lives(lc, cens, kd8, HORIZON, n_boot=50)
    lives = lc[:, None] / np.array(TABLE3)[None, :]
    for name, p in K.B_FRACTIONS.items():
        assert res.lives[name]["estimate"] == np.quantile(lives, p, method="inverted_cdf")
        assert res.lives[name]["estimate_optimistic"] == np.quantile(np.where(cens[:, None], np.inf, lives), p,
                                                                     method="inverted_cdf")
    # ... and censored just above cycle_limit * max(k) they add nothing below the limit
    lc[cens] = K.k_free_horizon(kd8, cycle_limit)
    assert K.b_lives(lc, cens, kd8, cycle_limit, n_boot=50).censored_gap == 0.0


def test_samples_for_precision_follows_the_square_root_law():
    """From n = 64, the samples asked for half the B10 interval's relative half-width are
    4 n; a fresh campaign of that size gives the target to the scatter of two bootstrap
    half-widths (each about 1 / sqrt(2 n) relative: sqrt(1/128 + 1/512) = 0.1 for the ratio;
    0.07 in 100 seeded repetitions): within [0.7, 1.3] of it, 3 such deviations."""
    kd = K.k_distribution(K_LOGNORMAL)
    rng = np.random.default_rng(8)
    first = K.b_lives(synthetic_lambda(64, rng), None, kd, HORIZON, fractions={"B10": 0.1})
    lo, hi = first.lives["B10"]["ci"]
    target = 0.5 * (hi - lo) / (2 * first.lives["B10"]["estimate"])
    n2 = first.samples_for_precision(target)["B10"]
    assert n2 == pytest.approx(4 * 64, abs=1)
    second = K.b_lives(synthetic_lambda(n2, rng), None, kd, HORIZON, fractions={"B10": 0.1})
    lo, hi = second.lives["B10"]["ci"]
    assert 0.7 < (hi - lo) / (2 * second.lives["B10"]["estimate"]) / target < 1.3


@pytest.mark.study
def test_bootstrap_interval_coverage_study():
    """Coverage of the 90 % percentile-bootstrap interval of B10 over 300 seeded replications
    of n = 16 samples of the synthetic law, against the quadrature truth.  A percentile
    interval from 16 samples undercovers slightly (its spread is a plug-in estimate); its
    coverage is near 0.88, and 300 replications scatter it by sqrt(0.88 * 0.12 / 300) =
    0.019: [0.80, 0.97] is more than 4 such deviations either side."""
    kd = K.k_distribution(K_LOGNORMAL)
    truth = true_b_life(0.1, kd)
    rng = np.random.default_rng(2020)
    hits = 0
    reps = 300
    for r in range(reps):
        lo, hi = K.b_lives(synthetic_lambda(16, rng), None, kd, HORIZON, fractions={"B10": 0.1},
                           seed=r).lives["B10"]["ci"]
        hits += lo <= truth <= hi
    assert 0.80 <= hits / reps <= 0.97, hits / reps


# --- when it applies, and k's share of the variance --------------------------------------------

def _spec(k=None, wear_model="improved", samples=4):
    inputs = {"friction_coefficient": {"distribution": "uniform", "low": 0.1, "high": 0.2}}
    if k is not None:
        inputs[K.K_INPUT] = k
    return {"name": "t", "samples": samples, "seed": 1, "life": {"wear_limit_m": 8e-6},
            "inputs": inputs, "simulation": {"wear_model": wear_model}}


def test_applicable_says_why(monkeypatch):
    assert set(WEAR_MODELS) <= K.linear_in_k_wear_models()   # every wear model of today is linear in k
    for d in ({"distribution": "fixed", "value": 1.8e-15}, {"distribution": "empirical", "values": TABLE3},
              {"distribution": "lognormal", "median": 1.7e-15, "sigma": 0.2},
              {"distribution": "normal", "mean": 1.8e-15, "std": 2e-16},
              {"distribution": "truncated_normal", "mean": 1.8e-15, "std": 4e-16, "low": 1e-15, "high": 3e-15},
              {"distribution": "uniform", "low": 1e-15, "high": 3e-15},
              {"distribution": "fit", "data": TABLE3}):
        assert K.applicable(parse_spec(_spec(d))) == (True, "")
    ok, why = K.applicable(parse_spec(_spec(None)))
    assert not ok and "not a sampled input" in why
    ok, why = K.applicable(parse_spec(_spec({"distribution": "grid", "values": [1e-15, 2e-15]})))
    assert not ok and "grid" in why
    ok, why = K.applicable(parse_spec(_spec({"distribution": "listed", "values": [1e-15, 2e-15, 1.5e-15, 1.2e-15]})))
    assert not ok and "listed" in why
    from dataclasses import replace

    from taichi_wear.wear.laws import WEAR_LAWS

    # as if classic had a threshold: its law says it is not linear in k
    monkeypatch.setitem(WEAR_LAWS, "classic", replace(WEAR_LAWS["classic"], linear_in_k=False))
    ok, why = K.applicable(parse_spec(_spec({"distribution": "lognormal", "median": 1.7e-15, "sigma": 0.2},
                                            wear_model="classic")))
    assert not ok and "'classic' is not linear in k" in why


@pytest.mark.parametrize("dist", [LogNormal(distribution="lognormal", median=1.7e-15, sigma=0.03),
                                  Uniform(distribution="uniform", low=1.6e-15, high=1.8e-15),
                                  Empirical(distribution="empirical", values=[1.62e-15, 1.7e-15, 1.75e-15])])
def test_exact_k_share_against_a_pick_freeze_split(dist):
    """Brute force on ln L = ln Lambda(mu) - ln k: k's first-order index by pick-freeze
    (Cov(Y(mu, k), Y(mu', k)) / Var Y) and total index by Jansen's estimator
    (E[(Y(mu, k) - Y(mu, k'))^2] / 2 Var Y), each within 4 of its standard errors of the exact
    share (Var(ln Lambda) of the law by quadrature)."""
    kd = K.k_distribution(dist)
    rng = np.random.default_rng(9)
    N = 200_000
    draw_k = lambda: (kd.dist.rvs(N, random_state=rng) if not kd.discrete  # noqa: E731
                      else rng.choice(kd.values, N))
    mu, mu2, k, k2 = rng.uniform(*MU, N), rng.uniform(*MU, N), draw_k(), draw_k()
    y = lambda m, kk: np.log(A * (1 + B * m)) - np.log(kk)  # noqa: E731
    ya, yc, yt = y(mu, k), y(mu2, k), y(mu, k2)
    var = np.var(np.r_[ya, yc])
    first_terms = (ya - ya.mean()) * (yc - yc.mean()) / var
    total_terms = (ya - yt) ** 2 / (2 * var)
    w = 1 / (MU[1] - MU[0])
    m1 = integrate.quad(lambda m: np.log(A * (1 + B * m)) * w, *MU)[0]
    m2 = integrate.quad(lambda m: np.log(A * (1 + B * m)) ** 2 * w, *MU)[0]
    exact = K.exact_k_share(kd, m2 - m1 * m1)
    assert 0.2 < exact < 0.9                                            # both shares matter here
    for terms in (first_terms, total_terms):
        assert abs(terms.mean() - exact) < 4 * terms.std() / np.sqrt(N), (terms.mean(), exact)
    assert K.exact_k_share(kd.log_variance, m2 - m1 * m1) == exact
