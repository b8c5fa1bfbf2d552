"""The settings of a coupled run, declared once.

Every setting of the coupled loop is declared here, with its type, its physical range
(:mod:`taichi_wear.limits`), its one default and what it means:

- :class:`Resolution`: how finely the loop resolves the physics (flank grid, time step, settling
  and recorded periods, stage length, wear law).  The defaults are those of the convergence
  study (docs/model.md section 10): every single refinement moves life by < 0.1 %, and life is
  within 0.2 % of a reference with 4x the points, 4x the steps and a quarter of the stage, at
  friction 0.05 ... 0.30.
- :class:`LifeCriteria`: when a sample's life ends, and where a run without an end of life stops.
- :class:`WearSettings`: both, plus what only the loop's callers set (milestones the stages land
  on, the stage budget, the divergence guard, the one-planet economy).

A campaign spec's ``[simulation]`` and ``[life]`` sections *are* these classes (strict: no type
coercion, :class:`taichi_wear.campaign.spec.Simulation` and ``Life``), and the command-line
options of ``simulate``, ``converge`` and ``reproduce`` are made from them
(:func:`option_help`), so a default, a range or a meaning is written in one place.

These are pydantic dataclasses: ``dataclasses.replace(settings, n_profile=1601)`` validates the
new value like the constructor does.
"""

from __future__ import annotations

import dataclasses
from typing import Literal, Optional

from pydantic import ConfigDict, Field
from pydantic.dataclasses import dataclass

from .. import limits as L
from ..choices import STAGE_UPDATES, WEAR_MODELS

# a program's own settings: unknown keys refused, no infinities; numpy scalars are accepted
# (strict typing is the spec sections' business, taichi_wear.campaign.spec)
_CONFIG = ConfigDict(extra="forbid", allow_inf_nan=False)

# RK4 steps per mesh period of the coupled loop (the dynamics alone: simulate.DEFAULT_STEPS_PER_PERIOD):
# with every contact event on a step boundary (dynamics/schedule.py) 1024 steps move life by < 0.04 %
# against 512 at every friction of the study (docs/model.md section 10)
COUPLED_STEPS_PER_PERIOD = 512
# ... and in the settling periods, whose state only starts the recorded ones: 256 move life by <= 0.007 %
# against 512 (128 by up to 0.094 %), at half the cost of a settling period (docs/model.md section 10)
SETTLE_STEPS_PER_PERIOD = 256
# the stage length of the dry law with the relaxed stage update: to the default campaign's 8 um wear limit,
# 1.5 um stages move life by <= 0.087 % against 0.75 um and lie within 0.089 % of the reference, in 8 stages
# against the 11 of 1 um AB2 stages (docs/model.md section 10); 2 um moved life by 0.33 % (AB2: 2.2 %,
# oscillating).  Converged at that limit only: a shorter limit is reached in fewer stages (3 um: 2.8 % at
# 1.5 um, 0.47 % with 1 um AB2), so a spec with another limit runs `taichi-wear converge --wear-limit L`
# for its own stage (few_stages_note says so)
MAX_INCREMENT_M = 1.5e-6
# ... and of a lubricated gear set, with the same update: in oil the wear rate follows the film, which the wear
# changes; 0.5 um stages move life by < 0.1 % when halved at lambda_min 0.25-2, 1 um by up to 0.25 %
# (docs/model.md section 14)
LUBRICATED_MAX_INCREMENT_M = 5e-7
# the wear limit of the convergence study (coupled/convergence.py, `taichi-wear converge --wear-limit`): the
# default campaign's
CONVERGENCE_WEAR_LIMIT_M = 8e-6

