"""Likelihood weighting of a campaign's samples by observations, and the weighted
statistics of a posterior (docs/model.md section 11).

Each sample's stage rows are read at the observed cycles by the one reading rule of
:mod:`taichi_wear.coupled.history` (the rule of the campaign's milestone columns too): linear
in cycles between its stage starts, exact for the wear of a point, whose increment across a
stage is linear in cycles (every stage update, relax, AB2 or Euler, applies one mean rate, docs/model.md section 6), and
accurate to the stage length squared for the dynamic statistics.  A sample whose life ended before the
gearbox was last known in service (``alive_at_cycles``), or that diverged, has likelihood
zero: the gearbox that was measured was still running.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from ..coupled.history import CYCLES, stage_histories
from .observations import Observations

CONFIDENCE = 0.9  # level of every interval, as in the life analysis


def sample_histories(stages: pd.DataFrame, sample_ids, obs: Observations, axis: str = CYCLES):
    """Each sample's stage rows as the observations read them: yields (row of the sample in
    ``sample_ids``, {quantity: observation indices j}, its
    :class:`~taichi_wear.coupled.history.StageHistory`), the rows of observation j's duty bin."""
    bins = np.asarray(obs.duty_bin)
    for b in np.unique(bins):
        js = np.flatnonzero(bins == b)
        cols = sorted({obs.quantity[j] for j in js})
        by_q = {q: js[np.array([obs.quantity[j] == q for j in js])] for q in cols}  # observations of each column
        for i, h in stage_histories(stages, sample_ids, cols, duty_bin=b, axes=(axis,)):
            yield i, by_q, h


def predict(stages: pd.DataFrame, sample_ids: np.ndarray, obs: Observations) -> np.ndarray:
    """[N, J] the observed quantities of each sample at the observed cycles, by the reading rule
    of :mod:`taichi_wear.coupled.history`; NaN where the sample's history ends before the
    observation (its life ended) or it has no rows.  With a duty cycle, observation j reads the
    rows of its duty bin ``obs.duty_bin[j]``."""
    out = np.full((len(sample_ids), len(obs.cycles)), np.nan)
    for i, by_q, h in sample_histories(stages, sample_ids, obs):
        for q, jq in by_q.items():
            out[i, jq] = h.at(q, obs.cycles[jq])
    return out


def log_likelihood(predicted: np.ndarray, obs: Observations, life_cycles, censored, status) -> np.ndarray:
    """[N] log-likelihood of the observations (independent errors of std ``obs.std_si``, Gaussian
    or multiplicative: :meth:`Observations.log_density`); -inf for a sample that diverged, whose
    history does not reach an observation, or whose life ended at or before ``obs.alive_at_cycles``."""
    ll = np.sum(obs.log_density(predicted), axis=1)
    life_cycles = np.asarray(life_cycles, dtype=float)
    dead = ~np.asarray(censored, dtype=bool) & (life_cycles <= obs.alive_at_cycles)
    bad = dead | (np.asarray(status) != "ok") | ~np.isfinite(ll)
    return np.where(bad, -np.inf, ll)


def normalized(log_w: np.ndarray) -> np.ndarray:
    """Weights summing to one from log-weights (-inf: weight zero)."""
    log_w = np.asarray(log_w, dtype=float)
    top = np.max(log_w)
    if not np.isfinite(top):
        return np.zeros_like(log_w)
    w = np.exp(log_w - top)
    return w / w.sum()


def ess(log_w: np.ndarray) -> float:
    """Kish's effective sample size 1 / sum(w^2) of normalized weights (0 if all vanish)."""
    w = normalized(log_w)
    s = float(np.sum(w**2))
    return 1.0 / s if s > 0 else 0.0


def log_evidence(log_w: np.ndarray) -> float:
    """ln of the mean likelihood over the prior samples: the marginal likelihood of the
    observations under the campaign's prior (importance sampling estimate)."""
    log_w = np.asarray(log_w, dtype=float)
    top = np.max(log_w)
    if not np.isfinite(top):
        return -np.inf
    return float(top + np.log(np.mean(np.exp(log_w - top))))


def weighted_quantile(x: np.ndarray, w: np.ndarray, q) -> np.ndarray:
    """Quantiles of the weighted empirical distribution: the smallest x whose cumulative
    weight reaches q (the inverse of the weighted ECDF, type 1 of Hyndman & Fan 1996)."""
    x, w = np.asarray(x, dtype=float), np.asarray(w, dtype=float)
    order = np.argsort(x, kind="stable")
    x, cw = x[order], np.cumsum(w[order])
    cw /= cw[-1]
    idx = np.searchsorted(cw, np.atleast_1d(q) * (1 - 1e-12), side="left")
    return x[np.minimum(idx, len(x) - 1)]


def summary(x: np.ndarray, w: np.ndarray, confidence: float = CONFIDENCE) -> dict:
    """Mean, standard deviation, median and central interval of a weighted sample."""
    x, w = np.asarray(x, dtype=float), np.asarray(w, dtype=float) / np.sum(w)
    mean = float(np.sum(w * x))
    a = (1 - confidence) / 2
    lo, med, hi = weighted_quantile(x, w, [a, 0.5, 1 - a])
    return {"mean": mean, "std": float(np.sqrt(np.sum(w * (x - mean) ** 2))), "median": float(med),
            "interval": [float(lo), float(hi)]}


