"""The coupled wear-dynamics loop (paper Fig. 6), batched.

Per stage: TVMS of the worn profiles (stiffness kernel) -> dynamics, warm-started from the
previous stage, a few mesh periods to settle and whole periods recorded with the contact
integrals of every flank point (dynamics kernel) -> wear per engagement of every flank
point -> times the engagements of a stage (Eq. 19) -> accumulated wear.

The stage length is adaptive (Flodin & Andersson, Wear 207 (1997) 16): each sample's stage
lasts the number of cycles in which its fastest-wearing flank point gains
``max_increment_m`` (in oil ``lubricated_max_increment_m``), cut short at the cycle limit or at the wear limit, which ends the
sample's life.  A cycle is one revolution of the sun.  All teeth of a gear wear alike (the
paper's assumption).  Without manufacturing errors all planets do too, and the planet
flanks' wear is averaged over the recorded passes of all planets (the paper's assumption);
with pin errors or run-out (``gearset.Errors``) each planet has its own two flanks and its
own mesh tables, and the sun's and the ring's wear is the sum of what every planet does to
them (docs/model.md section 13).
"""

from __future__ import annotations

import numpy as np

from ..geometry import FLANK_NAMES, N_FLANKS, PLANET_FLANKS, RING_FLANK, SUN_FLANK
from ..layouts import RowAxis
from ..stage import SampleInputs, Stage
from ..stiffness.load_sharing import solve_deflection
from ..wear.laws import wear_law
from .history import WearHistory
from .settings import WearSettings, settling_steps


def stage_rate(rate, prev_rate, dN, dN_prev):
    """The mean wear rate over a stage of length dN (in the loop's time, k-normalised cycles;
    the rate per unit of it), second order in the stage
    length: the rate extrapolated linearly from the last two stages (variable-step
    Adams-Bashforth 2), r_n + (r_n - r_(n-1)) dN / (2 dN_(n-1)); never negative, so wear
    never decreases.  ``prev_rate`` None (the first stage): the rate of the stage start."""
    if prev_rate is None:
        return rate
    col = (slice(None),) + (None,) * (rate.ndim - 1)  # a per-sample [B] against [B, ...]
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.where(dN_prev[col] > 0, (rate - prev_rate) / dN_prev[col], 0.0)
    # extrapolate at most two previous stage lengths ahead: after a stage cut short (a
    # milestone), a slope taken over a few cycles must not be amplified over a long stage
    reach = np.minimum(dN, 2.0 * dN_prev)
    return np.maximum(rate + 0.5 * reach[col] * slope, 0.0)


def relaxed_stage_rate(rate, prev_rate, dN, dN_prev, prev_step):
    """The mean wear rate over a stage of length dN, second order in it like :func:`stage_rate`,
    with each flank point's self-relief integrated exactly (``stage_update = "relax"``,
    docs/model.md section 6).

    Wear at a point takes load off it, so its rate falls with its own depth e: near the start
    of the sun's active profile, where the life ends, 1-2 um is a third to half of the entering
    pair's mesh deflection (about 3.5 um at the paper's 100 N m).  That is a stiff, stable mode,
    and an explicit extrapolation overshoots it once the stage is long against it: at 2 um AB2
    stages the worst point's increments alternate 1.9, 1.4, 1.8, 1.4, 1.5 um and halving the
    stage moves life by 2.2 % (docs/model.md section 10).  Where a point's rate fell over the
    last stage, its rate is taken as linear in its own depth, r(e) = r_n + s (e - e_n), with the
    secant s = (r_n - r_(n-1)) / (e_n - e_(n-1)) [1 / unit lam] of the last stage (``prev_step``
    = e_n - e_(n-1) [m], same shape as ``rate``).  de/dlam = r(e) then has the exact solution
    e_n + r_n (exp(s dN) - 1) / s, so the mean rate over the stage is r_n phi(s dN), phi(z) =
    (e^z - 1) / z in (0, 1]: exact for a linear relaxation at any stage length, never negative,
    and r_n (1 + s dN / 2 + O(dN^2)), which is the AB2 rate to second order (the exponential
    Rosenbrock-Euler method, its Jacobian replaced by the secant; Hochbruck & Ostermann,
    Exponential integrators, Acta Numerica 19 (2010) 209; docs/model.md section 6).  Unlike the
    AB2 extrapolation its reach needs no cap: s is a change per metre of the point's own wear,
    not per unit of time, so a short last stage does not steepen it, and phi is bounded.  Where
    the rate rose, or the point did not wear, the AB2 rate is taken."""
    linear = stage_rate(rate, prev_rate, dN, dN_prev)
    if prev_rate is None:
        return linear
    col = (slice(None),) + (None,) * (rate.ndim - 1)  # a per-sample [B] against [B, ...]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        z = np.where((prev_step > 0) & (rate < prev_rate), (rate - prev_rate) / prev_step * dN[col], 0.0)
    # NaN (a finished sample, dN = 0, with an infinite secant) takes AB2; below -1e3 phi is 1 / |z|
    # < 1e-3 and the clip only keeps expm1(z) / z finite: a floor on a rate that falls away
    z = np.clip(np.nan_to_num(z, nan=0.0), -1e3, 0.0)
    relax = z < 0
    return np.where(relax, rate * np.expm1(z) / np.where(relax, z, 1.0), linear)