# the physical range of each numeric setting (limits.py), for the options made from the fields
RANGES = {
    "max_increment_m": L.MAX_INCREMENT_M, "lubricated_max_increment_m": L.MAX_INCREMENT_M, "n_profile": L.N_PROFILE, "first_settle_periods": L.SETTLE_PERIODS,
    "settle_periods": L.SETTLE_PERIODS, "record_periods": L.RECORD_PERIODS, "steps_per_period": L.STEPS_PER_PERIOD,
    "settle_steps_per_period": L.STEPS_PER_PERIOD,
    "cycle_limit": L.CYCLE_LIMIT, "wear_limit_m": L.WEAR_LIMIT_M, "wear_limit_sun_m": L.WEAR_LIMIT_M,
    "wear_limit_planet_m": L.WEAR_LIMIT_M, "wear_limit_ring_m": L.WEAR_LIMIT_M, "dte_std_growth": L.DTE_STD_GROWTH,
    "k_free_horizon_m2_per_N": L.K_FREE_HORIZON_M2_PER_N,
}


def _ranged(name: str, kind=float):
    rng = RANGES[name]
    return rng.float_type if kind is float else rng.int_type


@dataclass(frozen=True, config=_CONFIG)
class Resolution:
    """How finely a coupled run resolves the physics (``[simulation]`` of a campaign spec)."""

    wear_model: Literal[WEAR_MODELS] = Field(
        "improved", description="improved (paper Eq. 22), classic (peak pressure) or integral (k p |v| dt).")
    max_increment_m: _ranged("max_increment_m") = Field(
        MAX_INCREMENT_M, description="Stage length: largest wear increment of any flank point per stage [m].")
    lubricated_max_increment_m: _ranged("lubricated_max_increment_m") = Field(
        LUBRICATED_MAX_INCREMENT_M,
        description="Stage length of a lubricated gear set ([lubricant]): largest wear increment per stage [m].")
    n_profile: _ranged("n_profile", int) = Field(
        801, description="Grid points per flank (spacing 12 um, a twelfth of the Hertz half-width).")
    first_settle_periods: _ranged("first_settle_periods", int) = Field(
        6, description="Mesh periods settled from static equilibrium before the first stage "
                       "(10 or 21 move life by < 0.02 %).")
    settle_periods: _ranged("settle_periods", int) = Field(
        3, description="Mesh periods settled after each profile update (2 leave a beat of ~0.1 % in life).")
    record_periods: _ranged("record_periods", int) = Field(
        1, description="Whole mesh periods recorded per stage (every slot sweeps the path once).")
    steps_per_period: _ranged("steps_per_period", int) = Field(
        COUPLED_STEPS_PER_PERIOD, description="RK4 steps per mesh period, every contact event on a step boundary.")
    settle_steps_per_period: _ranged("settle_steps_per_period", int) = Field(
        SETTLE_STEPS_PER_PERIOD, description="RK4 steps per settling mesh period (at most steps_per_period; the "
                                             "settled state only starts the recorded periods).")
    stage_update: Literal[STAGE_UPDATES] = Field(
        "relax", description="Wear across a stage: relax (second order, each flank point's self-relief integrated "
                             "exactly), ab2 (Adams-Bashforth 2, second order) or euler.")


@dataclass(frozen=True, config=_CONFIG)
class LifeCriteria:
    """When a sample's life ends (``[life]`` of a campaign spec)."""

    cycle_limit: _ranged("cycle_limit") = Field(
        8e4, description="Cycle limit (sun revolutions): a sample alive here is right-censored.")
    wear_limit_m: Optional[_ranged("wear_limit_m")] = Field(
        None, description="End of life when any flank point wears this deep [m].")
    wear_limit_sun_m: Optional[_ranged("wear_limit_sun_m")] = Field(
        None, description="End of life when a sun flank point wears this deep [m].")
    wear_limit_planet_m: Optional[_ranged("wear_limit_planet_m")] = Field(
        None, description="End of life when a planet flank point (either side) wears this deep [m].")
    wear_limit_ring_m: Optional[_ranged("wear_limit_ring_m")] = Field(
        None, description="End of life when a ring flank point wears this deep [m].")
    dte_std_growth: Optional[_ranged("dte_std_growth")] = Field(
        None, description="End of life when the s-p DTE std exceeds this factor times its unworn value.")
    # docs/model.md section 12; None: stop at the cycle limit (a campaign: cycle_limit x the
    # largest wear coefficient it draws, campaign.plan.k_free_horizon)
    k_free_horizon_m2_per_N: Optional[_ranged("k_free_horizon_m2_per_N")] = Field(
        None, description="k-free horizon Lambda_max [m^2/N x rev]: a sample runs until its end of life or "
                          "k N = Lambda_max, past the cycle limit.")

    @property
    def flank_wear_limits_m(self) -> tuple:
        """Wear limits per flank (sun, planet sun side, planet ring side, ring) [m], None: none."""
        return (self.wear_limit_sun_m, self.wear_limit_planet_m, self.wear_limit_planet_m, self.wear_limit_ring_m)



