"""Samples that share one coupled history: the wear coefficient is an exact scale.

Why a campaign integrates fewer histories than it has samples
-------------------------------------------------------------
The wear laws are linear in the wear coefficient k and k enters nothing else, so the coupled
loop runs in the k-free time lambda = k N [m^2/N x rev] and its whole history in lambda (the
profiles, the stage statistics, the end of life) does not depend on k (docs/model.md
section 12).  The stages follow the wear alone: a campaign's loop lands on no milestone and on
no cycle limit (those are cycle counts, lambda = k N differs with k); it stops at end of life or
at the k-free end max(k N_limit, Lambda_max).  Two design rows with the same inputs but k and
the same k-free end therefore have the same history, bit for bit, and a campaign integrates it
once (:func:`history_of`).  Each row then reads its own answers from it with its own k
(:func:`expand`): cycles = lambda / k, the very operation by which the loop turns lambda into
cycles, so a row's numbers are those it would get if it were integrated alone (tested).

A Saltelli design over k and d - 1 other inputs repeats every row's other inputs once in an
AB_i block (AB_k keeps A's other inputs, and the AB block of the other inputs, with d = 2, keeps
B's): the default campaign's 1024 samples are 512 histories.  The independent updating
particles that resampling duplicates are another case.

Milestones
----------
A row's milestone N lies at lambda = k N inside one of its history's stages.  Within a stage
every flank point wears linearly in lambda (the stage update, ``coupled.loop``), so the wear at
the milestone is the linear interpolation of the stage's two profiles, exactly what the loop's
own update gives there, and its maxima are taken over that profile.  The dynamic statistics
(DTE and vibration std, loaded stiffness, load sharing) are known at the stage starts only and
are interpolated linearly between them: second order in the stage length (measured against
stages landed on the milestones: docs/model.md section 12).

Layer: between the campaign's design (:mod:`.design`) and its shards (:mod:`.run`); no I/O.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..geometry import FLANK_NAMES, PLANET_FLANKS

K_INPUT = "wear_coefficient_m2_per_N"
# the stage statistics a milestone reports besides the wear (interpolated between stage starts)
MILESTONE_DYNAMICS = ("dte_sp_m_std", "dte_rp_m_std", "sun_velocity_x_m_per_s_std", "loaded_stiffness_sp_mean_N_per_m",
                      "load_sharing_factor_sp")


def history_of(design: pd.DataFrame, inputs: list[str], cycle_limit: float,
               horizon_m2_per_N: float | None) -> np.ndarray:
    """[n] for every design row, the first row whose coupled history it reads: the first row
    with the same value of every input but k and the same k-free end (:func:`k_free_end`);
    itself where there is none.  Without a k-free horizon the history ends at k x the cycle
    limit, and only rows with equal k share one (repeated rows)."""
    from ..coupled.loop import k_free_end  # the loop's own end, so that the key cannot drift from it

    n = len(design)
    own = np.arange(n)
    if n == 0:
        return own
    k = design[K_INPUT].to_numpy(dtype=float) if K_INPUT in design.columns else np.ones(n)
    key = {c: design[c].to_numpy(dtype=float) for c in inputs if c != K_INPUT}
    key["_end"] = k_free_end(k, cycle_limit, horizon_m2_per_N)
    group = pd.DataFrame(key).groupby(list(key), sort=False, dropna=False).ngroup().to_numpy()
    first = np.full(group.max() + 1, n)
    np.minimum.at(first, group, own)
    return first[group]


def shard_members(history: np.ndarray, histories_per_shard: int) -> list[np.ndarray]:
    """The sample ids (design rows) of every shard: ``histories_per_shard`` histories, in the
    order of their first rows, and every row that reads one of them.  Without shared histories
    these are the contiguous ranges of ``histories_per_shard`` rows."""
    heads = np.flatnonzero(history == np.arange(len(history)))
    out = []
    for s in range(0, len(heads), histories_per_shard):
        out.append(np.flatnonzero(np.isin(history, heads[s:s + histories_per_shard])))
    return out


def _stage_index(lam: np.ndarray, own: np.ndarray, lam_m: np.ndarray):
    """For rows of histories with k-free stage starts ``lam`` [S, R] (``own`` [S, R]: the stages
    of each history's own run) and k-free milestones ``lam_m`` [R]: the stage s of each row whose
    [lam_s, lam_(s+1)] holds its milestone, the next own stage and the fraction theta of the way;
    ``reached`` False where the history ended before the milestone."""
    S, R = lam.shape
    big = np.where(own, lam, np.inf)           # stages after a history's end: never chosen
    s = np.sum(big <= lam_m[None], axis=0) - 1  # the last own stage start at or before the milestone
    s = np.maximum(s, 0)
    last = S - 1 - np.argmax(own[::-1], axis=0)  # each history's last own stage
    nxt = np.minimum(s + 1, last)
    cols = np.arange(R)
    lo, hi = lam[s, cols], lam[nxt, cols]
    with np.errstate(divide="ignore", invalid="ignore"):
        theta = np.where(hi > lo, (lam_m - lo) / (hi - lo), 0.0)
    reached = lam_m <= lam[last, cols] * (1 + 1e-12)
    return s, nxt, np.clip(theta, 0.0, 1.0), reached


def milestone_columns(hist, rows: np.ndarray, k: np.ndarray, milestones, cycle_limit: float = np.inf) -> dict:
    """{column: [R]} the state at every milestone [cycles] of each row (history ``rows[r]`` of
    ``hist``, wear coefficient ``k[r]``): the maxima of the wear profile interpolated linearly in
    the k-free time (the stage update's own law), with planets of their own each planet's (and
    the planet flanks' maxima the largest of theirs), and the stage statistics of
    :data:`MILESTONE_DYNAMICS` interpolated between stage starts; NaN where the row's life ended
    before the milestone or the milestone lies beyond ``cycle_limit``."""
    from ..coupled.loop import _own_stages

    lam = np.stack(hist.k_cycles)[:, rows]                      # [S, R]
    own = np.stack(_own_stages(hist))[:, rows]
    nb = hist.n_bins
    R = len(rows)
    dyn = {col: np.stack([np.asarray(r[col], dtype=float)[rows * nb] for r in hist.rows]) for col in MILESTONE_DYNAMICS}
    out = {}
    for m in milestones:
        tag = f"{int(m)}" if float(m).is_integer() else f"{m:g}"
        s, nxt, th, reached = _stage_index(lam, own, k * m)
        reached &= m <= cycle_limit * (1 + 1e-12)
        nan = lambda v: np.where(reached, v, np.nan)  # noqa: E731
        def between(per_stage, i, at):  # the profiles [len(at), ...] of rows ``at`` inside stage i
            a = per_stage[i][rows[at]]
            b = np.stack([per_stage[j][h] for j, h in zip(nxt[at], rows[at])])
            w = th[at].reshape((-1,) + (1,) * (a.ndim - 1))
            return (1 - w) * a + w * b

        peaks = {}  # column: [R], filled stage by stage (one stage's profiles at a time: memory)
        for i in np.unique(s):
            at = np.flatnonzero(s == i)
            p = between(hist.profiles_m, i, at)                  # [len(at), 4, n]
            for f, name in enumerate(FLANK_NAMES):
                peaks.setdefault(f"wear_max_{name}_m_at_{tag}", np.empty(R))[at] = p[:, f].max(-1)
            if hist.planet_profiles_m:  # every planet's own flanks [N, 2, n]
                q = between(hist.planet_profiles_m, i, at)
                for n in range(q.shape[1]):
                    for jf, f in enumerate(PLANET_FLANKS):
                        peaks.setdefault(f"wear_max_{FLANK_NAMES[f]}_p{n}_m_at_{tag}", np.empty(R))[at] = \
                            q[:, n, jf].max(-1)
        if hist.planet_profiles_m:  # a planet flank's maximum: the largest of the planets' own
            for f in PLANET_FLANKS:
                own_cols = [peaks[c] for c in peaks if c.startswith(f"wear_max_{FLANK_NAMES[f]}_p")]
                peaks[f"wear_max_{FLANK_NAMES[f]}_m_at_{tag}"] = np.max(own_cols, axis=0)
        out.update({c: nan(v) for c, v in peaks.items()})
        for col, v in dyn.items():
            a, b = v[s, np.arange(R)], v[nxt, np.arange(R)]
            # at a stage start exactly, its own value (the next stage's may be NaN: a divergence)
            out[f"{col}_at_{tag}"] = nan(np.where(th == 0.0, a, np.where(th == 1.0, b, a + th * (b - a))))
    return out
