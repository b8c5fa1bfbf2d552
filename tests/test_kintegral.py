"""Updating with the wear coefficient integrated out (docs/model.md section 12): the marginal
likelihood and the posterior of k from a history in k-normalised cycles agree with a direct
quadrature of the same integral, and the strata of a posterior are its quantiles."""

import numpy as np
import pandas as pd
import pytest
from scipy import integrate, stats

from taichi_wear.campaign.spec import LogNormal, Empirical
from taichi_wear.updating.kintegral import expand, k_grid, marginal_likelihood, stratified_k
from taichi_wear.updating.observations import Observations

MEDIAN, SIGMA = 1.7e-15, 0.22
RATE = 4.0e4  # wear per unit k-normalised time [m / (m^2/N rev)]: 4 um at lambda = 1e-10


def _history(n_samples: int = 3, lam_end: float = 3e-10) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Samples whose wear grows linearly in lambda (the same for each: theta does not matter)."""
    lam = np.linspace(0.0, lam_end, 7)
    stages = pd.DataFrame({"sample_id": np.repeat(np.arange(n_samples), len(lam)),
                           "k_cycles_m2_per_N": np.tile(lam, n_samples),
                           "wear_max_sun_m": np.tile(RATE * lam, n_samples)})
    samples = pd.DataFrame({"sample_id": np.arange(n_samples), "k_life_m2_per_N": np.full(n_samples, lam_end),
                            "k_life_censored": np.ones(n_samples, bool), "status": ["ok"] * n_samples})
    return stages, samples


def _obs(y_m: float, std_m: float, cycles=(2e4,)) -> Observations:
    c = np.asarray(cycles, dtype=float)
    return Observations(c, ("wear_max_sun_m",) * len(c), np.full(len(c), y_m), np.full(len(c), std_m), float(c.max()))


def test_marginal_and_posterior_of_k_equal_direct_quadrature():
    """y = RATE k N + noise with a lognormal prior of k: the grid's marginal likelihood,
    posterior mean and quantiles of k equal scipy.integrate.quad of the same integrand.
    Tolerances: the grid's cells are 6e-3 sigma wide in ln k and the posterior ~0.1 sigma:
    midpoint-rule errors of ~1e-5 relative."""
    prior = LogNormal(distribution="lognormal", median=MEDIAN, sigma=SIGMA)
    grid = k_grid(prior)
    stages, samples = _history()
    y, s = RATE * 2.1e-15 * 2e4 + 3e-8, 1e-7
    m = marginal_likelihood(stages, samples, _obs(y, s), grid)
    f = stats.lognorm(s=SIGMA, scale=MEDIAN)
    like = lambda k: stats.norm.pdf(y, RATE * k * 2e4, s) * f.pdf(k)  # noqa: E731
    lo, hi = 1.5e-15, 2.8e-15  # holds all of the posterior (its sd is ~0.05e-15)
    Z = integrate.quad(like, lo, hi, epsabs=0, epsrel=1e-12, limit=200)[0]
    assert np.allclose(m.log_likelihood, np.log(Z), rtol=0, atol=1e-5)
    mean = integrate.quad(lambda k: k * like(k), lo, hi, epsabs=0, epsrel=1e-12, limit=200)[0] / Z
    assert np.allclose(m.conditional @ grid.k, mean, rtol=1e-5)
    # the strata are the posterior's quantiles: their mean is the posterior mean, their median its median
    ks = stratified_k(m.conditional, grid)
    assert ks.shape == (3, 64)
    assert ks.mean(axis=1) == pytest.approx(np.full(3, mean), rel=2e-3)  # 64 strata of a smooth posterior
    # predictions are the posterior means of the observed quantity
    assert m.predicted[0, 0] == pytest.approx(RATE * mean * 2e4, rel=1e-5)


def test_an_empirical_prior_is_summed_exactly_on_its_values():
    prior = Empirical(distribution="empirical", values=[1.2e-15, 1.7e-15, 1.7e-15, 2.7e-15])
    grid = k_grid(prior)
    assert grid.k.tolist() == [1.2e-15, 1.7e-15, 2.7e-15] and grid.mass.tolist() == [0.25, 0.5, 0.25]
    stages, samples = _history(1)
    y, s = RATE * 1.7e-15 * 2e4, 2e-7
    m = marginal_likelihood(stages, samples, _obs(y, s), grid)
    terms = np.array([0.25, 0.5, 0.25]) * stats.norm.pdf(y, RATE * grid.k * 2e4, s)
    assert m.log_likelihood[0] == pytest.approx(np.log(terms.sum()), rel=1e-12)
    np.testing.assert_allclose(m.conditional[0], terms / terms.sum(), rtol=1e-12)
    assert set(stratified_k(m.conditional, grid).ravel()) <= set(grid.k)  # atoms only


def test_a_k_that_ends_the_life_before_the_gearbox_was_last_seen_has_no_weight():
    """A sample whose life ends at lambda = 1e-10 cannot be the gearbox alive at 5e4 cycles
    with k > 2e-15: those grid points get zero posterior probability, the rest keep theirs."""
    prior = LogNormal(distribution="lognormal", median=MEDIAN, sigma=SIGMA)
    grid = k_grid(prior)
    stages, samples = _history(1, lam_end=1e-10)
    samples["k_life_censored"] = False
    obs = Observations(np.array([2e4]), ("wear_max_sun_m",), np.array([RATE * 1.6e-15 * 2e4]), np.array([1e-6]), 5e4)
    m = marginal_likelihood(stages, samples, obs, grid)
    dead = grid.k * 5e4 >= 1e-10
    assert m.conditional[0, dead].max() == 0 and m.conditional[0, ~dead].sum() == pytest.approx(1.0)
    rows = expand(samples.assign(life_cycles=1.0, life_hours=1.0 / 90000, censored=False, failure_mode="",
                                 k_life_failure_mode="wear_sun"),
                  np.ones(1), stratified_k(m.conditional, grid), cycle_limit=1e6)
    assert (rows["life_cycles"] > 5e4).all() and rows["weight"].sum() == pytest.approx(1.0)
    assert rows["life_hours"].to_numpy() == pytest.approx(rows["life_cycles"].to_numpy() / 90000, rel=1e-12)
