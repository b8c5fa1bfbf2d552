"""Life statistics that integrate the wear coefficient out exactly (issue 20, part 3).

Why this works
--------------
The Archard wear laws of this package (improved, classic, integral) are linear in the wear
coefficient k [m^2/N], and k enters nothing else: the profiles, the mesh stiffness and the
dynamics depend on the worn profile only.  A coupled history therefore depends on k through
k * N alone (N: sun revolutions), and a sample's life is

    L = Lambda / k            L in sun revolutions, k in m^2/N, Lambda in m^2 rev/N,

where Lambda, the "k-free life" (k times the cycles at end of life), depends only on the
*other* inputs (friction, damping, torque, ...).  The wear laws are those of docs/model.md,
section 5; measured (issue 20): ``simulate`` at mu = 0.12 gives 70 740.55329262346 rev for
k = 1.5e-15 and 35 370.27664631173 for 3e-15, exactly half.

With k independent of the other inputs and n simulated samples with k-free lives
Lambda_1..Lambda_n, k is integrated out of the life distribution exactly:

    F(L) = P(life <= L) = (1/n) sum_i P(k >= Lambda_i / L),      R(L) = 1 - F(L).

This is conditional Monte Carlo (Rao-Blackwellisation): each sample stands for its whole line
of k, and only the other inputs are sampled (Asmussen & Glynn, *Stochastic Simulation:
Algorithms and Analysis*, 2007, ch. V; Kroese, Taimre & Botev, *Handbook of Monte Carlo
Methods*, 2011, sec. 9.4).  At every L its variance is never larger than that of the plain
Monte-Carlo ECDF of the lives Lambda_i / k_i (the Rao-Blackwell theorem), and it is much
smaller when k carries most of the scatter of the life.

Censoring
---------
A sample that reaches no end-of-life criterion within the k-free horizon is right-censored:
its true Lambda is only known to exceed its recorded value Lambda_c.  Then
P(k >= Lambda/L) <= P(k >= Lambda_c/L), so the sample's term in F lies in [0, sf(Lambda_c/L)].
This module reports two edges of F:

* conservative (the default, used for every estimate and interval): censored samples add
  their bound sf(Lambda_c/L), i.e. they count as failing at their horizon;
* optimistic: censored samples add 0 (they never fail).

Their gap below the cycle limit is at most (1/n) sum_censored sf(Lambda_c/cycle_limit)
(:attr:`KScaleLives.censored_gap`); with the horizon chosen as cycle_limit * k_(1-1e-6)
(:func:`k_free_horizon`) it is at most 1e-6, far below any sampling error, and
:func:`b_lives` says per B-life whether the two edges differ by a noticeable share of the
interval (``censoring_matters``).

Reported lives are capped by the campaign's cycle limit: a B-life beyond it is reported as
"> horizon" (``estimate`` None, ``exceeds`` the cycle limit), as
:meth:`taichi_wear.campaign.life.KaplanMeier.b_life` does.

Pure numpy/scipy: no Taichi, no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, special

from ..wear.laws import WEAR_LAWS
from .design import frozen

K_INPUT = "wear_coefficient_m2_per_N"
# the spec distributions that make k a random variable independent of the other inputs
K_DISTRIBUTIONS = frozenset({"fixed", "empirical", "lognormal", "normal", "truncated_normal", "uniform", "fit"})
# wear models in which the depth increment is k times a k-free rate (wear.laws.WearLaw.linear_in_k,
# multiplied by the sample's k in coupled.loop); a model with a threshold or a k that depends on
# the state (lubrication regime, temperature) does not belong here


def linear_in_k_wear_models() -> frozenset:
    """The wear models linear in k, by each law's own flag (wear.laws.WEAR_LAWS), read when asked."""
    return frozenset(n for n, law in WEAR_LAWS.items() if law.linear_in_k)