def lognormal_of(x: np.ndarray, w: np.ndarray, confidence: float = CONFIDENCE) -> dict:
    """The lognormal of a weighted positive sample by its weighted moments of ln x (the weighted
    maximum-likelihood lognormal): ``median`` = exp(mean ln x), ``sigma`` = std of ln x, and the
    check of the fit, the sample's central interval beside the lognormal's
    (``interval``, ``fitted_interval``), so that a user sees where the posterior is not lognormal."""
    from scipy import stats

    x, w = np.asarray(x, dtype=float), np.asarray(w, dtype=float) / np.sum(w)
    if np.any(x <= 0):
        raise ValueError("a lognormal needs positive values")
    ln = np.log(x)
    mu = float(np.sum(w * ln))
    sigma = float(np.sqrt(np.sum(w * (ln - mu) ** 2)))
    a = (1 - confidence) / 2
    lo, hi = weighted_quantile(x, w, [a, 1 - a])
    fit = stats.lognorm(s=sigma, scale=np.exp(mu)) if sigma > 0 else None
    fitted = [float(fit.ppf(a)), float(fit.ppf(1 - a))] if fit is not None else [float(np.exp(mu))] * 2
    return {"median": float(np.exp(mu)), "sigma": sigma, "interval": [float(lo), float(hi)], "fitted_interval": fitted}


def remaining_life(life_cycles, censored, w, alive_at_cycles: float, cycle_limit: float, hours_per_cycle: float,
                   n_eff: float, confidence: float = CONFIDENCE) -> dict:
    """The distribution of the life that remains after ``alive_at_cycles``, conditional on
    survival to it, from weighted samples: its B10 and median (B50) with intervals, and
    its central predictive interval (where the remaining life of this gearbox lies with
    probability ``confidence``; None: beyond the horizon).

    A sample alive at the horizon is right-censored there (remaining life > cycle_limit -
    alive_at_cycles); every censoring time is that one, so the weighted ECDF of the failures
    is the Kaplan-Meier estimate.  The interval of a B-life is the order-statistic interval
    of a quantile (the binomial one, as in the Kaplan-Meier band for equal weights) with the
    Kish effective sample size ``n_eff`` in place of n: the Monte-Carlo uncertainty of the
    estimate from these samples.

    Its lower end is the quantile p - z sqrt(p (1 - p) / n_eff) of the samples.  Where that is
    <= 0 (n_eff < z^2 (1 - p) / p: 24 for B10 at 90 %), no order statistic bounds the B-life
    from below at this confidence: the samples cannot rule out a B-life below the smallest
    life they hold.  Then the lower end is None and ``ci_open_below`` is that smallest life
    (the lower end lies below it).  Neither 0 (a bound no sample says anything about, shown as
    if it were one) nor the smallest life (an interval [min, ...] covers less than stated: at
    n_eff = 16 the smallest of 16 lies below the B10 with probability 1 - 0.9^16 = 0.81, not
    0.95) would be the interval of the stated confidence."""
    life = np.asarray(life_cycles, dtype=float)
    cens = np.asarray(censored, dtype=bool)
    w = np.asarray(w, dtype=float)
    alive = (life > alive_at_cycles) | cens
    w = np.where(alive, w, 0.0)
    if w.sum() <= 0:
        raise ValueError("no sample survives to the last observation")
    w = w / w.sum()
    rem = life - alive_at_cycles
    horizon = cycle_limit - alive_at_cycles
    fail = ~cens
    order = np.argsort(rem[fail], kind="stable")
    t = rem[fail][order]
    F = np.cumsum(w[fail][order])
    z = stats.norm.ppf(0.5 + confidence / 2)
    held = t[w[fail][order] > 0]
    smallest = float(held[0]) if len(held) else float(horizon)  # the smallest remaining life of weight > 0

    def at(p):
        i = np.searchsorted(F, p * (1 - 1e-12), side="left")
        return float(t[i]) if i < len(t) else None

    def b_life(p):
        half = z * np.sqrt(p * (1 - p) / max(n_eff, 1.0))
        est, hi = at(p), at(min(p + half, 1.0))
        bounded = p - half > 0  # else no order statistic bounds it from below (docstring)
        lo = at(p - half) if bounded else None
        hours = (lambda v: None if v is None else v * hours_per_cycle)
        return {"estimate": est, "ci": [lo, hi], "ci_open_below": None if bounded else smallest,
                "beyond_horizon": est is None, "estimate_hours": hours(est), "ci_hours": [hours(lo), hours(hi)]}

    a = (1 - confidence) / 2
    return {"alive_at_cycles": float(alive_at_cycles), "horizon": float(horizon), "confidence": confidence,
            "n_eff": float(n_eff), "probability_fails_by_horizon": float(F[-1]) if len(F) else 0.0,
            "B10": b_life(0.10), "B50": b_life(0.50),
            # the spread of the remaining life itself (the posterior predictive), not of an estimate
            "predictive_interval": [at(a), at(1 - a)],
            "predictive_interval_hours": [None if v is None else v * hours_per_cycle for v in (at(a), at(1 - a))]}


def reliability_curve(life_cycles, censored, w, alive_at_cycles: float) -> tuple[np.ndarray, np.ndarray]:
    """(remaining cycles, reliability) steps of the weighted remaining-life distribution
    conditional on survival to ``alive_at_cycles`` (as in :func:`remaining_life`)."""
    life = np.asarray(life_cycles, dtype=float)
    cens = np.asarray(censored, dtype=bool)
    w = np.where((life > alive_at_cycles) | cens, np.asarray(w, dtype=float), 0.0)
    w = w / w.sum()
    fail = ~cens & (w > 0)
    order = np.argsort(life[fail], kind="stable")
    t = life[fail][order] - alive_at_cycles
    return np.r_[0.0, t], np.r_[1.0, 1.0 - np.cumsum(w[fail][order])]
