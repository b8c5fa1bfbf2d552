"""What a campaign runs, decided before anything is written: its resolved spec and hash, the
settings of its coupled runs, its stage and the physics check, the coupled histories its
samples read and the shards that integrate them.

Layer: below the shards (:mod:`.shard`), the result set (:mod:`.resultset`) and the execution
(:mod:`.run`); no I/O.
"""

from __future__ import annotations

import hashlib
import json
import warnings

import numpy as np
import pandas as pd

from ..errors import NO_VALUE, InputWarning, SpecError
from .design import build_design, check_drawn_values
from .spec import CampaignSpec, gearset_error, gearset_location, gearset_of


def resolved(spec: CampaignSpec) -> dict:
    """The spec with every default filled in, as plain JSON data."""
    return spec.model_dump(mode="json")


def spec_hash(res: dict) -> str:
    return hashlib.sha256(json.dumps(res, sort_keys=True).encode()).hexdigest()[:16]


def history_heads(spec: CampaignSpec, design: pd.DataFrame | None = None) -> np.ndarray:
    """[samples] the design row whose coupled history each sample reads (:mod:`.sharing`: where
    the wear law is linear in k, k is an exact scale, so rows that differ in k alone share one)."""
    from .sharing import history_of

    design = build_design(spec) if design is None else design
    from ..wear.laws import linear_in_k

    return history_of(design, list(spec.inputs), spec.life.cycle_limit, k_free_horizon(spec),
                      linear_in_k(spec.simulation.wear_model))


def shard_members(spec: CampaignSpec, history: np.ndarray | None = None) -> list[np.ndarray]:
    """The sample ids of every shard: from ``execution.first_shard_histories`` coupled histories,
    doubling up to ``execution.histories_per_shard``, and the samples that read them
    (:func:`taichi_wear.campaign.sharing.shard_members`)."""
    from .sharing import shard_members as members

    ex = spec.execution
    return members(history_heads(spec) if history is None else history, ex.histories_per_shard,
                   ex.first_shard_histories)


def run_settings(spec: CampaignSpec):
    """The coupled run's settings: the spec's ``[simulation]`` and ``[life]`` sections (which are
    :mod:`taichi_wear.coupled.settings`' classes), to the campaign's k-free horizon."""
    from ..coupled.settings import WearSettings

    # the stages follow the wear alone: milestones are read from the stage rows (campaign.sharing)
    return WearSettings.of(spec.simulation, spec.life, milestones=(), k_free_horizon_m2_per_N=k_free_horizon(spec))


def k_free_horizon(spec: CampaignSpec) -> float | None:
    """The k-free horizon Lambda_max [m^2/N x rev] up to which every sample runs (docs/model.md
    section 12): ``[life] k_free_horizon_m2_per_N`` where given, else cycle_limit x the
    largest wear coefficient the spec draws (:func:`taichi_wear.campaign.kscale.k_free_horizon`:
    a sample still alive there adds < 1e-6 to the life distribution within the cycle limit).
    None where k is not sampled, or sampled in a grid with the other inputs: the run stops at
    the cycle limit as before."""
    from . import kscale

    if spec.life.k_free_horizon_m2_per_N is not None:
        return spec.life.k_free_horizon_m2_per_N
    dist = spec.inputs.get(kscale.K_INPUT)
    if dist is None or dist.distribution in ("fixed", "grid"):
        return None
    if dist.distribution == "listed":  # a design made elsewhere: up to its largest k
        return spec.life.cycle_limit * max(dist.values)
    return kscale.k_free_horizon(kscale.k_distribution(dist), spec.life.cycle_limit)


def stage_of(spec: CampaignSpec):
    """The campaign's :class:`~taichi_wear.stage.Stage` (its gear set's physics check; a
    SpecError names the spec key)."""
    from ..stage import Stage

    gs = gearset_of(spec)
    try:
        return Stage.build(gs)
    except SpecError as exc:
        raise gearset_error(spec, exc) from None


