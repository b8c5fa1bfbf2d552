"""The sampled design of a campaign: one row per sample, drawn at once from the seed, so
every shard, batch size and executor sees the same inputs."""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pandas as pd
from scipy import stats
from scipy.stats import qmc

from ..errors import SpecError
from ..stage import SAMPLED_INPUTS
from .spec import CampaignSpec, drawn_inputs


def unit_samples(method: str, n: int, dims: int, seed: int) -> np.ndarray:
    """[n, dims] points in [0, 1): plain random, Latin hypercube, scrambled Sobol, or the
    Saltelli pick-freeze design of :mod:`taichi_wear.campaign.sobol`."""
    if dims == 0:
        return np.zeros((n, 0))
    if method == "saltelli":
        from .sobol import saltelli_unit

        return saltelli_unit(n, dims, seed)
    if method == "random":
        return np.random.default_rng(seed).random((n, dims))
    if method == "lhs":
        return qmc.LatinHypercube(d=dims, seed=seed).random(n)
    with warnings.catch_warnings():  # balance properties want n = 2^m; any n is still valid
        warnings.simplefilter("ignore", UserWarning)
        return qmc.Sobol(d=dims, scramble=True, seed=seed).random(n)


def frozen(dist):
    """The ``scipy.stats`` distribution of a continuous input distribution (uniform, normal,
    truncated normal, lognormal, or the one a ``fit`` gives)."""
    if dist.distribution == "fit":
        dist = dist.fitted()
    kind = dist.distribution
    if kind == "uniform":
        return stats.uniform(dist.low, dist.high - dist.low)
    if kind == "normal":
        return stats.norm(dist.mean, dist.std)
    if kind == "truncated_normal":
        a, b = (dist.low - dist.mean) / dist.std, (dist.high - dist.mean) / dist.std
        return stats.truncnorm(a, b, loc=dist.mean, scale=dist.std)
    if kind == "lognormal":  # exp(N(ln median, sigma^2))
        return stats.lognorm(s=dist.sigma, scale=dist.median)
    raise ValueError(f"{kind} is not a continuous distribution")


def transform(dist, u: np.ndarray) -> np.ndarray:
    """Map uniform u to the distribution by its quantile function."""
    if dist.distribution == "empirical":
        v = np.asarray(dist.values, dtype=float)
        return v[np.minimum((u * len(v)).astype(int), len(v) - 1)]
    return frozen(dist).ppf(u)


def cdf(dist, x: np.ndarray) -> np.ndarray:
    """The distribution function of a continuous input distribution: the inverse of
    :func:`transform`."""
    return frozen(dist).cdf(np.asarray(x, dtype=float))


def build_design(spec: CampaignSpec) -> pd.DataFrame:
    """``sample_id`` and one column per sampled input, ``spec.samples`` rows."""
    n = spec.samples
    drawn = drawn_inputs(spec)
    grid = [k for k, d in spec.inputs.items() if d.distribution == "grid"]
    u = unit_samples(spec.sampling, n, len(drawn), spec.seed)
    out = {"sample_id": np.arange(n, dtype=np.int64)}
    for key, dist in spec.inputs.items():
        if dist.distribution == "fixed":
            out[key] = np.full(n, float(dist.value))
        if dist.distribution == "listed":
            out[key] = np.asarray(dist.values, dtype=float)
    for j, key in enumerate(drawn):
        out[key] = transform(spec.inputs[key], u[:, j])
    if grid:
        cells = list(itertools.product(*(spec.inputs[k].values for k in grid)))
        idx = np.arange(n) % len(cells)
        for j, key in enumerate(grid):
            out[key] = np.array([cells[i][j] for i in idx], dtype=float)
    return pd.DataFrame(out)


def independent_draws(samples: pd.DataFrame, spec: CampaignSpec) -> pd.DataFrame:
    """The rows of ``samples`` that are independent draws from the input distribution: all
    of them, except in a Saltelli design, whose AB_i rows share all but one coordinate with
    A, so that only the A and B rows (the first 2 n sample ids) are."""
    if spec.sampling != "saltelli":
        return samples
    from .sobol import base_size

    n = base_size(spec.samples, len(drawn_inputs(spec)))
    return samples[samples["sample_id"] < 2 * n]


def check_drawn_values(spec: CampaignSpec) -> None:
    """Every drawn value must lie in its input's physical range too: an unbounded
    distribution (normal, lognormal) can reach outside it in the tails."""
    design = build_design(spec)
    for key in spec.inputs:
        rng = SAMPLED_INPUTS[key]
        bad = ~design[key].map(rng.ok)
        if bad.any():
            v = float(design.loc[bad, key].iloc[0])
            raise SpecError(f"inputs.{key}", v, f"a drawn value (sample {int(design.loc[bad, 'sample_id'].iloc[0])}) "
                            f"lies {rng.message()}; narrow or truncate the distribution")