def _stage_row(res, tables, geo, n_planets, force_N) -> dict:
    """Stage summary of every sample: stiffness, DTE, velocity, load sharing, ratio, harmonics;
    with a table per planet (``MeshTables.planets``) the stiffness statistics over all planets'
    meshes (mean of the means, least minimum, largest maximum)."""
    k, e = tables.period_curves(128)
    per = tables.per_sample
    row = {}
    for mt, name in enumerate(("sp", "rp")):
        K = k[:, mt].sum(-1)
        row[f"mesh_stiffness_{name}_mean_N_per_m"] = per(K.mean(-1))
        row[f"mesh_stiffness_{name}_min_N_per_m"] = per(K.min(-1), np.min)
        row[f"mesh_stiffness_{name}_max_N_per_m"] = per(K.max(-1), np.max)
        _, _, tangent, effective = solve_deflection(k[:, mt], e[:, mt], np.repeat(force_N, tables.planets)[:, None])
        row[f"loaded_stiffness_{name}_mean_N_per_m"] = per(effective.mean(-1))
        row[f"loaded_stiffness_{name}_min_N_per_m"] = per(effective.min(-1), np.min)
        row[f"contact_loss_{name}_fraction"] = per(np.mean(tangent < K * (1 - 1e-12), axis=-1))
    for ch, label in (("force_sp_0_N", "mesh_force_sp_N"), ("force_rp_0_N", "mesh_force_rp_N"),
                      ("dte_sp_0_m", "dte_sp_m"), ("dte_rp_0_m", "dte_rp_m"),
                      ("sun_velocity_x_m_per_s", "sun_velocity_x_m_per_s"),
                      ("load_sharing_dynamic_0", "load_sharing_dynamic"),
                      ("load_sharing_static_0", "load_sharing_static"), ("gear_ratio", "gear_ratio")):
        for stat in ("mean", "std", "max", "min"):
            row[f"{label}_{stat}"] = res.column(ch, stat)
    # every planet's mesh forces and the mesh load factor K_gamma = N max_n F_n / sum_n F_n of the
    # mean forces over the recorded periods (ISO 6336-1 Sec. 6.4; docs/model.md section 13)
    for name in ("sp", "rp"):
        means = np.stack([res.column(f"force_{name}_{n}_N", "mean") for n in range(n_planets)], axis=1)
        for n in range(n_planets):
            row[f"mesh_force_{name}_p{n}_N_mean"] = means[:, n]
            row[f"mesh_force_{name}_p{n}_N_max"] = res.column(f"force_{name}_{n}_N", "max")
        row[f"load_sharing_factor_{name}"] = n_planets * means.max(1) / means.sum(1)
    for h in range(5):
        row[f"dte_sp_h{h + 1}_m"] = res.dte_harmonics_m[:, 0, h]
        row[f"dte_rp_h{h + 1}_m"] = res.dte_harmonics_m[:, 1, h]
    for k_, v in res.power_W.items():
        row[f"power_{k_}_W"] = v
    if "film" in res.extras:
        row.update(_film_row(res.extras["film"], tables.planets))
    return row


