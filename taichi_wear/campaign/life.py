"""Life statistics of a campaign's right-censored samples, distribution-free first.

* Kaplan-Meier reliability with its pointwise confidence band (``scipy.stats.ecdf`` on
  ``CensoredData``) and the B-lives read from it: B_p is the first life at which the
  estimated reliability falls to 1 - p; its interval is where the band's two edges do.
  A B-life that the horizon (the cycle limit) censors is reported as "> horizon", never
  extrapolated.
* Parametric candidates fitted by censored maximum likelihood: two-parameter Weibull,
  three-parameter Weibull (location, the failure-free life) and lognormal.  The likelihood
  is scipy's (``logpdf`` of the failures plus ``logsf`` of the survivors, Meeker & Escobar,
  *Statistical Methods for Reliability Data*, 1998, Eq. 7.3); it is maximised over
  unconstrained parameters, and its curvature at the optimum (the observed information)
  gives each B-life a Wald interval on the log scale by the delta method (Meeker &
  Escobar Sec. 8.4).  Candidates are ranked by AIC = 2 k - 2 ln L; the reported model is
  the family of lower AIC and a Weibull location only where a likelihood-ratio test asks
  for it (:func:`choose`).
* Checks that say when not to trust a parametric answer: the chosen fit's B10 outside the
  Kaplan-Meier interval, and a life sample made of clusters because an input is discrete.
* Sensitivity: Spearman rank correlations of life (biased toward zero by censoring) and
  variance-based Sobol indices (:mod:`taichi_wear.campaign.sobol`) on an uncensored output.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, stats

B_FRACTIONS = {"B1": 0.01, "B10": 0.10, "B50": 0.50}
CONFIDENCE = 0.90


def _arrays(life, censored):
    life = np.asarray(life, dtype=float)
    censored = np.asarray(censored, dtype=bool)
    if life.shape != censored.shape or life.ndim != 1:
        raise ValueError("life and censored must be 1-d arrays of one length")
    if not np.all(np.isfinite(life)) or np.any(life <= 0):
        raise ValueError("lives must be positive and finite")
    return life, censored


# --- Kaplan-Meier -----------------------------------------------------------------------------

@dataclass
class KaplanMeier:
    times: np.ndarray        # distinct lives, ascending
    reliability: np.ndarray  # S(t) just after each time
    low: np.ndarray          # pointwise confidence band
    high: np.ndarray
    confidence: float
    horizon: float           # the largest life observed (failure or censoring)
    first_failure: float | None = None  # the smallest failure life (None: none failed)
    low_before_first: float = 1.0       # the band's low edge just before it (see kaplan_meier)

    def b_life(self, fraction: float) -> dict:
        """B-life read from the curve: estimate, interval, and whether the horizon censors
        it (then ``estimate`` is None and ``exceeds`` the horizon).  Where the band's low
        edge before the first failure already reaches 1 - fraction, the samples cannot bound
        the B-life from below: the lower end is None and ``ci_open_below`` is the first
        failure, below which it lies (:func:`kaplan_meier`)."""
        target = 1.0 - fraction

        def first(s):
            idx = np.nonzero(s <= target + 1e-12)[0]
            return float(self.times[idx[0]]) if len(idx) else None

        est, lo, hi = first(self.reliability), first(self.low), first(self.high)
        open_below = self.first_failure is not None and self.low_before_first <= target + 1e-12
        if open_below:
            lo = None
        return {"estimate": est, "ci": [lo, hi], "ci_open_below": self.first_failure if open_below else None,
                "censored_by_horizon": est is None, "exceeds": self.horizon if est is None else None}


def ci_text(b: dict, fmt) -> tuple[str, str]:
    """The two ends of a B-life's interval as text (``fmt`` a number formatter): '< x' where the
    samples cannot bound it from below (``ci_open_below``), '> horizon' where the horizon
    censors its upper end."""
    lo, hi = b["ci"]
    low = f"< {fmt(b['ci_open_below'])}" if lo is None and b.get("ci_open_below") is not None else fmt(lo)
    return low, "> horizon" if hi is None else fmt(hi)


def kaplan_meier(life, censored, confidence: float = CONFIDENCE) -> KaplanMeier:
    """Kaplan-Meier reliability (``scipy.stats.ecdf``) with its pointwise Greenwood band
    (``method="log-log"``, which stays inside [0, 1]).

    Before the first failure the estimate is 1 and the Greenwood band is undefined (taken as
    1).  The band there is the exact (Clopper-Pearson) one of no failure among the n at risk,
    whose low edge is (alpha / 2)^(1/n), alpha = 1 - confidence: with n = 16 at 90 % it is
    0.83, so a B10 below the first failure is as consistent with the samples as one above it.
    Where that edge reaches 1 - p, a B_p interval has no lower end the samples can give (n <=
    ln(alpha / 2) / ln(1 - p): 28 for B10, 298 for B1); :meth:`KaplanMeier.b_life` says so
    instead of reporting the first failure as if it were a bound."""
    life, censored = _arrays(life, censored)
    fails = life[~censored]
    first_failure = float(fails.min()) if len(fails) else None
    at_risk = int((life >= first_failure).sum()) if first_failure is not None else len(life)
    low_before_first = ((1.0 - confidence) / 2.0) ** (1.0 / at_risk)
    res = stats.ecdf(stats.CensoredData(uncensored=life[~censored], right=life[censored]))
    with warnings.catch_warnings():  # undefined (NaN) where S is 0 or 1: taken as 0 and 1 below
        warnings.simplefilter("ignore", RuntimeWarning)
        band = res.sf.confidence_interval(confidence, method="log-log")
    sf = res.sf.probabilities
    # the log-log band is undefined where S is 1 (before any failure) or 0 (after the last):
    # it is the estimate itself there
    lo = np.nan_to_num(np.where(sf >= 1.0, 1.0, np.where(sf <= 0.0, 0.0, band.low.probabilities)), nan=0.0)
    hi = np.nan_to_num(np.where(sf >= 1.0, 1.0, np.where(sf <= 0.0, 0.0, band.high.probabilities)), nan=1.0)
    return KaplanMeier(times=res.sf.quantiles, reliability=res.sf.probabilities, low=lo, high=hi,
                       confidence=confidence, horizon=float(life.max()), first_failure=first_failure,
                       low_before_first=low_before_first)


# --- parametric candidates ------------------------------------------------------------------

@dataclass
class Family:
    """A life distribution: its scipy distribution and the map from unconstrained
    parameters theta to scipy's (shape, loc, scale)."""

    name: str
    n_params: int

    def scipy_params(self, theta, t_min_fail: float):
        if self.name == "weibull_2p":
            return stats.weibull_min, (np.exp(theta[0]),), 0.0, np.exp(theta[1])
        if self.name == "lognormal":  # theta = (ln sigma, mu of ln t)
            return stats.lognorm, (np.exp(theta[0]),), 0.0, np.exp(theta[1])
        if self.name == "weibull_3p":  # location gamma = t_min sigmoid(theta[2]), in [0, t_min)
            gamma = t_min_fail / (1.0 + np.exp(-theta[2]))
            return stats.weibull_min, (np.exp(theta[0]),), gamma, np.exp(theta[1])
        raise ValueError(self.name)

    def describe(self, theta, t_min_fail: float) -> dict:
        _, shape, loc, scale = self.scipy_params(theta, t_min_fail)
        if self.name == "lognormal":
            return {"sigma": float(shape[0]), "median": float(scale)}
        out = {"shape": float(shape[0]), "scale": float(scale)}
        if self.name == "weibull_3p":
            out["location"] = float(loc)
        return out