def few_stages_note(limits_m: dict, increment_m: float, lubricated: bool) -> str | None:
    """A one-line note when the least of the wear limits ``limits_m`` ({key: limit [m] or None}) is reached
    in fewer stage increments ``increment_m`` [m] than the convergence study's limit is at the
    default stage of the set's regime (8 um in 5.3 dry stages of 1.5 um, in 16 oil stages of 0.5 um):
    the defaults are converged there, and a shorter life in stages is not (docs/model.md section 10:
    at 3 um the dry default moves life by 2.8 %); the note names that limit's key."""
    given = {k: x for k, x in limits_m.items() if x is not None}
    if not given:
        return None
    key = min(given, key=given.get)
    limit = given[key]
    studied = CONVERGENCE_WEAR_LIMIT_M / (LUBRICATED_MAX_INCREMENT_M if lubricated else MAX_INCREMENT_M)
    n = limit / increment_m
    if n >= studied * (1.0 - 1e-9):
        return None
    return (f"{key} = {limit:g} m is reached in about {n:.1f} stage increments of {increment_m:g} m, fewer than the "
            f"{studied:.1f} at which the defaults are converged (docs/model.md section 10): check the stage with "
            f"taichi-wear converge --wear-limit {limit:g}")


@dataclass(frozen=True, config=_CONFIG)
class WearSettings(Resolution, LifeCriteria):
    """Settings of a coupled run: its :class:`Resolution` and :class:`LifeCriteria`, and what
    only the loop's callers set (units in names)."""

    milestones: tuple = ()            # cycle counts every sample's stages land on exactly (reproduce's tables)
    max_stages: int = 1000            # stage budget: a run ends after it
    runaway_displacement_m: float = 1e-3  # a sample moving this far from its static state has diverged
    # a cyclically symmetric set without manufacturing errors takes the wear integrals of planet 0's
    # meshes alone, which stand for every planet's (docs/model.md section 10); False: every planet's
    one_planet_integrals: bool = True

    @classmethod
    def of(cls, resolution: Resolution, life: LifeCriteria, **loop) -> "WearSettings":
        """The settings of a run at ``resolution`` with the criteria ``life`` (a spec's sections,
        or anything holding their fields) and the loop-only settings ``loop``."""
        picked = {f.name: getattr(src, f.name) for base, src in ((Resolution, resolution), (LifeCriteria, life))
                  for f in dataclasses.fields(base)}
        return cls(**{**picked, **loop})


def settling_steps(resolution) -> int:
    """The RK4 steps per settling mesh period that a run takes: ``settle_steps_per_period``, never
    more than the recorded periods' ``steps_per_period`` (``resolution``: :class:`Resolution`, or
    a spec's ``[simulation]``)."""
    return min(resolution.settle_steps_per_period, resolution.steps_per_period)


def ends_a_life(life) -> bool:
    """Whether the criteria ``life`` (:class:`LifeCriteria`, or a spec's ``[life]``) can end a
    life before the cycle limit: a wear limit or a DTE growth is given."""
    return any(getattr(life, f) is not None for f in ("wear_limit_m", "wear_limit_sun_m", "wear_limit_planet_m",
                                                       "wear_limit_ring_m", "dte_std_growth"))


def setting_default(name: str):
    """The one default of a setting of :class:`WearSettings`."""
    return WearSettings.__pydantic_fields__[name].default


def option_help(name: str) -> str:
    """The help text of the command-line option of setting ``name``: its meaning and, for a
    number, its physical range."""
    text = WearSettings.__pydantic_fields__[name].description or name
    rng = RANGES.get(name)
    return text if rng is None else f"{text} Range {rng.describe()}."
