"""A campaign sized by its precision (``taichi-wear campaign SPEC --precision P``): the shards run
in order until the B10's confidence interval is within +-P % of the estimate, then the campaign
stops (docs/outputs.md, "Precision stop").

The B10 is the one ``analyze`` reports first: with the wear coefficient integrated out exactly
where that applies (:func:`taichi_wear.campaign.kscale.b_lives`, docs/model.md section 12),
otherwise the Kaplan-Meier B10 of the lives (:func:`taichi_wear.campaign.life.kaplan_meier`).
Both are computed on the independent draws of the finished shards
(:func:`taichi_wear.campaign.design.independent_draws`), with ``analyze``'s confidence and
bootstrap seed, so ``analyze`` of the stopped result set reports the same interval.

The shards hold the design's rows in order (:func:`taichi_wear.campaign.sharing.shard_members`)
and run in order, so the finished shards are a prefix of the design (after a ``--resume``, with
whatever shards an earlier run finished: rows fixed before any outcome was seen, a sample
too): of a random or Latin hypercube design, draws from the input distribution; of a scrambled
Sobol sequence (``sobol``, and the A and B blocks of ``saltelli``), its first points.  A grid's
prefix is a corner of the grid, not a sample of anything: a grid campaign cannot stop at a
precision.

Stopping the first time an interval is narrow enough is a sequential rule: the interval of
the stopped campaign covers a little less often than its nominal 90 % (Siegmund, *Sequential
Analysis*, 1985, ch. 1), the more so the earlier it stops; hence at least
:data:`MIN_DRAWS` independent draws before the first check.

Layer: beside :mod:`.analyze`, below the execution (:mod:`.run`); no I/O.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..errors import SpecError
from . import life as lifelib

# the fewest independent draws a precision check is made on: below 16, the Kaplan-Meier B10 has
# no lower bound at 90 % (life.kaplan_meier: n <= 28 leaves it open) and the bootstrap interval of
# the k-integrated B10 rests on a handful of distinct lives
MIN_DRAWS = 16


def check_precision_allowed(spec, precision_percent: float, distributed: bool) -> None:
    """Refuse, in one line naming the option, a precision stop that cannot be made: on a grid
    design (its prefix is no sample) or with shards that finish out of order (an executor)."""
    grid = [k for k, d in spec.inputs.items() if d.distribution == "grid"]
    if grid:
        raise SpecError("--precision", precision_percent, f"inputs.{grid[0]} is a grid: the first shards of a grid "
                        "are a corner of it, not a sample, so a grid campaign cannot stop at a precision")
    if distributed:
        raise SpecError("--precision", precision_percent, "cannot be combined with --workers or --scheduler (the "
                        "shards must finish in order for the stop to be decided on a prefix of the design)")


def b10_precision(samples: pd.DataFrame, spec, confidence: float = lifelib.CONFIDENCE) -> dict | None:
    """The B10 of the finished samples and its interval's half-width in percent of it:
    ``{"method", "estimate", "ci", "half_width_percent", "draws"}``, lives in sun revolutions;
    None with fewer than :data:`MIN_DRAWS` independent draws.  ``half_width_percent`` is inf
    while the interval is open (a B10 beyond the horizon, or an open Kaplan-Meier bound)."""
    from . import kscale
    from .design import independent_draws

    ok = independent_draws(samples[samples["status"] == "ok"], spec)
    if len(ok) < MIN_DRAWS:
        return None
    applies, _ = kscale.applicable(spec)
    if applies:
        lives = kscale.b_lives(ok["k_life_m2_per_N"].to_numpy(dtype=float),
                               ok["k_life_censored"].to_numpy(dtype=bool),
                               kscale.k_distribution(spec.inputs[kscale.K_INPUT]), spec.life.cycle_limit,
                               fractions={"B10": lifelib.B_FRACTIONS["B10"]}, confidence=confidence)
        b, method = lives.lives["B10"], "k_integrated"
    else:
        km = lifelib.kaplan_meier(ok["life_cycles"].to_numpy(dtype=float), ok["censored"].to_numpy(dtype=bool),
                                  confidence)
        b, method = km.b_life(lifelib.B_FRACTIONS["B10"]), "kaplan_meier"
    est, (lo, hi) = b["estimate"], b["ci"]
    half = math.inf if est is None or lo is None or hi is None else 100.0 * (hi - lo) / (2.0 * est)
    return {"method": method, "estimate": est, "ci": [lo, hi], "half_width_percent": half, "draws": int(len(ok))}


def reached(check: dict | None, precision_percent: float) -> bool:
    """Whether a :func:`b10_precision` check meets the target half-width [percent]."""
    return check is not None and bool(np.isfinite(check["half_width_percent"])) \
        and check["half_width_percent"] <= precision_percent