FAMILIES = (Family("weibull_2p", 2), Family("weibull_3p", 3), Family("lognormal", 2))


@dataclass
class Fit:
    family: Family
    theta: np.ndarray
    loglik: float
    cov: np.ndarray | None      # covariance of theta (inverse observed information)
    t_min_fail: float
    n: int
    converged: bool
    notes: list = field(default_factory=list)

    @property
    def aic(self) -> float:
        return 2 * self.family.n_params - 2 * self.loglik

    @property
    def params(self) -> dict:
        return self.family.describe(self.theta, self.t_min_fail)

    def param_intervals(self, confidence: float = CONFIDENCE) -> dict:
        """Wald intervals of the natural parameters: each is a monotone function of one
        component of theta, so the interval of that component maps onto it."""
        if self.cov is None:
            return {k: [None, None] for k in self.params}
        z = stats.norm.ppf(0.5 + confidence / 2)
        se = np.sqrt(np.diag(self.cov))
        names = list(self.params)  # (shape | sigma, scale | median[, location]) follow theta's order
        out = {}
        for i, name in enumerate(names):
            ends = []
            for sgn in (-1.0, 1.0):
                th = self.theta.copy()
                th[i] += sgn * z * se[i]
                ends.append(self.family.describe(th, self.t_min_fail)[name])
            out[name] = sorted(float(e) for e in ends)
        return out

    def quantile(self, fraction: float, theta=None) -> float:
        dist, shape, loc, scale = self.family.scipy_params(self.theta if theta is None else theta, self.t_min_fail)
        return float(dist.ppf(fraction, *shape, loc=loc, scale=scale))

    def reliability(self, t, theta=None) -> np.ndarray:
        dist, shape, loc, scale = self.family.scipy_params(self.theta if theta is None else theta, self.t_min_fail)
        return dist.sf(t, *shape, loc=loc, scale=scale)

    def b_life(self, fraction: float, confidence: float = CONFIDENCE) -> dict:
        """B-life with its Wald interval on log B (delta method, numerical gradient)."""
        est = self.quantile(fraction)
        ci = [None, None]
        if self.cov is not None and est > 0:
            g = np.zeros(len(self.theta))
            for i in range(len(self.theta)):
                h = 1e-5 * max(1.0, abs(self.theta[i]))
                tp, tm = self.theta.copy(), self.theta.copy()
                tp[i] += h
                tm[i] -= h
                g[i] = (np.log(self.quantile(fraction, tp)) - np.log(self.quantile(fraction, tm))) / (2 * h)
            var = float(g @ self.cov @ g)
            if var >= 0 and np.isfinite(var):
                z = stats.norm.ppf(0.5 + confidence / 2)
                ci = [float(est * np.exp(-z * np.sqrt(var))), float(est * np.exp(z * np.sqrt(var)))]
        return {"estimate": est, "ci": ci}


