"""Sequential Monte Carlo refinement of a likelihood-weighted posterior (docs/model.md
section 11).

When the campaign's own samples carry too few effective samples under the observations,
the posterior is reached by an SMC sampler with adaptive tempering (Del Moral, Doucet &
Jasra, J. R. Stat. Soc. B 68 (2006) 411; the temperature rule of Jasra et al., Scand. J.
Stat. 38 (2011) 1): the likelihood is raised to a temperature phi that climbs from 0 to 1
in steps chosen so that the effective sample size of each reweighting is a fixed fraction
of the particles; after each step the particles are resampled (systematic resampling) and
moved by Metropolis-Hastings kernels that leave prior x likelihood^phi invariant
(resample-move, Gilks & Berzuini, J. R. Stat. Soc. B 63 (2001) 127).  Every proposal is
one sample of a batched campaign, so a move round costs one campaign of the particles.

The coordinates: every continuous sampled input is mapped to a standard normal z by its
prior's distribution function (z = Phi^-1(F(x))), so the prior is N(0, I) and the
proposal is a Gaussian random walk scaled by the particles' covariance (2.38^2 / d, Gelman,
Roberts & Gilks 1996) and adapted to the acceptance rate; an input with an empirical
(discrete) prior is redrawn from its prior with probability 1/2 (an independence proposal,
whose acceptance ratio is the likelihood ratio alone); fixed and grid inputs are held.
Everything is a function of the settings' seed and the round index, so a refinement is
deterministic and can be replayed from the rounds already on disk.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pandas as pd
from scipy import stats

from ..campaign.design import cdf, transform
from ..campaign.spec import CampaignSpec, drawn_inputs
from ..stage import SAMPLED_INPUTS
from .likelihood import ess, normalized
from .settings import SMCSettings


class InputSpace:
    """The campaign inputs a posterior moves over, and their prior coordinates."""

    def __init__(self, spec: CampaignSpec, held=()):
        drawn = [k for k in drawn_inputs(spec) if k not in held]  # ``held``: never moved (an integrated k)
        self.spec = spec
        self.continuous = [k for k in drawn if spec.inputs[k].distribution != "empirical"]
        self.discrete = [k for k in drawn if spec.inputs[k].distribution == "empirical"]
        self.moved = self.continuous + self.discrete
        self.inputs = list(spec.inputs)

    def to_z(self, frame: pd.DataFrame) -> np.ndarray:
        """[N, d] standard-normal prior coordinates of the continuous inputs."""
        cols = [stats.norm.ppf(np.clip(cdf(self.spec.inputs[k], frame[k].to_numpy()), 1e-300, 1 - 1e-16))
                for k in self.continuous]
        return np.stack(cols, axis=1) if cols else np.zeros((len(frame), 0))

    def from_z(self, z: np.ndarray) -> dict:
        return {k: transform(self.spec.inputs[k], stats.norm.cdf(z[:, j])) for j, k in enumerate(self.continuous)}

    def in_range(self, frame: pd.DataFrame) -> np.ndarray:
        """Rows whose every input lies in its physical range (taichi_wear.limits)."""
        ok = np.ones(len(frame), dtype=bool)
        for k in self.moved:
            ok &= frame[k].map(SAMPLED_INPUTS[k].ok).to_numpy(dtype=bool)
        return ok

    def distinct(self, frame: pd.DataFrame) -> int:
        """Distinct particles: distinct simulations they come from (``source``,
        ``source_sample_id``), or, without provenance, distinct rows of the moved inputs."""
        if {"source", "source_sample_id"} <= set(frame.columns):
            return int(len(frame[["source", "source_sample_id"]].drop_duplicates()))
        return int(len(frame[self.moved].drop_duplicates())) if self.moved else len(frame)


def systematic_resample(w: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """n indices drawn with probabilities w by systematic resampling (Kitagawa 1996):
    every index appears floor(n w_i) or ceil(n w_i) times."""
    c = np.cumsum(w)
    c /= c[-1]
    u = (rng.random() + np.arange(n)) / n
    return np.minimum(np.searchsorted(c, u, side="right"), len(w) - 1)


def _tempered(log_w: np.ndarray, ll: np.ndarray, dphi: float) -> np.ndarray:
    return log_w + np.where(np.isneginf(ll), -np.inf, dphi * np.where(np.isneginf(ll), 0.0, ll))


def next_temperature(log_w: np.ndarray, ll: np.ndarray, phi: float, target_ess: float) -> float:
    """The largest phi' in (phi, 1] whose reweighting by likelihood^(phi' - phi) keeps an
    effective sample size of at least ``target_ess`` (bisection; 1 if it is kept at 1)."""
    if ess(_tempered(log_w, ll, 1.0 - phi)) >= target_ess:
        return 1.0
    lo, hi = 0.0, 1.0 - phi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if ess(_tempered(log_w, ll, mid)) >= target_ess:
            lo = mid
        else:
            hi = mid
    return phi + max(lo, 1e-12 * (1.0 - phi))


@dataclass
class Refinement:
    """What a refinement did: the final particles and log-weights, and one record per step."""

    particles: pd.DataFrame
    log_weights: np.ndarray
    temperature: float = 1.0
    steps: list = field(default_factory=list)
    warnings: list = field(default_factory=list)

    @property
    def ess(self) -> float:
        return ess(self.log_weights)


def refine(prior: pd.DataFrame, space: InputSpace, evaluate: Callable[[int, pd.DataFrame], pd.DataFrame],
           settings: SMCSettings = SMCSettings(), report: Callable[[dict], None] | None = None) -> Refinement:
    """Reach the posterior from the prior's samples.

    ``prior``: one row per prior sample, its inputs and ``log_likelihood`` (and any payload:
    life, predictions); ``evaluate(round, proposals)`` returns the same columns for the
    proposed input rows, in their order (one campaign).  With enough effective samples
    under the prior's own weights nothing is run; else tempering steps, each a resampling
    and moves until the particles made ``accepted_moves`` accepted moves on average, until
    phi = 1 and either the weights keep
    ``min_ess`` or, after the last resampling, ``min_ess`` distinct particles are reached.
    """
    st = settings
    P = prior.reset_index(drop=True)
    log_w = np.zeros(len(P))
    ll = P["log_likelihood"].to_numpy(dtype=float)
    out = Refinement(P, ll.copy(), 1.0)
    if not np.isfinite(ll).any():
        raise ValueError("no sample has a finite likelihood")
    if ess(ll) >= st.min_ess:
        return out
    if not space.moved:  # nothing to move (fixed, grid or listed inputs): the weights are all there is
        out.warnings.append(f"effective sample size {ess(ll):.0f} is below min_ess = {st.min_ess}, and no sampled "
                            "input can be moved (fixed, grid or listed only): run a larger campaign")
        return out
    phi, rnd, step, scale = 0.0, 0, 0, 1.0
    weighted_final = False
    while True:
        ll = P["log_likelihood"].to_numpy(dtype=float)
        if phi < 1.0:
            new = next_temperature(log_w, ll, phi, st.ess_fraction * min(len(P), st.particles))
            log_w = _tempered(log_w, ll, new - phi)
            phi = new
            record = {"step": step, "temperature": phi, "ess": ess(log_w), "particles": len(P)}
            if phi >= 1.0 and ess(log_w) >= st.min_ess:
                out.steps.append(record | {"resampled": False})
                weighted_final = True
                break
        else:
            record = {"step": step, "temperature": phi, "ess": ess(log_w), "particles": len(P)}
        idx = systematic_resample(normalized(log_w), st.particles, np.random.default_rng([st.seed, 0, step]))
        P = P.iloc[idx].reset_index(drop=True)
        log_w = np.zeros(len(P))
        record |= {"resampled": True, "moves": []}
        accepted = 0.0  # mean accepted moves per particle since the resampling
        while rnd < st.max_rounds and (accepted < st.accepted_moves or (phi >= 1.0 and space.distinct(P) < st.min_ess)):
            P, acc = move(P, space, phi, scale, evaluate, rnd, st.seed)
            accepted += acc
            record["moves"].append({"round": rnd, "scale": scale, "acceptance": acc, "distinct": space.distinct(P)})
            if report:
                report({"step": step, "temperature": phi, **record["moves"][-1]})
            scale *= 0.5 if acc < 0.15 else 1.5 if acc > 0.45 else 1.0  # towards ~0.25 acceptance
            rnd += 1
        out.steps.append(record)
        step += 1
        if phi >= 1.0 or rnd >= st.max_rounds:
            break
    if phi < 1.0:  # out of rounds before phi reached 1: importance weights to the posterior
        log_w = _tempered(log_w, P["log_likelihood"].to_numpy(dtype=float), 1.0 - phi)
        out.warnings.append(f"max_rounds = {st.max_rounds} reached at temperature {phi:.3g}: the posterior is "
                            f"an importance-weighted estimate with effective sample size {ess(log_w):.0f}")
        phi = 1.0
    elif not weighted_final and space.distinct(P) < st.min_ess:
        out.warnings.append(f"max_rounds = {st.max_rounds} reached with {space.distinct(P)} distinct particles, "
                            f"fewer than min_ess = {st.min_ess}")
    out.particles, out.log_weights, out.temperature = P, log_w, phi
    return out


def move(P: pd.DataFrame, space: InputSpace, phi: float, scale: float,
         evaluate: Callable[[int, pd.DataFrame], pd.DataFrame], rnd: int, seed: int) -> tuple[pd.DataFrame, float]:
    """One Metropolis-Hastings move of every particle, invariant for prior x
    likelihood^phi; returns the moved particles and the acceptance rate."""
    rng = np.random.default_rng([seed, 1, rnd])
    n = len(P)
    prop = P[space.inputs].copy()
    z = space.to_z(P)
    d = z.shape[1]
    z_new = z
    if d:
        cov = np.atleast_2d(np.cov(z, rowvar=False, ddof=0)) + 1e-4 * np.eye(d)  # floor: 1 % of the prior's std
        chol = np.linalg.cholesky(cov * (2.38**2 / d) * scale**2)
        z_new = z + rng.standard_normal((n, d)) @ chol.T
        for k, v in space.from_z(z_new).items():
            prop[k] = v
    for k in space.discrete:
        values = np.asarray(space.spec.inputs[k].values, dtype=float)
        redraw = rng.random(n) < 0.5
        picks = values[rng.integers(0, len(values), n)]
        prop[k] = np.where(redraw, picks, prop[k].to_numpy())
    u = rng.random(n)
    changed = space.in_range(prop) & (prop[space.moved].to_numpy() != P[space.moved].to_numpy()).any(axis=1)
    ll_old = P["log_likelihood"].to_numpy(dtype=float)
    ll_new = np.full(n, -np.inf)
    new = None
    if changed.any():
        new = evaluate(rnd, prop[changed].reset_index(drop=True))
        ll_new[changed] = new["log_likelihood"].to_numpy(dtype=float)
    with np.errstate(invalid="ignore"):
        log_alpha = -0.5 * np.sum(z_new**2 - z**2, axis=1) + phi * (ll_new - ll_old)
    accept = changed & (np.log(u) < log_alpha)
    if not accept.any():
        return P, 0.0
    idx = np.flatnonzero(accept)
    rows = new.iloc[np.flatnonzero(accept[changed])][list(P.columns)].set_axis(idx)
    return pd.concat([P.drop(index=idx), rows]).sort_index(), float(accept.mean())
