"""Variance-based sensitivity: the Saltelli sampling design and first- and total-order Sobol
indices with bootstrap intervals, computed by ``scipy.stats.sobol_indices`` (Saltelli et al.,
Comput. Phys. Commun. 181 (2010) 259, the estimators scipy implements).

The design is the pick-freeze scheme: two independent matrices A and B of n points each
(the two halves of one scrambled Sobol' sequence in 2 d dimensions) and, for every input
i, the matrix AB_i = A with its column i taken from B.  A campaign with
``sampling = "saltelli"`` runs the rows in the order A, B, AB_0, ..., AB_{d-1}, so
``samples`` must be n (d + 2) with n a power of two.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import stats
from scipy.stats import qmc


def base_size(samples: int, d: int) -> int | None:
    """n of a Saltelli design of ``samples`` rows over d inputs, or None if there is none."""
    if d < 1 or samples % (d + 2):
        return None
    n = samples // (d + 2)
    return n if n >= 2 and (n & (n - 1)) == 0 else None


def valid_sizes(d: int, near: int) -> tuple[int, int]:
    """The Saltelli sample counts n (d + 2) just below and above ``near``."""
    n = 2 ** max(1, int(np.floor(np.log2(max(near / (d + 2), 2)))))
    return n * (d + 2), 2 * n * (d + 2)


def saltelli_unit(samples: int, d: int, seed: int) -> np.ndarray:
    """[samples, d] points in [0, 1): A, B, then AB_i for i = 0 ... d - 1."""
    n = base_size(samples, d)
    if n is None:
        raise ValueError(f"{samples} samples is no Saltelli design over {d} inputs")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        base = qmc.Sobol(d=2 * d, scramble=True, seed=seed).random(n)
    A, B = base[:, :d], base[:, d:]
    blocks = [A, B]
    for i in range(d):
        AB = A.copy()
        AB[:, i] = B[:, i]
        blocks.append(AB)
    return np.concatenate(blocks)


def _ci(ci, d: int) -> list:
    """[d, 2] (low, high) of a bootstrap interval of one output's d indices."""
    return np.column_stack([np.reshape(ci.low, (-1, d))[0], np.reshape(ci.high, (-1, d))[0]]).tolist()


def sobol_from_design(y, d: int, confidence: float = 0.9, n_resamples: int = 999, seed: int = 0) -> dict:
    """First- and total-order indices of output ``y`` evaluated on a Saltelli design (rows in
    :func:`saltelli_unit` order), with bootstrap percentile intervals."""
    y = np.asarray(y, dtype=float)
    n = base_size(len(y), d)
    if n is None:
        raise ValueError(f"{len(y)} outputs are no Saltelli design over {d} inputs")
    if not np.all(np.isfinite(y)):
        raise ValueError("the output must be finite for every sample")
    f = {"f_A": y[:n][None, :], "f_B": y[n:2 * n][None, :], "f_AB": y[2 * n:].reshape(d, 1, n)}
    res = stats.sobol_indices(func=f, n=n)
    # SobolResult.bootstrap draws from numpy's global random state (scipy 1.17 takes no rng
    # there): seed it for a reproducible analysis, and put the caller's state back
    saved = np.random.get_state()
    try:
        np.random.seed(seed)
        boot = res.bootstrap(confidence_level=confidence, n_resamples=n_resamples)
    finally:
        np.random.set_state(saved)
    return {"first_order": np.reshape(res.first_order, (-1, d))[0].tolist(),
            "total_order": np.reshape(res.total_order, (-1, d))[0].tolist(),
            "first_order_ci": _ci(boot.first_order.confidence_interval, d),
            "total_order_ci": _ci(boot.total_order.confidence_interval, d),
            "n": n, "confidence": confidence}