B_FRACTIONS = {"B1": 0.01, "B10": 0.10, "B50": 0.50}
CONFIDENCE = 0.90
# the share of the interval's half-width by which the two censoring edges of a B-life may
# differ before the censoring is said to matter
CENSORING_SHARE = 0.01
_GRID = 128          # log-L grid points per B-life in the vectorised bootstrap
_REFINE = 8          # at most this many regula-falsi steps per replicate after the grids
_XTOL = 1e-8         # ... stopping when a step moves ln L by less (far below any bootstrap spread)
_BLOCK = 4_000_000   # array entries per block of bootstrap replicates (memory, ~32 MB of float64)


# --- the distribution of k -----------------------------------------------------------------

class DiscreteK:
    """k drawn from equally likely values (``empirical``; ``fixed`` is one value), k in m^2/N.

    ``sf(x)`` = P(k >= x) includes the atom at x."""

    discrete = True

    def __init__(self, values):
        v = np.sort(np.asarray(values, dtype=float).ravel())
        if v.size == 0 or not np.all(np.isfinite(v)) or np.any(v <= 0):
            raise ValueError("k values must be positive and finite")
        self.values = v

    def sf(self, x):
        """P(k >= x), x in m^2/N."""
        x = np.asarray(x, dtype=float)
        m = len(self.values)
        return (m - np.searchsorted(self.values, x, side="left")) / m

    def ppf(self, q):
        """The smallest value v with P(k <= v) >= q (the inverse of the step cdf), m^2/N."""
        q = np.asarray(q, dtype=float)
        m = len(self.values)
        i = np.clip(np.ceil(q * m - 1e-9).astype(int) - 1, 0, m - 1)  # 1e-9: q * m is inexact
        return self.values[i]

    @property
    def log_variance(self) -> float:
        """Var(ln k) of the equally likely values, exactly (ln of k in m^2/N)."""
        return float(np.var(np.log(self.values)))


class ContinuousK:
    """k with a continuous distribution (a ``scipy.stats`` frozen distribution), k in m^2/N.

    A normal puts a little mass at k <= 0, which a campaign rejects in its drawn values; here
    it counts as "never fails" in :func:`integrated_reliability` and is left out (the moments
    are conditional on k > 0) of :attr:`log_variance`."""

    discrete = False

    def __init__(self, dist, log_variance: float | None = None):
        self.dist = dist
        self._log_variance = log_variance
        # the lognormal (the usual k) by its closed form in ln k, for sf_of_log
        kw = dist.kwds
        self._lognormal = None
        if dist.dist.name == "lognorm" and not dist.args and kw.get("loc", 0.0) == 0.0 and set(kw) <= {"s", "scale", "loc"}:
            self._lognormal = (float(kw["s"]), math.log(float(kw.get("scale", 1.0))))

    def sf(self, x):
        """P(k >= x), x in m^2/N."""
        return self.dist.sf(x)

    def sf_of_log(self, ln_x):
        """P(k >= exp(ln_x)): the form the bootstrap evaluates n_boot * n times per B-life,
        ln_x = ln Lambda_i - ln L; for a lognormal k a single ``ndtr``."""
        if self._lognormal is None:
            return self.dist.sf(np.exp(ln_x))
        s, ln_median = self._lognormal
        z = np.subtract(ln_median, ln_x, dtype=float)   # in place from here: the arrays are large
        z *= 1.0 / s
        return special.ndtr(z, out=z)

    def ppf(self, q):
        """The q-quantile of k, m^2/N."""
        return self.dist.ppf(q)

    def isf(self, p):
        """The x with P(k >= x) = p, m^2/N."""
        return self.dist.isf(p)

    @property
    def log_variance(self) -> float:
        """Var(ln k): given exactly (lognormal: sigma^2) or by quadrature (``scipy`` ``expect``)
        of E[(ln k - c)^2] - E[ln k - c]^2 with c = ln(median k), centred so that the two
        terms do not cancel (ln k is about -34 for k ~ 1e-15 m^2/N)."""
        if self._log_variance is None:
            d = self.dist
            # finite limits inside the support (quad then sees the bulk), above k = 0 for a normal
            lb = float(d.ppf(float(d.cdf(0.0)) + 1e-15))
            ub = float(d.isf(1e-15))
            c = math.log(float(d.median()))
            kw = dict(lb=lb, ub=ub, conditional=True)
            m1 = d.expect(lambda x: np.log(x) - c, **kw)
            m2 = d.expect(lambda x: (np.log(x) - c) ** 2, **kw)
            self._log_variance = float(m2 - m1 * m1)
        return self._log_variance