def _lambda_profile(film: np.ndarray, B: int, nj: int, P: int) -> np.ndarray:
    """[B, P, 4, n_prof] the least specific film thickness at every flank point of bin 0 of each
    sample, row by row (with planets of their own, row n: planet n's flanks; the sun's and the
    ring's in row 0, which every planet adds to), NaN where no contact centre came (the film
    statistics [B nj P, 4, n_prof, FilmStat] of ``DynamicsProblem.run``)."""
    from ..layouts import FilmStat

    f = film.reshape((B, nj, P) + film.shape[1:])[:, 0]  # [B, P, 4, n, FilmStat]
    return np.where(f[..., FilmStat.LOAD_DT] > 0, f[..., FilmStat.LAMBDA_MIN], np.nan)


def _film_row(film: np.ndarray, P: int) -> dict:
    """The oil film of every sample's stage from the kernel's film statistics [B P, 4, n_prof,
    FilmStat] (``DynamicsProblem.run``): the least specific film thickness on each flank and on
    any (``lambda_min``), and the share of each flank's load the asperities carried,
    int phi F dt / int F dt over the recorded periods (docs/model.md section 14); NaN for a
    sample whose wear was not integrated."""
    from ..layouts import FilmStat

    f = RowAxis(P).split(film)  # [B, P, 4, n, FilmStat]
    load = f[..., FilmStat.LOAD_DT].sum(axis=(1, 3))  # [B, 4]
    seen = load > 0
    lam = np.where(seen, f[..., FilmStat.LAMBDA_MIN].min(axis=(1, 3)), np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(seen, f[..., FilmStat.ASPERITY_LOAD_DT].sum(axis=(1, 3)) / load, np.nan)
    row = {"lambda_min": np.where(seen.any(1), np.where(seen, lam, np.inf).min(1), np.nan)}
    for i, name in enumerate(FLANK_NAMES):
        row[f"lambda_min_{name}"] = lam[:, i]
        row[f"asperity_load_share_{name}"] = share[:, i]
    if P > 1:  # each planet's own flanks (docs/model.md section 13)
        own_load = f[..., FilmStat.LOAD_DT].sum(3)  # [B, P, 4]
        own_seen = own_load > 0
        with np.errstate(invalid="ignore", divide="ignore"):
            own_share = f[..., FilmStat.ASPERITY_LOAD_DT].sum(3) / own_load
        own_lam = f[..., FilmStat.LAMBDA_MIN].min(3)
        for n in range(P):
            for i in PLANET_FLANKS:
                row[f"lambda_min_{FLANK_NAMES[i]}_p{n}"] = np.where(own_seen[:, n, i], own_lam[:, n, i], np.nan)
                row[f"asperity_load_share_{FLANK_NAMES[i]}_p{n}"] = np.where(own_seen[:, n, i], own_share[:, n, i],
                                                                             np.nan)
    return row


class _OperatingGroup:
    """The samples at the duty bins of one speed: one batched dynamic run per stage, its rows
    sample-major (row = sample x bins + bin).  Without a duty cycle, the samples themselves."""

    def __init__(self, stage: Stage, inputs: SampleInputs, duty, bins: list[int]):
        from dataclasses import replace

        self.bins, self.nj = bins, len(bins)
        self.axis = RowAxis(self.nj)  # rows sample x bin of the group
        B = len(inputs)
        if duty is None:
            self.inputs, self.weights = inputs, None
        else:
            self.inputs = replace(inputs.repeat(self.nj),
                                  input_torque_Nm=np.tile(np.array([duty.torque_Nm[j] for j in bins]), B),
                                  input_speed_rpm=np.full(B * self.nj, duty.speed_rpm[bins[0]]))
            self.weights = np.array([duty.cycle_fraction[j] for j in bins])
        self.force = stage.planet_load_N_per_Nm * self.inputs.input_torque_Nm
        self.prob = self.q_ref = self.res = self.tables = None

    def rows(self, per_sample: np.ndarray) -> np.ndarray:
        """A per-sample array repeated for every bin of the group."""
        return self.axis.of_samples(per_sample)


def run_coupled(stage: Stage, inputs: SampleInputs | None = None, settings: WearSettings = WearSettings(),
                batch: int = 1, precision: str = "f64", arch: str = "cpu", progress=None, timings: dict | None = None,
                duty=None) -> WearHistory:
    """Run the coupled loop for a batch sharing one involute stage.

    ``inputs``: :class:`~taichi_wear.stage.SampleInputs`, every per-sample input (friction,
    wear coefficient, torque, ``sun_only``: the sun alone wears, ``relief_scale``); default
    the gear set's values for ``batch`` samples.
    The gear set's profile modifications (tip and root relief, ``Stage.relief_m``) are
    an initial profile deviation that wear adds to, in the load sharing, the TVMS and the
    contact (docs/model.md section 6), each sample's scaled by its ``relief_scale``
    (manufacturing scatter); the wear limits apply to wear alone;
    ``duty``: a :class:`taichi_wear.coupled.duty.DutyCycle` (its bins' torque and speed
    replace the inputs'): each stage runs every bin at the current profiles and advances
    wear by the cycle-weighted sum of their rates;
    ``progress(i, cycles[B], active[B])`` is called after every wear stage i; ``timings``
    collects wall time per part (stiffness, dynamics, wear).  A sample whose state turns
    non-finite or runs away is marked diverged and frozen; the others go on.
    """
    import time

    from ..dynamics.simulate import DynamicsProblem, mesh_tables

    if not isinstance(stage, Stage):
        raise TypeError("run_coupled takes a Stage: Stage.build(gearset)")
    if not stage.involute:
        raise ValueError("kind = 'lumped': wear needs tooth geometry")
    gs, geo = stage.gearset, stage.geometry
    if inputs is None:
        inputs = SampleInputs.from_gearset(gs, batch)
    B = len(inputs)
    st = settings
    timings = {} if timings is None else timings
    for key in ("stiffness_s", "dynamics_s", "wear_s"):
        timings.setdefault(key, 0.0)
    n_rate = stage.engagements_per_rev
    only = inputs.sun_only > 0.5
    n_rate = np.where(only[:, None], n_rate * np.array([1.0, 0.0, 0.0, 0.0]), n_rate)  # [B, 4]
    limits = np.array([np.inf if x is None else x for x in st.flank_wear_limits_m])
    if st.wear_limit_m is not None:
        limits = np.minimum(limits, st.wear_limit_m)
    groups = [_OperatingGroup(stage, inputs, duty, bins) for _, bins in
              (duty.speed_groups() if duty is not None else [(None, [0])])]
    n_bins = 1 if duty is None else duty.n_bins
    relief = None
    if stage.has_relief:
        relief = inputs.relief_scale[:, None, None] * stage.relief_m(st.n_profile)[None]
    hist = WearHistory(geometry=geo, flank_roll_m=stage.flank_roll_m(st.n_profile),
                       n_bins=n_bins, duty=duty, relief_m=relief, density_kg_per_m3=gs.material.density_kg_per_m3)
    # flank rows per sample: with manufacturing errors every planet has its own two flanks (row n:
    # planet n's, with copies of the sun's and the ring's, which all planets wear), otherwise one
    P = gs.n_planets if stage.planets_wear_apart(inputs) else 1
    wear = np.zeros((B, P, N_FLANKS, st.n_profile))
    # the loop runs in k-normalised time lam = k N [m^2/N x rev] (docs/model.md section 12): the
    # wear rate per unit lam does not depend on k, so neither does the history in lam; k enters
    # only where lam becomes cycles, N = lam / k, and where a cut is given in cycles
    k = inputs.wear_coefficient_m2_per_N
    lam = np.zeros(B)
    cycles = np.zeros(B)
    active = np.ones(B, dtype=bool)
    life = np.full(B, np.nan)
    mode = np.full(B, "", dtype=object)
    diverged = np.zeros(B, dtype=bool)
    dte0 = None
    # the last stage's wear rate, length and wear increment [m] (stage_update "ab2" and "relax")
    prev_rate, dL_prev, prev_step = None, None, None
    # the wear integrals of planet 0 alone where they stand for all (DynamicsProblem.run, one_planet)
    one_planet = st.one_planet_integrals and P == 1 and stage_model_symmetric(stage)
    law = wear_law(st.wear_model)  # its integrals, per-pass rule and k-linearity (wear/laws.py)
    increment = st.lubricated_max_increment_m if stage.lubricated else st.max_increment_m  # [m] per stage
    passes = (1 if one_planet else gs.n_planets) * st.record_periods  # each flank point meets N planets per period
    own_passes = st.record_periods             # a planet's own flank point meets its sun and ring once
    # where each sample stops without an end of life [lam]: at the cycle limit, or with a k-free
    # horizon Lambda_max at Lambda_max where that is later (section 12); the stages land on no
    # cycle count but the milestones, so without milestones the history in lam does not depend on k
    end, cuts = k_free_end(k, st.cycle_limit, st.k_free_horizon_m2_per_N), [k * ms for ms in sorted(st.milestones)]
    for i_stage in range(st.max_stages + 1):  # the wear stage (the planetary stage is ``stage``)
        # only the samples whose wear changed since the last stage (all at stage 0): finished
        # samples are no longer integrated, their rows are not kept (``WearHistory.own_stages``)
        ran = np.ones(B, dtype=bool) if i_stage == 0 else moved
        bad = np.zeros(B, dtype=bool)
        deviation = wear if relief is None else relief[:, None] + wear  # what contact sees: relief, then wear
        for g in groups:
            t0 = time.perf_counter()
            d_rows, ran_rows = g.rows(deviation), g.rows(ran)  # [B nj, P, 4, n]
            flat = RowAxis.join  # rows b P + n (MeshTables.planets)
            if g.tables is None or ran_rows.all():
                g.tables = mesh_tables(stage, flat(d_rows), contact_load_N=g.force, planets=P)
            elif ran_rows.any():  # the tables of the samples that moved; the others' wear, hence tables, did not
                g.tables = g.tables.with_rows(ran_rows, mesh_tables(stage, flat(d_rows[ran_rows]),
                                                                   contact_load_N=g.force[ran_rows], planets=P))
            t1 = time.perf_counter()
            if g.prob is None:
                g.prob = DynamicsProblem(stage, g.tables, g.inputs, precision=precision, arch=arch)
                settle = st.first_settle_periods
            else:
                g.prob.set_tables(g.tables)
                settle = st.settle_periods
            todo = None if ran_rows.all() else ran_rows
            settle_steps = settling_steps(st)
            if settle > 0 and settle_steps != st.steps_per_period:
                # the settling periods at their own, coarser step (docs/model.md section 10): the same
                # kernel variant, nothing recorded and no wear integrated
                g.prob.run(settle, 0, settle_steps, deviation_m=flat(d_rows), samples=todo, wear_model=st.wear_model,
                           integrals=np.zeros(len(ran_rows), dtype=bool), one_planet=one_planet)
                settle = 0
            # a sample that has just ended needs the statistics of its last state, not its wear rate
            # (lubricated, also its film: the wear integrals carry it)
            g.res = g.prob.run(settle + st.record_periods, st.record_periods, st.steps_per_period,
                               deviation_m=flat(d_rows),
                               samples=todo, wear_model=st.wear_model,
                               integrals=g.rows(active | ran if stage.lubricated else active), one_planet=one_planet)
            timings["stiffness_s"] += t1 - t0
            timings["dynamics_s"] += time.perf_counter() - t1
            if i_stage == 0:
                g.q_ref = g.prob.static_state()  # carries the large static rotation of the load shaft
            excursion = np.abs(np.nan_to_num(g.prob.q - g.q_ref, nan=np.inf)).max(1)
            bad_rows = ran_rows & (~np.isfinite(g.prob.q).all(1) | ~np.isfinite(g.res.std).all(1)
                                   | (excursion > st.runaway_displacement_m))
            bad |= g.axis.split(bad_rows).any(1)
        t2 = time.perf_counter()
        new_bad = bad & ~diverged
        diverged |= bad
        active &= ~diverged
        rate = None
        for g in groups:
            if new_bad.any():  # restart the diverged samples from rest so their numbers stay finite
                reset = g.rows(new_bad)
                g.prob.q[reset] = g.prob.static_state()[reset]
                g.prob.v[reset] = 0.0
            # m per unit lam (k x this is m per cycle) at the group's operating points (Eqs. 17, 19)
            r = _wear_rate(g.res.extras["wear_integrals"], P, passes, own_passes, law, g.rows(k)) \
                * g.rows(n_rate)[:, None, :, None]
            if g.weights is None:
                rate = r
            else:  # Sec. 6 with a duty cycle: the cycle-weighted sum of the bins' rates
                r = g.axis.split(r)
                for jj, c in enumerate(g.weights):
                    rate = c * r[:, jj] if rate is None else rate + c * r[:, jj]
        rate = np.where(diverged[:, None, None, None], 0.0, rate)
        ref = groups[0]  # holds bin 0, the reference operating point of the DTE criterion
        dte = ref.res.column("dte_sp_0_m", "std")[::ref.nj]
        if dte0 is None:
            dte0 = dte.copy()
        if st.dte_std_growth is not None:
            grown = active & (dte > st.dte_std_growth * dte0)
            life[grown] = cycles[grown]
            mode[grown] = "dte_growth"
            active &= ~grown
        hist.cycles.append(cycles.copy())
        hist.k_cycles.append(lam.copy())
        hist.profiles_m.append(_worst_planet(wear))
        if P > 1:
            hist.planet_profiles_m.append(wear[:, :, list(PLANET_FLANKS)].copy())
        hist.rows.append(_group_rows(groups, geo, gs.n_planets, B, n_bins))
        if stage.lubricated:  # the film along the path at the reference operating point (bin 0)
            hist.lambda_profiles.append(_lambda_profile(ref.res.extras["film"], B, ref.nj, P))
        if not active.any() or i_stage == st.max_stages:
            timings["wear_s"] += time.perf_counter() - t2
            break
        rmax = rate.reshape(B, -1).max(-1)
        with np.errstate(divide="ignore"):
            dL = np.where(rmax > 0, increment / rmax, np.inf)  # the stage length in lam
        dL = np.minimum(dL, end - lam)
        for cut in cuts:  # land exactly on the next milestone
            dL = np.where(lam < cut * (1 - 1e-12), np.minimum(dL, cut - lam), dL)
        extrapolate = st.stage_update != "euler" and prev_rate is not None  # relax, ab2: from the last stage

        def mean_rate(length):  # the stage's mean rate over ``length`` [lam]
            if not extrapolate:
                return rate
            if st.stage_update == "relax":
                return relaxed_stage_rate(rate, prev_rate, length, dL_prev, prev_step)
            return stage_rate(rate, prev_rate, length, dL_prev)

        r_stage = mean_rate(dL)
        for _ in range(2 if extrapolate else 1):  # the stage rate depends on the stage length: one fixed-point pass
            with np.errstate(divide="ignore", invalid="ignore"):
                to_lim = np.where(r_stage > 0, (limits[None, None, :, None] - wear) / r_stage, np.inf)  # [B, P, 4, n]
            to_flank = to_lim.min(-1).reshape(B, -1)  # [B, P x 4], planet-major
            to_limit = to_flank.min(-1)
            if extrapolate:
                r_stage = mean_rate(np.minimum(dL, to_limit))
        hit = active & (to_limit <= dL)
        first = np.argmin(to_flank, axis=-1)
        for b in np.nonzero(hit)[0]:
            planet, flank = divmod(int(first[b]), N_FLANKS)
            mode[b] = f"wear_{FLANK_NAMES[flank]}" + (f"_p{planet}" if P > 1 and flank in PLANET_FLANKS else "")
        dL = np.minimum(dL, to_limit)
        dL = np.where(active, np.maximum(dL, 0.0), 0.0)
        moved = active.copy()  # these need the dynamics of their new wear state
        step = r_stage * dL[:, None, None, None]
        prev_rate, dL_prev, prev_step = rate, dL, step
        capped = np.minimum(wear + step, np.maximum(limits[None, None, :, None], wear))
        wear = np.where(hit[:, None, None, None], capped, wear + step)
        lam = lam + dL
        cycles = lam / k
        life[hit] = cycles[hit]
        active &= ~hit & (lam < end * (1 - 1e-12))
        timings["wear_s"] += time.perf_counter() - t2
        if progress is not None:
            progress(i_stage, cycles, active)
    hist.life_cycles = life
    hist.end_cycles = cycles
    hist.failure_mode = mode
    hist.diverged = diverged
    return hist


def k_free_end(k: np.ndarray, cycle_limit: float, horizon_m2_per_N: float | None) -> np.ndarray:
    """[n] the k-free time [m^2/N x rev] at which a sample without an end of life stops: k x the
    cycle limit, or the k-free horizon where that is later (docs/model.md section 12)."""
    end = np.asarray(k, dtype=float) * cycle_limit
    return end if horizon_m2_per_N is None else np.maximum(end, horizon_m2_per_N)


def stage_model_symmetric(stage: Stage) -> bool:
    """Whether the stage's dynamic model is cyclically symmetric
    (:attr:`taichi_wear.dynamics.model.PlanetaryModel.cyclically_symmetric`; the model is the
    stage's own, built once)."""
    from ..dynamics.model import build_model

    return build_model(stage).cyclically_symmetric


def _wear_rate(integrals: np.ndarray, P: int, passes: float, own_passes: float, law, k: np.ndarray) -> np.ndarray:
    """Wear depth per engagement / k [Pa m] of every flank point, [B, P, 4, n_prof], from the
    kernel's integrals [B P, 4, n_prof, WearIntegral] (``DynamicsProblem.run``) by the wear law
    ``law`` (:class:`taichi_wear.wear.laws.WearLaw`) at each row's wear coefficient ``k`` [B]
    (read only by a law not linear in k): P = 1, every flank over the ``passes`` of all planets;
    P = N, the sun's and the ring's likewise (row b N), each planet's own flanks over its
    ``own_passes`` (row b N + n), the sun's and the ring's copied to every planet's row."""
    W = RowAxis(P).split(integrals)

    def per_pass(part, n_passes):  # k shaped to the law's output [B, ...]
        return law.per_pass(part, n_passes, None if law.linear_in_k else k.reshape((-1,) + (1,) * (part.ndim - 2)))

    if P == 1:
        return per_pass(W, passes)
    out = np.empty(W.shape[:-1])
    own = list(PLANET_FLANKS)
    out[:, :, own] = per_pass(W[:, :, own], own_passes)
    for f in (SUN_FLANK, RING_FLANK):  # row b N holds what every planet did to them
        out[:, :, f] = per_pass(W[:, :1, f], passes)
    return out


def _worst_planet(wear: np.ndarray) -> np.ndarray:
    """[B, 4, n_prof] of [B, P, 4, n_prof]: the sun's and the ring's flanks, and each planet flank
    of the planet whose flank is most worn."""
    out = wear[:, 0].copy()
    if wear.shape[1] > 1:
        for f in PLANET_FLANKS:
            worst = wear[:, :, f].max(-1).argmax(1)  # [B]
            out[:, f] = wear[np.arange(len(wear)), worst, f]
    return out


def _group_rows(groups, geo, n_planets, B: int, n_bins: int) -> dict:
    """The stage statistics of every sample (and duty bin, sample-major) from the groups."""
    if len(groups) == 1 and groups[0].weights is None:
        g = groups[0]
        return _stage_row(g.res, g.tables, geo, n_planets, g.force)
    out = {}
    for g in groups:
        for key, v in _stage_row(g.res, g.tables, geo, n_planets, g.force).items():
            out.setdefault(key, np.full((B, n_bins), np.nan))[:, g.bins] = g.axis.split(np.asarray(v))
    return {k: v.reshape(-1) for k, v in out.items()}
