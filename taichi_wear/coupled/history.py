"""The record of a coupled run, and the one rule by which anything reads it at a cycle count.

What a wear history is
----------------------
The coupled loop (:mod:`.loop`) advances the wear in stages.  At every stage start it records,
for every history of the batch, the time (cycles N and the k-free time lambda = k N
[m^2/N x rev], docs/model.md section 12), the wear profile of every flank, and the stage
statistics of the dynamics at that profile (DTE, loaded stiffness, load sharing, ...).
:class:`WearHistory` holds that record; :meth:`WearHistory.stages_frame` lays it out as the
stage rows that a result set stores (one row per sample, duty bin and own stage).

The reading rule (docs/model.md section 11)
-------------------------------------------
Every reader of "the state at N cycles" -- the milestone columns of a campaign, the predictions
of ``taichi-wear update`` and its k-integrated likelihood -- reads the stage rows of one sample
through :meth:`StageHistory.at`: **a recorded quantity at time t is the linear interpolation, in
the time axis asked for (cycles or lambda), of its values at the sample's own stage starts
around t; NaN past the last stage start.**  For the wear columns this is exact where the
worn-most point stays put within a stage (each point wears linearly across a stage: every stage
update, relax, AB2 or Euler, applies one mean rate, docs/model.md section 6); where it moves,
the interpolated maximum is an upper bound of the maximum of the interpolated profile, by at
most the stage's wear increment.  The dynamic
statistics are known at stage starts only, and their interpolation is second order in the
stage length.  Because lambda = k N row by row, reading in cycles at N and in lambda at k N
give the same number to rounding (tested to 1e-12).

Row axes
--------
Batched arrays with two axes in their rows lay them out sample-major, by one
:class:`taichi_wear.layouts.RowAxis`: sample x the planets that have flanks of their own
(``MeshTables.planets``), sample x the duty bins of an operating group or of the stage rows.

Layer: the coupled loop's record; the campaign and the updating read it, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry import FLANK_NAMES, PLANET_FLANKS, PlanetaryGeometry
from ..layouts import RowAxis

CYCLES = "cycles"                    # the time axis in sun revolutions
K_CYCLES = "k_cycles_m2_per_N"       # the k-free time lambda = k N [m^2/N x rev] (docs/model.md section 12)
PAST_END_RTOL = 1e-12                # a time this close above the last stage start still reads it (rounding)


@dataclass
class WearHistory:
    """Everything a coupled run produced, batch axis second (stage first)."""

    geometry: PlanetaryGeometry
    flank_roll_m: np.ndarray           # [4, n_prof]
    cycles: list = field(default_factory=list)     # per stage [B]
    k_cycles: list = field(default_factory=list)   # per stage [B]: k x cycles [m^2/N x rev], the k-free time
    profiles_m: list = field(default_factory=list)  # per stage [B, 4, n_prof], at the stage start (with
                                                    # planets of their own: the most worn planet's planet flanks)
    planet_profiles_m: list = field(default_factory=list)  # per stage [B, N, 2, n_prof] every planet's two
                                                           # flanks when each wears on its own, else empty
    rows: list = field(default_factory=list)       # per stage: {column: [B n_bins]} (RowAxis(n_bins))
    lambda_profiles: list = field(default_factory=list)  # lubricated, per stage [B, P, 4, n_prof]: the least
                                                         # specific film thickness at every flank point, row by
                                                         # row as the wear (duty bin 0; NaN where no contact was
                                                         # centred), else empty
    life_cycles: np.ndarray | None = None          # [B] cycles at the wear limit (nan: censored)
    end_cycles: np.ndarray | None = None
    failure_mode: np.ndarray | None = None         # [B] str: "" (censored), "wear_<flank>" ("_p<n>" for planet
                                                   # n's own flank), "dte_growth"
    diverged: np.ndarray | None = None             # [B] bool
    n_bins: int = 1                                # duty bins: rows hold [B x n_bins] statistics, sample-major
    relief_m: np.ndarray | None = None             # [B, 4, n_prof] profile modifications under the wear, or None
    duty: object = None                            # the DutyCycle, or None (one operating point)
    density_kg_per_m3: float | None = None         # of the gears' material: the stage rows' mass loss (section 15)

    @property
    def bins(self) -> RowAxis:
        """The row axis of the stage statistics: sample x duty bin."""
        return RowAxis(self.n_bins)

    def own_stages(self) -> list[np.ndarray]:
        """Per stage, the samples whose own run includes it: stage 0 and every stage after a
        wear increment.  A batch goes on until its last sample is done; the stages after a
        sample's own end are not integrated for it (NaN statistics) and are left out."""
        keep = [np.ones(len(self.cycles[0]), dtype=bool)]
        for prev, cur in zip(self.k_cycles, self.k_cycles[1:]):  # in k-free time: the same for every k
            keep.append(cur > prev)
        return keep

    def mass_loss_kg(self, s: int) -> dict:
        """{member: [B]} the mass [kg] every member has lost at the start of stage ``s``
        (``wear.mass.planetary_mass_loss_kg``): sun, planets (all), ring, total, and with planets of
        their own each planet's."""
        from ..wear.mass import planetary_mass_loss_kg

        return planetary_mass_loss_kg(self.profiles_m[s], self.flank_roll_m, self.geometry, self.density_kg_per_m3,
                                      self.planet_profiles_m[s] if self.planet_profiles_m else None)

    def stages_frame(self):
        """One row per sample (and duty bin) and own stage: cycles, k-normalised cycles, wear
        per flank (maximum and mean; with planets of their own each planet's maximum), and the
        stage statistics."""
        import pandas as pd

        frames = []
        nb = self.n_bins
        rep = (lambda a: a) if self.duty is None else self.bins.of_samples
        for s, (cyc, prof, row, keep) in enumerate(zip(self.cycles, self.profiles_m, self.rows, self.own_stages())):
            d = {"sample": rep(np.arange(len(cyc))), "stage": s}
            if self.duty is not None:
                d["duty_bin"] = np.tile(np.arange(nb), len(cyc))
            d[CYCLES] = rep(cyc)
            d[K_CYCLES] = rep(self.k_cycles[s])  # k-normalised time (section 12)
            for f, name in enumerate(FLANK_NAMES):
                d[f"wear_max_{name}_m"] = rep(prof[:, f].max(-1))
                d[f"wear_mean_{name}_m"] = rep(prof[:, f].mean(-1))
            if self.planet_profiles_m:  # every planet's own flanks (docs/model.md section 13)
                own = self.planet_profiles_m[s]  # [B, N, 2, n]
                for n in range(own.shape[1]):
                    for j, f in enumerate(PLANET_FLANKS):
                        d[f"wear_max_{FLANK_NAMES[f]}_p{n}_m"] = rep(own[:, n, j].max(-1))
            if self.density_kg_per_m3 is not None:  # the mass every member has lost (section 15)
                for key, kg in self.mass_loss_kg(s).items():
                    d[f"mass_loss_{key}_mg"] = rep(kg * 1e6)
            d.update(row)
            frames.append(pd.DataFrame(d)[rep(keep)])
        return pd.concat(frames, ignore_index=True)

    def profiles_frame(self):
        """Wear depth along every flank at every stage: sample, stage, cycles, flank, roll_m,
        radius_m, wear_m (and relief_m, when the gear set has profile modifications; lambda_min, the
        least specific film thickness over the stage at the point, when it is lubricated); with
        planets of their own each planet's flanks as flank ``<flank>_p<n>`` too."""
        import pandas as pd

        geo = self.geometry
        teeth = (geo.sun, geo.planet, geo.planet, geo.ring)
        frames = []

        def frame(idx, s, cyc, f, label, wear_m, lam=None):  # one flank's rows of the samples ``idx`` at stage s
            n = wear_m.shape[-1]
            roll = self.flank_roll_m[f]
            d = {"sample": np.repeat(idx, n), "stage": s, CYCLES: np.repeat(cyc, n), "flank": label,
                 "roll_m": np.tile(roll, len(idx)), "radius_m": np.tile(np.hypot(teeth[f].base_radius_m, roll), len(idx)),
                 "wear_m": wear_m.ravel()}
            if self.relief_m is not None:  # the profile modification under the wear
                d["relief_m"] = self.relief_m[idx, f].ravel()
            if self.lambda_profiles:  # the film along the path (docs/model.md section 14)
                d["lambda_min"] = (np.full(wear_m.size, np.nan) if lam is None else lam.ravel())
            return pd.DataFrame(d)

        for s, (cyc, prof, keep) in enumerate(zip(self.cycles, self.profiles_m, self.own_stages())):
            idx = np.nonzero(keep)[0]
            cyc, prof = cyc[idx], prof[idx]
            lam = self.lambda_profiles[s][idx] if self.lambda_profiles else None  # [b, P, 4, n]
            own = self.planet_profiles_m[s][idx] if self.planet_profiles_m else None  # [b, N, 2, n]
            for f, name in enumerate(FLANK_NAMES):
                lam_f = None
                if lam is not None:  # the film of the row whose wear the flank's rows show
                    row = np.zeros(len(idx), dtype=int)
                    if own is not None and f in PLANET_FLANKS:  # the most worn planet's (_worst_planet)
                        row = own[:, :, PLANET_FLANKS.index(f)].max(-1).argmax(1)
                    lam_f = lam[np.arange(len(idx)), row, f]
                frames.append(frame(idx, s, cyc, f, name, prof[:, f], lam_f))
            if own is not None:  # every planet's own flanks
                for n in range(own.shape[1]):
                    for j, f in enumerate(PLANET_FLANKS):
                        frames.append(frame(idx, s, cyc, f, f"{FLANK_NAMES[f]}_p{n}", own[:, n, j],
                                            None if lam is None else lam[:, n, f]))
        return pd.concat(frames, ignore_index=True)