def _nll(family: Family, theta, life, censored, t_min_fail: float) -> float:
    dist, shape, loc, scale = family.scipy_params(theta, t_min_fail)
    with np.errstate(all="ignore"):
        ll = dist.logpdf(life[~censored], *shape, loc=loc, scale=scale).sum() \
            + dist.logsf(life[censored], *shape, loc=loc, scale=scale).sum()
    return float(-ll) if np.isfinite(ll) else 1e300


def _hessian(f, x, rel: float = 1e-4) -> np.ndarray:
    """Central-difference Hessian of a scalar function (parameters are O(1) logs)."""
    n = len(x)
    H = np.zeros((n, n))
    h = rel * np.maximum(1.0, np.abs(x))
    for i in range(n):
        for j in range(i, n):
            def at(di, dj):
                y = x.copy()
                y[i] += di
                y[j] += dj
                return f(y)
            H[i, j] = H[j, i] = (at(h[i], h[j]) - at(h[i], -h[j]) - at(-h[i], h[j]) + at(-h[i], -h[j])) / (4 * h[i] * h[j])
    return H


def _start(family: Family, life, censored, t_min_fail: float) -> list[np.ndarray]:
    """Starting points: moments of the log lives (failures and survivors alike)."""
    lg = np.log(life)
    m, s = lg.mean(), max(lg.std(), 1e-3)
    if family.name == "lognormal":
        return [np.array([np.log(s), m])]
    beta = 1.2825 / s  # Weibull: std of ln t is pi / (beta sqrt 6)
    starts = [np.array([np.log(beta), m + 0.5772 / beta])]
    if family.name == "weibull_3p":  # location near 0 (the 2-parameter optimum) and at half the first failure
        return [np.r_[st, u] for st in starts for u in (-4.0, 0.0)]
    return starts