def k_distribution(dist):
    """The distribution of k (m^2/N) of a spec's ``[inputs.wear_coefficient_m2_per_N]``
    (:mod:`taichi_wear.campaign.spec` classes): an object with ``sf(x)`` = P(k >= x),
    ``ppf(q)``, ``log_variance`` = Var(ln k) and ``discrete``.

    * fixed: a point mass (sf = 1 for x <= value, else 0);
    * empirical: the exact mixture of its equally likely values (a repeated value counts as
      often as it is listed);
    * lognormal, normal, truncated_normal, uniform, fit: the ``scipy.stats`` distribution of
      :func:`taichi_wear.campaign.design.frozen`, the one the campaign draws k from.

    ``grid`` and ``listed`` are not distributions of an independent k (see :func:`applicable`)."""
    kind = dist.distribution
    if kind == "fixed":
        return DiscreteK([dist.value])
    if kind == "empirical":
        return DiscreteK(dist.values)
    if kind in ("lognormal", "normal", "truncated_normal", "uniform", "fit"):
        d = dist.fitted() if kind == "fit" else dist
        exact = d.sigma ** 2 if d.distribution == "lognormal" else None
        return ContinuousK(frozen(d), log_variance=exact)
    raise ValueError(f"k drawn as {kind!r} is not a distribution of its own (one of {sorted(K_DISTRIBUTIONS)})")


def _as_kdist(kdist):
    return kdist if hasattr(kdist, "sf") else k_distribution(kdist)


def k_free_horizon(kdist, cycle_limit: float, tail: float = 1e-6) -> float:
    """A k-free horizon Lambda_max [m^2 rev/N] that makes censoring immaterial below the cycle
    limit [sun revolutions]: a sample censored at Lambda_max adds at most ``tail`` to F(L) for
    every L <= cycle_limit.  Continuous k: cycle_limit * k_(1 - tail); discrete k: just above
    cycle_limit * max(k), where it adds nothing."""
    kd = _as_kdist(kdist)
    if kd.discrete:
        return float(cycle_limit * kd.values[-1] * (1 + 1e-12))
    return float(cycle_limit * kd.isf(tail))


# --- the k-integrated reliability ------------------------------------------------------------

def _check(lam, lam_censored):
    lam = np.asarray(lam, dtype=float)
    cens = np.zeros(lam.shape, bool) if lam_censored is None else np.asarray(lam_censored, dtype=bool)
    if lam.ndim != 1 or lam.shape != cens.shape or lam.size == 0:
        raise ValueError("lam and lam_censored must be 1-d arrays of one length")
    if not np.all(np.isfinite(lam)) or np.any(lam <= 0):
        raise ValueError("k-free lives must be positive and finite")
    return lam, cens


def _weights(cens, edge: str) -> np.ndarray:
    """Per-sample weight of its term in F: censored samples count (conservative) or not."""
    if edge not in ("conservative", "optimistic"):
        raise ValueError(f"edge = {edge!r}: conservative or optimistic")
    return np.where(cens & (edge == "optimistic"), 0.0, 1.0)