@dataclass(frozen=True)
class StageHistory:
    """One sample's stage rows (of one duty bin), in time order: the time axes
    ``times[axis]`` [S] (:data:`CYCLES`, :data:`K_CYCLES`) and the recorded ``values[quantity]`` [S]."""

    times: dict
    values: dict

    def at(self, quantity: str, t, axis: str = CYCLES) -> np.ndarray:
        """``quantity`` at the times ``t`` (any shape) of ``axis``: the reading rule of this
        module's docstring, linear between the own stage starts, NaN past the last one."""
        time = self.times[axis]
        t = np.asarray(t, dtype=float)
        return np.where(t <= time[-1] * (1 + PAST_END_RTOL), np.interp(t, time, self.values[quantity]), np.nan)


def stage_histories(stages, sample_ids, quantities, duty_bin=None, axes=(CYCLES,)):
    """Each sample's :class:`StageHistory` from stage rows (a DataFrame with ``sample_id``, the
    time ``axes`` and the ``quantities``; with ``duty_bin`` given, that bin's rows): yields
    (row of the sample in ``sample_ids``, history) for every sample that has rows."""
    pos = {int(s): i for i, s in enumerate(np.asarray(sample_ids))}
    rows = stages if duty_bin is None or "duty_bin" not in stages else stages[stages["duty_bin"] == duty_bin]
    cols = sorted(set(quantities))
    s = rows[["sample_id", *axes, *cols]].sort_values(["sample_id", axes[0]], kind="stable")
    ids = s["sample_id"].to_numpy()
    if not len(ids):
        return
    starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
    ends = np.r_[starts[1:], len(ids)]
    times = {a: s[a].to_numpy(dtype=float) for a in axes}
    vals = {q: s[q].to_numpy(dtype=float) for q in cols}
    for a, e in zip(starts, ends):
        i = pos.get(int(ids[a]))
        if i is not None:
            yield i, StageHistory({ax: t[a:e] for ax, t in times.items()}, {q: v[a:e] for q, v in vals.items()})


# the function forms, for callers that hold a history: stages_frame(run_coupled(...))
stages_frame = WearHistory.stages_frame
profiles_frame = WearHistory.profiles_frame