def fit_family(family: Family, life, censored) -> Fit:
    """Censored maximum-likelihood fit of one family."""
    life, censored = _arrays(life, censored)
    fails = life[~censored]
    if len(fails) < 2 or np.ptp(fails) == 0:
        raise ValueError("fewer than two distinct failures")
    t_min = float(fails.min())
    f = lambda th: _nll(family, th, life, censored, t_min)  # noqa: E731
    best = None
    for x0 in _start(family, life, censored, t_min):
        r = optimize.minimize(f, x0, method="BFGS", options={"gtol": 1e-6})
        # BFGS's "precision loss" (status 2) is a converged optimum of this flat-bottomed
        # likelihood; anything else is polished from a robust simplex
        if not np.isfinite(r.fun) or r.fun >= 1e299 or not (r.success or r.status == 2):
            r = optimize.minimize(f, r.x if np.isfinite(r.fun) else x0, method="Nelder-Mead",
                                  options={"xatol": 1e-8, "fatol": 1e-10, "maxiter": 4000})
        if best is None or r.fun < best.fun:
            best = r
    notes = []
    cov = None
    try:
        H = _hessian(f, best.x)
        w = np.linalg.eigvalsh(H)
        if np.all(w > 0):
            cov = np.linalg.inv(H)
        else:
            notes.append("the likelihood is flat in some direction at the optimum: no interval")
    except np.linalg.LinAlgError:
        notes.append("singular information matrix: no interval")
    fit = Fit(family, best.x, -float(best.fun), cov, t_min, len(life), bool(best.fun < 1e299), notes)
    if family.name == "weibull_3p":
        p = fit.params
        if p["location"] > 0.98 * t_min:
            fit.notes.append("the location runs to the first failure (shape < 1 would make the likelihood unbounded)")
    return fit


def fit_candidates(life, censored) -> list[Fit]:
    """Every family of :data:`FAMILIES` that can be fitted, best AIC first."""
    fits = []
    for fam in FAMILIES:
        try:
            fits.append(fit_family(fam, life, censored))
        except ValueError:
            continue
    return sorted(fits, key=lambda f: f.aic)


# A location (failure-free life) is kept only when the likelihood-ratio test against the
# 2-parameter Weibull rejects a zero location at 5 %: the statistic 2 (ln L3 - ln L2) of a
# parameter on the boundary of its range is a 50:50 mixture of 0 and chi^2(1) (Self & Liang,
# JASA 82 (1987) 605), whose 95 % point is chi^2(1)'s 90 % point, 2.706.
LOCATION_LR_CRITICAL = 2.706


def select_model(life, censored) -> Fit:
    """:func:`choose` without fitting what it does not need: the 2-parameter families, and
    the 3-parameter Weibull only when the Weibull family wins."""
    by = {f.name: f for f in FAMILIES}
    fits = [fit_family(by["weibull_2p"], life, censored), fit_family(by["lognormal"], life, censored)]
    if fits[0].aic <= fits[1].aic:
        fits.append(fit_family(by["weibull_3p"], life, censored))
    return choose(fits)


def choose(fits: list[Fit]) -> Fit:
    """The model to report: the family (Weibull or lognormal) by AIC of its 2-parameter form,
    then a Weibull location only if the data ask for it (``LOCATION_LR_CRITICAL``).  A
    3-parameter Weibull bends to mimic a lognormal body under censoring, so letting it
    compete by AIC alone picked it for lognormal lives in 28 % of a seeded study (n = 300,
    30 % censored); the two-step choice keeps AIC between families."""
    by = {f.family.name: f for f in fits}
    two = [f for f in fits if f.family.n_params == 2]
    if not two:
        return fits[0]
    best = min(two, key=lambda f: f.aic)
    w3 = by.get("weibull_3p")
    degenerate = w3 is not None and (not w3.converged or w3.params["shape"] < 1.0
                                     or w3.params["location"] > 0.98 * w3.t_min_fail)  # unbounded likelihood
    if (best.family.name == "weibull_2p" and w3 is not None and not degenerate
            and 2 * (w3.loglik - best.loglik) > LOCATION_LR_CRITICAL):
        return w3
    return best


# --- checks and the analysis --------------------------------------------------------------

def discrete_inputs(design, inputs, max_levels: int = 20) -> dict:
    """Sampled inputs that take few distinct values (an empirical list, a grid): {key: levels}."""
    out = {}
    for k in inputs:
        if k in design:
            x = np.asarray(design[k], dtype=float)
            lv = np.unique(x)
            if 1 < len(lv) <= max_levels and len(x) >= 3 * len(lv):
                out[k] = int(len(lv))
    return out