def _cdf(lam, w, kd, L) -> np.ndarray:
    """F(L) = (1/n) sum_i w_i P(k >= lam_i / L) for an array of L (sun revolutions)."""
    L = np.asarray(L, dtype=float)
    flat = L.ravel()
    n = len(lam)
    out = np.empty(flat.shape)
    step = max(1, _BLOCK // (n * (len(kd.values) if kd.discrete else 1)))
    for s in range(0, len(flat), step):
        Ls = flat[s:s + step]
        if kd.discrete:
            # the exact mixture: the share of the n m equally likely lives lam_i / v_j at or below L
            lives = lam[:, None] / kd.values[None, :]
            hit = lives[None, :, :] <= Ls[:, None, None]
            out[s:s + step] = (hit.sum(axis=2) @ w) / (n * len(kd.values))
        else:
            out[s:s + step] = kd.sf(lam[None, :] / Ls[:, None]) @ w / n
    return out.reshape(L.shape)


def integrated_reliability(lam, lam_censored, kdist, L, edge: str = "conservative") -> np.ndarray:
    """R(L) = 1 - (1/n) sum_i P(k >= Lambda_i / L), k integrated out exactly (conditional Monte
    Carlo: Asmussen & Glynn 2007 ch. V; Kroese, Taimre & Botev 2011 sec. 9.4).

    lam: the k-free lives Lambda_i [m^2 rev/N] of n samples (independent draws of the other
    inputs); lam_censored: True where Lambda_i is a censoring value (None: none censored);
    kdist: :func:`k_distribution`'s object or a spec distribution of k [m^2/N]; L: lives
    [sun revolutions], any shape.  ``edge`` = "conservative" counts a censored sample as
    failing at its horizon (its upper bound on F), "optimistic" as never failing.  For a
    discrete k the sum is the exact mixture of the n m lives Lambda_i / v_j (fixed k: the
    plain ECDF of Lambda_i / k)."""
    lam, cens = _check(lam, lam_censored)
    return 1.0 - _cdf(lam, _weights(cens, edge), _as_kdist(kdist), L)


# --- B-lives: the estimate -------------------------------------------------------------------

def _discrete_quantiles(lam, counts, kd, p: float) -> np.ndarray:
    """The p-quantile inf{L : F(L) >= p} of the exact discrete mixture of the lives
    lam_i / v_j, for each row of integer sample weights ``counts`` [B, n] (a bootstrap
    replicate; all ones: the sample itself; 0 for a left-out sample).  Counts are integers,
    so F is compared exactly: at a life L, n m F(L) = sum_i counts_i #{j : lam_i / v_j <= L}.

    Only the atoms in the window [lo, hi] of the single-sample quantiles (each sample alone,
    the p-quantile of its m lives) are ranked: the quantile of any weighting summing to n lies
    in it, and the atoms below lo enter as one count per replicate (a matrix-vector product).
    A weighting that leaves samples out (the optimistic edge) has the window open above."""
    n, m = len(lam), len(kd.values)
    lives = lam[:, None] / kd.values[::-1][None, :]     # [n, m], each row ascending
    need = p * n * m - 1e-9                             # n m F >= p n m, both sides integers
    j = min(m - 1, max(0, math.ceil(p * m - 1e-9) - 1))
    lo, hi = lives[:, j].min(), lives[:, j].max()       # each sample alone: F_i >= p from lives[i, j]
    c = np.asarray(counts, dtype=np.int32)              # counts <= n: int32 halves the traffic
    if np.any(c.sum(axis=1) < n):                       # samples left out (censored, optimistic edge):
        hi = np.inf                                     # F may reach p only above hi
    below = (lives < lo).sum(axis=1)                    # atoms under the window, per sample
    inside = (lives >= lo) & (lives <= hi)
    atoms, owner = lives[inside], np.nonzero(inside)[0]
    order = np.argsort(atoms, kind="stable")
    atoms, owner = atoms[order], owner[order]           # owner: the sample of each ranked atom
    out = np.empty(len(c))
    step = max(1, _BLOCK // max(1, len(atoms)))
    for s in range(0, len(c), step):
        cs = c[s:s + step]
        cum = (cs @ below.astype(np.int32))[:, None] + np.cumsum(cs[:, owner], axis=1, dtype=np.int32)
        k = np.argmax(cum >= need, axis=1)
        reached = cum[np.arange(len(cum)), k] >= need
        out[s:s + step] = np.where(reached, atoms[k], np.inf)
    return out


def _bracket(lam, kd, p: float) -> tuple[float, float]:
    """Lives [rev] between which every replicate's p-quantile lies: each sample alone has the
    p-quantile lam_i / isf(p); a mixture of samples has its quantile between theirs."""
    li = lam / float(kd.isf(p))
    return float(li.min()), float(li.max())


def _continuous_estimate(lam, w, kd, p: float, cycle_limit: float) -> float:
    """The L [rev] with F(L) = p (brentq on ln L), inf when beyond the cycle limit."""
    lo, hi = _bracket(lam, kd, p)
    if lo > cycle_limit or _cdf(lam, w, kd, cycle_limit) < p:
        return math.inf
    hi = min(hi, cycle_limit)
    f = lambda x: float(_cdf(lam, w, kd, math.exp(x))) - p  # noqa: E731
    if f(math.log(lo)) >= 0.0:
        return lo
    if f(math.log(hi)) <= 0.0:
        return hi
    return math.exp(optimize.brentq(f, math.log(lo), math.log(hi), xtol=1e-14, rtol=4 * np.finfo(float).eps))


def _estimate(lam, cens, kd, p: float, cycle_limit: float, edge: str) -> float:
    w = _weights(cens, edge)
    if kd.discrete:
        q = float(_discrete_quantiles(lam, w[None, :].astype(np.int64), kd, p)[0])
        return q if q <= cycle_limit else math.inf
    return _continuous_estimate(lam, w, kd, p, cycle_limit)


# --- B-lives: the bootstrap ------------------------------------------------------------------

def bootstrap_counts(n: int, n_boot: int, seed: int) -> np.ndarray:
    """[n_boot, n] integer counts: how often each of the n samples is drawn in each
    replicate of a resampling with replacement (seeded: the same seed, the same counts)."""
    idx = np.random.default_rng(seed).integers(0, n, size=(n_boot, n))
    flat = (idx + n * np.arange(n_boot)[:, None]).ravel()
    return np.bincount(flat, minlength=n_boot * n).reshape(n_boot, n)


def _continuous_quantiles(lam, counts, kd, p: float, cycle_limit: float) -> np.ndarray:
    """The p-quantile of F_b(L) = (1/n) sum_i counts_bi P(k >= lam_i / L) for each replicate b,
    vectorised ("refine by interpolation"):

    1. F_b on a shared log-L grid over the bracket of :func:`_bracket` (one matrix product
       [B, n] @ [n, G]) locates each replicate's quantile between two grid nodes;
    2. a second shared grid over the span of those located intervals (narrow: replicates
       differ by the sampling spread) locates it again, finer;
    3. linear interpolation in ln L between the two nodes around p, then regula falsi
       (Illinois) with F_b evaluated exactly at the interpolated points: one step where F is
       smooth, a few at a kink of sf (the ends of a uniform or truncated normal k).

    Agrees with ``brentq`` on each replicate to 1e-8 relative (``_XTOL``; the tests check
    1e-7), far below any bootstrap spread.  inf where the quantile lies beyond the cycle limit."""
    n, B = len(lam), len(counts)
    lo, hi = _bracket(lam, kd, p)
    if lo > cycle_limit:
        return np.full(B, np.inf)
    if hi <= lo * (1 + 1e-13):       # every Lambda_i equal: every replicate is the same sample
        return np.full(B, lo)
    top = min(hi, cycle_limit)
    w = counts.astype(float)
    x = np.linspace(math.log(lo), math.log(top), _GRID)
    ln_lam = np.log(lam)
    F = w @ kd.sf_of_log(ln_lam[:, None] - x[None, :]) / n          # [B, G]
    if top == hi:
        F[:, -1] = np.maximum(F[:, -1], p)  # F_b(hi) >= p exactly; guard the last rounding bit
    F[:, 0] = np.minimum(F[:, 0], p)        # F_b(lo) <= p exactly
    above = F >= p
    g = np.argmax(above, axis=1)            # the first node at or above p
    reached = above[:, -1]
    out = np.full(B, np.inf)
    out[reached & (g == 0)] = lo            # F_b(lo) = p: the quantile is lo itself
    rows = np.nonzero(reached & (g > 0))[0]
    if not len(rows):
        return out
    # 2. a finer shared grid over the located intervals: F_b < p at its first node, >= p at its last
    x = np.linspace(x[g[rows] - 1].min(), x[g[rows]].max(), _GRID)
    w = w[rows]
    F = w @ kd.sf_of_log(ln_lam[:, None] - x[None, :]) / n
    F[:, 0] = np.minimum(F[:, 0], np.nextafter(p, -np.inf))
    F[:, -1] = np.maximum(F[:, -1], p)
    g = np.argmax(F >= p, axis=1)
    r = np.arange(len(rows))
    # 3. interpolate, then regula falsi on F_b evaluated exactly, for the rows not yet converged
    a, b, fa, fb = x[g - 1], x[g], F[r, g - 1], F[r, g]
    xr = a + (p - fa) / (fb - fa) * (b - a)
    active = np.arange(len(rows))
    side = np.full(len(rows), -1)                  # the end replaced last: 0 = a, 1 = b
    step = max(1, _BLOCK // n)
    for _ in range(_REFINE):
        xm = xr[active]
        fm = np.empty(len(active))
        for s in range(0, len(active), step):   # F_b exactly at the interpolated points
            ii = active[s:s + step]
            fm[s:s + step] = np.einsum("bi,bi->b", w[ii], kd.sf_of_log(ln_lam[None, :] - xm[s:s + step, None])) / n
        left = fm < p                              # the quantile lies in (xm, b], else in [a, xm]
        ia, ib = active[left], active[~left]
        # Illinois: an end kept twice in a row has its distance from p halved
        again_a, again_b = ia[side[ia] == 0], ib[side[ib] == 1]
        fb[again_a] = p + 0.5 * (fb[again_a] - p)
        fa[again_b] = p - 0.5 * (p - fa[again_b])
        a[ia], fa[ia], side[ia] = xm[left], fm[left], 0
        b[ib], fb[ib], side[ib] = xm[~left], fm[~left], 1
        with np.errstate(invalid="ignore", divide="ignore"):
            xr[active] = np.where(fb[active] > fa[active],
                                  a[active] + (p - fa[active]) / (fb[active] - fa[active]) * (b[active] - a[active]),
                                  xm)
        done = np.abs(xr[active] - xm) <= _XTOL          # the last step in ln L
        active = active[~done]
        if not len(active):
            break
    out[rows] = np.exp(xr)
    out[out > cycle_limit] = np.inf
    return out


def _replicate_quantiles(lam, counts, kd, p: float, cycle_limit: float) -> np.ndarray:
    """The p-quantile [rev] of each replicate (inf: beyond the cycle limit)."""
    if kd.discrete:
        q = _discrete_quantiles(lam, counts, kd, p)
        q[q > cycle_limit] = np.inf
        return q
    return _continuous_quantiles(lam, counts, kd, p, cycle_limit)


@dataclass
class KScaleLives:
    """The k-integrated B-lives of :func:`b_lives`.

    ``lives[name]`` has the keys of :meth:`taichi_wear.campaign.life.KaplanMeier.b_life`
    (``estimate``, ``ci``, ``censored_by_horizon``, ``exceeds``; lives in sun revolutions,
    None for a value beyond the cycle limit) and ``rel_se`` (bootstrap standard deviation /
    estimate), ``estimate_optimistic`` (censored samples never failing) and
    ``censoring_matters``."""

    lives: dict
    n: int
    n_censored: int
    confidence: float
    cycle_limit: float      # the horizon [sun revolutions]
    censored_gap: float     # max over L <= cycle_limit of F_conservative - F_optimistic
    n_boot: int
    replicates: dict = field(repr=False, default_factory=dict)  # name -> [n_boot] lives (inf: > horizon)

    def samples_for_precision(self, rel_halfwidth: float) -> dict:
        """Samples (independent draws of the other inputs) needed for each B-life's
        ``confidence`` interval to have the relative half-width ``rel_halfwidth``: from the
        bootstrap interval's half-width h at n by the 1/sqrt(n) law, n' = n (h / target)^2.
        None where the interval is open (a B-life beyond the horizon)."""
        if not rel_halfwidth > 0:
            raise ValueError("rel_halfwidth must be positive")
        out = {}
        for name, b in self.lives.items():
            lo, hi = b["ci"]
            if b["estimate"] is None or lo is None or hi is None:
                out[name] = None
                continue
            h = (hi - lo) / (2.0 * b["estimate"])
            out[name] = max(1, math.ceil(self.n * (h / rel_halfwidth) ** 2))
        return out

    def as_dict(self) -> dict:
        return {"n": self.n, "censored": self.n_censored, "confidence": self.confidence,
                "horizon": self.cycle_limit, "censored_gap": self.censored_gap, "n_boot": self.n_boot,
                **self.lives}


def b_lives(lam, lam_censored, kdist, cycle_limit: float, fractions: dict = B_FRACTIONS,
            confidence: float = CONFIDENCE, n_boot: int = 2000, seed: int = 0) -> KScaleLives:
    """k-integrated B-lives [sun revolutions] with percentile-bootstrap intervals.

    lam: k-free lives Lambda_i [m^2 rev/N] of n independent draws of the other inputs (in a
    Saltelli design, the A and B rows only: :func:`taichi_wear.campaign.design.independent_draws`);
    lam_censored: True where Lambda_i is a censoring value; kdist: the distribution of k
    [m^2/N] (:func:`k_distribution` or a spec distribution); cycle_limit: the horizon
    [sun revolutions]; fractions: {name: failed fraction p}.

    The estimate is the p-quantile of the k-integrated F (Asmussen & Glynn 2007 ch. V;
    Kroese, Taimre & Botev 2011 sec. 9.4), with censored samples on the conservative edge
    (module docstring).  Continuous k: F is continuous and increasing in L; it is solved by
    ``brentq`` on ln L inside the bracket [min_i, max_i] of the single-sample quantiles
    Lambda_i / k_(1-p).  Discrete k (fixed, empirical): F is a step function with atoms at
    Lambda_i / v_j, and the B-life is its exact quantile inf{L : F(L) >= p}; for a fixed k that
    is the quantile of the plain ECDF of Lambda_i / k.

    The interval: k's distribution is given, so it carries no sampling error; the only
    randomness left in F is the sampling of the other inputs through the Lambda_i, an
    independent sample from their law.  F(L) is a sample mean of the bounded terms
    P(k >= Lambda_i / L), and the B-life a quantile of it, so resampling the n samples with
    replacement carries exactly that randomness (the nonparametric bootstrap; percentile
    interval, Efron & Tibshirani, *An Introduction to the Bootstrap*, 1993, ch. 13).  The
    bootstrap treats the samples as independent draws; a Latin hypercube has asymptotically
    no larger variance of such a mean (Stein, Technometrics 29 (1987) 143), and a scrambled
    Sobol design typically a smaller one for smooth integrands (Owen, SIAM J. Numer. Anal. 34
    (1997) 1884), so for those designs the interval errs wide.  The replicates share their log-L grids (:func:`_continuous_quantiles`), so
    2000 of them take a fraction of a second for n = 512.

    ``rel_se`` is the bootstrap standard deviation over the estimate (None when a replicate
    lies beyond the horizon).  ``censoring_matters`` is True when the optimistic edge's
    estimate differs from the conservative one by more than ``CENSORING_SHARE`` of the
    interval's half-width."""
    lam, cens = _check(lam, lam_censored)
    kd = _as_kdist(kdist)
    if not cycle_limit > 0:
        raise ValueError("cycle_limit must be positive")
    n = len(lam)
    counts = bootstrap_counts(n, n_boot, seed)
    # the largest gap between the two edges below the horizon: F's terms grow with L
    gap = float(kd.sf(lam[cens] / cycle_limit).sum() / n) if cens.any() else 0.0
    lives, reps = {}, {}
    a = (1.0 - confidence) / 2.0
    for name, p in fractions.items():
        est = _estimate(lam, cens, kd, p, cycle_limit, "conservative")
        opt = _estimate(lam, cens, kd, p, cycle_limit, "optimistic") if cens.any() else est
        boot = _replicate_quantiles(lam, counts, kd, p, cycle_limit)
        reps[name] = boot
        # the replicates at the percentiles (order statistics: inf, beyond the horizon, allowed)
        lo, hi = (float(v) for v in np.quantile(boot, [a, 1.0 - a], method="inverted_cdf"))
        finite = math.isfinite(est)
        rel_se = float(boot.std(ddof=1) / est) if finite and np.all(np.isfinite(boot)) else None
        half = (hi - lo) / 2.0 if math.isfinite(hi) else math.inf
        if math.isfinite(est) and math.isfinite(opt):
            diff = opt - est
            matters = bool(diff > CENSORING_SHARE * half) if half > 0 else bool(diff > 1e-12 * est)
        else:
            matters = finite != math.isfinite(opt)
        lives[name] = {"estimate": est if finite else None,
                       "ci": [lo if math.isfinite(lo) else None, hi if math.isfinite(hi) else None],
                       "censored_by_horizon": not finite, "exceeds": None if finite else float(cycle_limit),
                       "rel_se": rel_se, "estimate_optimistic": opt if math.isfinite(opt) else None,
                       "censoring_matters": matters}
    return KScaleLives(lives=lives, n=n, n_censored=int(cens.sum()), confidence=confidence,
                       cycle_limit=float(cycle_limit), censored_gap=gap, n_boot=n_boot, replicates=reps)


# --- when it holds, and k's share of the variance -------------------------------------------------

def applicable(spec) -> tuple[bool, str]:
    """(True, "") when a campaign spec's lives may integrate k out exactly, else (False, the
    condition that fails): k (``wear_coefficient_m2_per_N``) must be a sampled input with a
    distribution of its own (one of :data:`K_DISTRIBUTIONS`), not drawn with the other inputs
    in a grid or given per sample by a listed design; and the wear model must be linear in k
    (:func:`linear_in_k_wear_models`)."""
    dist = spec.inputs.get(K_INPUT)
    if dist is None:
        return False, (f"k ({K_INPUT}) is not a sampled input: every sample has the gear set's k, so there is "
                       "no distribution of k to integrate")
    kind = dist.distribution
    if kind == "grid":
        return False, (f"k ({K_INPUT}) is drawn on a grid: its levels are crossed with the other inputs' "
                       "cells, not drawn independently of them")
    if kind == "listed":
        return False, (f"k ({K_INPUT}) is listed per sample: a design made elsewhere, not an independent "
                       "draw from a distribution")
    if kind not in K_DISTRIBUTIONS:
        return False, f"k ({K_INPUT}) has distribution {kind!r}, not one of {sorted(K_DISTRIBUTIONS)}"
    model = spec.simulation.wear_model
    linear = linear_in_k_wear_models()
    if model not in linear:
        return False, (f"the wear model {model!r} is not linear in k (linear: "
                       f"{', '.join(sorted(linear))}): life is not Lambda / k")
    return True, ""


def exact_k_share(kdist_log_variance, var_ln_lambda: float) -> float:
    """k's share of the variance of ln(life): Var(ln k) / (Var(ln Lambda) + Var(ln k)).

    ln L = ln Lambda - ln k with k independent of the other inputs, so ln(life) is additive
    in ln k: k's first-order and total Sobol indices of ln(life) are equal and are this share
    exactly (no interaction).  (Of life itself, L = Lambda / k is a product, which does
    interact.)  kdist_log_variance: Var(ln k), a number or a :func:`k_distribution` object
    (k in m^2/N: :attr:`log_variance`, exact for lognormal and empirical, quadrature
    otherwise); var_ln_lambda: Var(ln Lambda) over the samples (Lambda in m^2 rev/N; from
    uncensored samples, or all of them when the horizon censors none)."""
    vk = kdist_log_variance.log_variance if hasattr(kdist_log_variance, "log_variance") else float(kdist_log_variance)
    vl = float(var_ln_lambda)
    if vk < 0 or vl < 0 or vk + vl == 0:
        raise ValueError("variances must be non-negative, not both zero")
    return vk / (vl + vk)