def check_campaign(spec: CampaignSpec):
    """The physics check of a campaign, run once when it opens, before anything is written:
    the stage builds, a sampled pin error names a planet the set has (and a warning says which
    of the gear set's pin errors it replaces), a sampled relief scale
    has a relief to scale, RK4 is stable at the
    slowest operating point, and every value the distributions draw lies in its input's
    physical range.  Returns the stage."""
    from ..coupled.settings import few_stages_note, settling_steps
    from ..dynamics.simulate import check_stable_steps

    from ..stage import PIN_INPUT

    stage = stage_of(spec)
    N = stage.n_planets
    for key in spec.inputs:
        m = PIN_INPUT.match(key)
        if not m:
            continue
        if int(m["n"]) >= N:
            raise SpecError(f"inputs.{key}", NO_VALUE, f"no planet {m['n']}: the gear set {stage.gearset.name!r} has {N} "
                            f"planets (pin inputs pin_{m['dir']}_p0_m ... pin_{m['dir']}_p{N - 1}_m)")
        field = f"pin_{m['dir']}_m"
        given = getattr(stage.gearset.errors, field)
        if given:  # the per-sample input replaces the gear set's value for its planet: say so
            n = int(m["n"])
            warnings.warn(f"inputs.{key} replaces {gearset_location(spec, f'errors.{field}')}[{n}] = {given[n]:g} m "
                          f"(planet {n}) in every sample", InputWarning, stacklevel=2)
    if "relief_scale" in spec.inputs and not stage.has_relief:
        raise SpecError("inputs.relief_scale", NO_VALUE,
                        "the gear set has no profile modifications to scale ([modifications] in the gear set)")
    for key in FILM_INPUTS:
        if key in spec.inputs and not stage.lubricated:
            raise SpecError(f"inputs.{key}", NO_VALUE, "the gear set runs dry: give it a [lubricant] (gear-set file or "
                            "[gearset.overrides], docs/model.md section 14)" if stage.involute else
                            "a lumped gear set has no tooth contact to lubricate")
    slowest = min(b.speed_rpm for b in spec.duty.bin) if spec.duty is not None else None
    sim = spec.simulation
    check_stable_steps(stage, sim.steps_per_period, "simulation.steps_per_period", speed_rpm=slowest)
    check_stable_steps(stage, settling_steps(sim), "simulation.settle_steps_per_period", speed_rpm=slowest)
    check_drawn_values(spec)
    _check_run_settings(spec)
    life, sim = spec.life, spec.simulation
    limits = {f"life.{k}": getattr(life, k) for k in ("wear_limit_m", "wear_limit_sun_m", "wear_limit_planet_m",
                                                    "wear_limit_ring_m")}
    note = few_stages_note(limits, sim.lubricated_max_increment_m if stage.lubricated else sim.max_increment_m,
                           stage.lubricated)
    if note:  # a short life in stages is not converged at the defaults: say so, and run
        warnings.warn(note, InputWarning, stacklevel=2)
    return stage


# the per-sample inputs of the oil film (stage.SampleInputs), which need a lubricated gear set
FILM_INPUTS = ("oil_temperature_C", "viscosity_factor", "roughness_scale")


def _check_run_settings(spec: CampaignSpec) -> None:
    """The settings the shards will run with lie in their ranges, the derived k-free horizon
    (cycle limit x the largest wear coefficient drawn) included."""
    from pydantic import ValidationError

    from ..config import translate

    try:
        run_settings(spec)
    except ValidationError as exc:
        e = translate(exc, root="life")
        if e.key == "k_free_horizon_m2_per_N" and spec.life.k_free_horizon_m2_per_N is None:
            raise SpecError("life.cycle_limit", spec.life.cycle_limit, "times the largest wear coefficient the "
                            f"spec draws gives a k-free horizon of {e.value!r} m^2/N x rev: {e.reason}") from None
        raise SpecError(f"life.{e.key}", e.value, e.reason) from None


def fitted_inputs(spec: CampaignSpec) -> dict:
    """The distributions that ``distribution = "fit"`` inputs were fitted to, as parameters."""
    return {k: d.fitted().model_dump() for k, d in spec.inputs.items() if d.distribution == "fit"}