def clustered_by(life, design, inputs) -> list[dict]:
    """Discrete inputs that split the lives into clusters: the share of the variance of
    ln(life) explained by the input's levels (one-way ANOVA R^2) above 0.5."""
    y = np.log(np.asarray(life, dtype=float))
    out = []
    if np.ptp(y) == 0:
        return out
    for k, levels in discrete_inputs(design, inputs).items():
        x = np.asarray(design[k], dtype=float)
        means = {v: y[x == v].mean() for v in np.unique(x)}
        explained = sum((x == v).sum() * (mu - y.mean()) ** 2 for v, mu in means.items())
        r2 = float(explained / ((y - y.mean()) ** 2).sum())
        if r2 > 0.5:
            out.append({"input": k, "levels": levels, "variance_explained": r2})
    return out


def life_analysis(life, censored, design=None, inputs=(), confidence: float = CONFIDENCE) -> dict:
    """Kaplan-Meier B-lives, every parametric candidate with AIC, the chosen fit's B-lives
    with intervals, and the warnings of when not to trust them."""
    life, censored = _arrays(life, censored)
    n_fail = int((~censored).sum())
    out = {"n": int(len(life)), "failures": n_fail, "censored": int(censored.sum()), "confidence": confidence,
           "horizon": float(life.max()), "warnings": []}
    km = kaplan_meier(life, censored, confidence)
    out["kaplan_meier"] = {k: km.b_life(p) for k, p in B_FRACTIONS.items()}
    fits = fit_candidates(life, censored) if n_fail >= 2 else []
    if not fits:
        out["warnings"].append("fewer than two distinct failures: no parametric fit")
    best_aic = fits[0].aic if fits else np.nan
    out["candidates"] = [{"family": f.family.name, "params": f.params, "loglik": f.loglik, "aic": f.aic,
                          "delta_aic": f.aic - best_aic, "notes": f.notes,
                          **{k: f.b_life(p, confidence) for k, p in B_FRACTIONS.items()}} for f in fits]
    if fits:
        chosen = choose(fits)
        out["chosen"] = chosen.family.name
        kb10 = out["kaplan_meier"]["B10"]
        pb10 = next(c for c in out["candidates"] if c["family"] == out["chosen"])["B10"]["estimate"]
        lo, hi = kb10["ci"]
        if kb10["censored_by_horizon"]:
            if pb10 < out["horizon"]:
                out["warnings"].append(f"the {chosen.family.name} B10 = {pb10:.4g} lies below the horizon, where "
                                       "Kaplan-Meier sees fewer than 10 % failed")
        elif (lo is not None and pb10 < lo) or (hi is not None and pb10 > hi):
            outside = [f"{c['family']} {c['B10']['estimate']:.4g}" for c in out["candidates"] if c["family"] != out["chosen"]
                       and ((lo is not None and c["B10"]["estimate"] < lo) or (hi is not None and c["B10"]["estimate"] > hi))]
            low, high = ci_text(kb10, lambda v: f"{v:.4g}")
            out["warnings"].append(
                f"the chosen parametric B10 ({chosen.family.name}, {pb10:.4g}) lies outside the Kaplan-Meier "
                f"{int(confidence * 100)} % interval [{low}, {high}] "
                f"(outside too: {', '.join(outside) or 'no other candidate'}): the chosen distribution does "
                "not describe these lives; use the Kaplan-Meier B-lives")
    if design is not None:
        for c in clustered_by(life, design, inputs):
            out["warnings"].append(
                f"the lives fall in clusters: input {c['input']} takes {c['levels']} distinct values and explains "
                f"{c['variance_explained'] * 100:.0f} % of the variance of ln(life); a single parametric "
                "distribution does not describe them (sample the input from a continuous distribution, e.g. "
                "distribution = \"fit\")")
    return out


def sensitivity(df, inputs, life_col="life_cycles") -> dict:
    """Spearman rank correlation of life with each sampled input (censored lives enter at
    their censoring time, which biases toward zero when many are censored)."""
    out = {}
    if np.ptp(df[life_col].to_numpy(dtype=float)) == 0:
        return out  # every life equal (e.g. all censored at the limit): no ranking
    for k in inputs:
        x = df[k].to_numpy(dtype=float)
        if np.ptp(x) == 0:
            continue
        r = stats.spearmanr(x, df[life_col].to_numpy(dtype=float))
        out[k] = {"spearman": float(r.statistic), "p_value": float(r.pvalue)}
    return out
