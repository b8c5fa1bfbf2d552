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


def _bootstrap(res, confidence: float, n_resamples: int, seed: int):
    """``res.bootstrap`` (BCa intervals) seeded, and whether its distribution was degenerate.

    ``SobolResult.bootstrap`` draws from numpy's global random state (scipy 1.17 takes no rng
    there): it is seeded for a reproducible analysis and the caller's state put back.  The BCa
    interval cannot be computed where the jackknife values of an index are all equal (a
    degenerate distribution): scipy then warns (``DegenerateDataWarning``, and a 0/0 in its
    acceleration) and returns NaN, which the caller reports as no interval.  Only these two
    warnings of this call are taken as that signal; any other is passed on."""
    saved = np.random.get_state()
    try:
        np.random.seed(seed)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            boot = res.bootstrap(confidence_level=confidence, n_resamples=n_resamples)
    finally:
        np.random.set_state(saved)
    degenerate = False
    for w in caught:
        if issubclass(w.category, stats.DegenerateDataWarning) or (
                issubclass(w.category, RuntimeWarning) and "_resampling" in w.filename):
            degenerate = True
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return boot, degenerate


def _ci(ci, d: int) -> list:
    """[d, 2] (low, high) of a bootstrap interval of one output's d indices (None where the
    bootstrap distribution was degenerate: no interval)."""
    lo, hi = np.reshape(ci.low, (-1, d))[0], np.reshape(ci.high, (-1, d))[0]
    return [[float(a), float(b)] if np.isfinite(a) and np.isfinite(b) else [None, None] for a, b in zip(lo, hi)]


def sobol_from_design(y, d: int, confidence: float = 0.9, n_resamples: int = 999, seed: int = 0) -> dict:
    """First- and total-order indices of output ``y`` evaluated on a Saltelli design (rows in
    :func:`saltelli_unit` order), with bootstrap BCa intervals.

    Two cases have no bootstrap to speak of and are answered exactly instead: an input whose
    AB_i rows give exactly the A rows' outputs does not act on the output at all (ln Lambda
    and the wear coefficient, docs/model.md section 12), so both its indices are 0, interval
    [0, 0] (listed in ``inert``); and an output that does not vary has no variance to split
    (``constant``: every index None).  Where the bootstrap distribution of an index is still
    degenerate (a few base samples) its interval is None and ``degenerate`` is true."""
    y = np.asarray(y, dtype=float)
    n = base_size(len(y), d)
    if n is None:
        raise ValueError(f"{len(y)} outputs are no Saltelli design over {d} inputs")
    if not np.all(np.isfinite(y)):
        raise ValueError("the output must be finite for every sample")
    out = {"first_order": [0.0] * d, "total_order": [0.0] * d, "first_order_ci": [[0.0, 0.0]] * d,
           "total_order_ci": [[0.0, 0.0]] * d, "n": n, "confidence": confidence, "inert": [], "constant": False,
           "degenerate": False}
    if np.ptp(y) == 0:
        none = [None] * d
        return out | {"first_order": none, "total_order": none, "first_order_ci": [[None, None]] * d,
                      "total_order_ci": [[None, None]] * d, "constant": True}
    f_A, f_B, f_AB = y[:n], y[n:2 * n], y[2 * n:].reshape(d, n)
    acting = [i for i in range(d) if not np.array_equal(f_AB[i], f_A)]
    out["inert"] = [i for i in range(d) if i not in acting]
    if not acting:
        return out
    # the estimators of input i read f_A, f_B and f_AB_i alone, so the inputs that act are
    # estimated by themselves; scipy's sobol_indices fails on a single input (its indices come
    # back as a scalar), so one acting input is given twice and read once
    blocks = acting if len(acting) > 1 else acting * 2
    m = len(blocks)
    res = stats.sobol_indices(func={"f_A": f_A[None, :], "f_B": f_B[None, :], "f_AB": f_AB[blocks][:, None, :]}, n=n)
    boot, degenerate = _bootstrap(res, confidence, n_resamples, seed)
    first, total = np.reshape(res.first_order, (-1, m))[0], np.reshape(res.total_order, (-1, m))[0]
    first_ci, total_ci = _ci(boot.first_order.confidence_interval, m), _ci(boot.total_order.confidence_interval, m)
    for j, i in enumerate(acting):
        out["first_order"][i], out["total_order"][i] = float(first[j]), float(total[j])
        out["first_order_ci"][i], out["total_order_ci"][i] = first_ci[j], total_ci[j]
    out["degenerate"] = degenerate
    return out
