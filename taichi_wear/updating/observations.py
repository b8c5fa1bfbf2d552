"""Observation files of ``taichi-wear update`` (TOML, validated strictly before any work).

An observation is one measured number on the gearbox in service: the cycle count at which
it was taken, the *quantity* (a column of the campaign's stage rows, docs/outputs.md: e.g.
``wear_max_sun_m`` from a profilometer or replica, ``dte_sp_m_std`` or ``dte_sp_h1_m``
from vibration), its value in a stated unit, and the standard deviation of its
measurement error, absolute (in the same unit) or relative to the value::

    description = "gearbox 17, inspections of 2026"
    [[observation]]
    cycles = 2e4
    quantity = "wear_max_sun_m"
    value = 2.71
    unit = "um"
    std = 0.2

The error model is Gaussian and independent between observations (docs/model.md section
11); ``std`` should hold every error the user knows of (instrument, repeatability, and the
model error where it is known).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Annotated, Optional

import numpy as np
from pydantic import Field, model_validator

from .. import limits as L
from ..config import Strict, read_toml, to_toml, validate
from ..errors import SpecError

# SI unit of a stage column, from its name (docs/outputs.md: units are in the names), and
# the units an observation may be given in, with their factor to SI
UNITS = {
    "m": {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "nm": 1e-9},
    "N": {"N": 1.0, "kN": 1e3},
    "N/m": {"N/m": 1.0, "N/mm": 1e3, "N/um": 1e6, "MN/m": 1e6},
    "m/s": {"m/s": 1.0, "mm/s": 1e-3, "um/s": 1e-6},
    "W": {"W": 1.0, "kW": 1e3},
    "1": {"1": 1.0, "%": 1e-2},
}
NOT_OBSERVABLE = {"sample_id", "sample", "stage", "duty_bin", "cycles", "k_cycles_m2_per_N"}
# largest magnitude an observed quantity may have, by its SI unit; a measurement error std
# above it carries no information (the physical range of an observation, as limits.py is of inputs)
MAGNITUDE = {
    "m": L.Range(0.0, 1e-3, "wear depths and transmission errors of gear teeth are um; 1 mm destroys any tooth "
                 "this model describes"),
    "N": L.Range(0.0, 1e9, "mesh forces of the largest gearboxes are ~1e7 N"),
    "N/m": L.Range(0.0, 1e12, "mesh stiffnesses are ~1e8-1e10 N/m"),
    "m/s": L.Range(0.0, 1e3, "vibration velocities of a gear body are far below 1 km/s"),
    "W": L.Range(0.0, 1e9, "no gearbox transmits a gigawatt"),
    "1": L.Range(0.0, 1e3, "ratios and fractions of a planetary stage"),
}
MAX_OBSERVATIONS = 10_000  # one update; a denser monitoring record carries no more information: thin it


def non_negative(column: str) -> bool:
    """Whether a stage column can only be >= 0 (wear depths, stds, harmonic amplitudes,
    stiffnesses, fractions)."""
    return (column.startswith("wear_") or column.endswith("_std") or re.search(r"_h\d+_m$", column) is not None
            or "stiffness" in column or column.endswith("_fraction"))


def si_unit(column: str) -> str:
    """SI unit of a stage column, read from its name."""
    if "_N_per_m" in column:
        return "N/m"
    if "_m_per_s" in column:
        return "m/s"
    if column.endswith("_W"):
        return "W"
    if re.search(r"_N(_|$)", column):
        return "N"
    if re.search(r"_m(_|$)", column):
        return "m"
    return "1"


class Observation(Strict):
    cycles: L.CYCLE_LIMIT.float_type
    quantity: str
    value: float
    unit: str
    std: Optional[Annotated[float, Field(gt=0)]] = None
    relative_std: Optional[L.RELATIVE_STD.float_type] = None
    duty_bin: Annotated[int, Field(ge=0)] = 0  # with a [duty] campaign: the bin (operating point) measured at
    note: str = ""

    @model_validator(mode="after")
    def _one_error(self):
        if (self.std is None) == (self.relative_std is None):
            raise ValueError("give exactly one of std (in the value's unit) and relative_std")
        if self.relative_std is not None and self.value == 0:
            raise ValueError("a relative_std needs a non-zero value; give std instead")
        return self


class ObservationFile(Strict):
    description: str = ""
    alive_at_cycles: Optional[L.CYCLE_LIMIT.float_type] = None  # known in service here (default: last observation)
    observation: Annotated[list[Observation], Field(min_length=1, max_length=MAX_OBSERVATIONS)]


@dataclass(frozen=True)
class Observations:
    """A validated observation file in SI units, in file order."""

    cycles: np.ndarray        # [J] sun revolutions
    quantity: tuple           # [J] stage column names
    value_si: np.ndarray      # [J] in the column's SI unit
    std_si: np.ndarray        # [J] measurement error standard deviation, SI
    alive_at_cycles: float    # the gearbox is known to run here: the remaining life counts from it
    description: str = ""
    duty_bin: tuple = ()      # [J] duty bin of each observation (empty: all 0)

    def __post_init__(self):
        if not self.duty_bin:
            object.__setattr__(self, "duty_bin", (0,) * len(self.cycles))

    def as_records(self) -> list[dict]:
        return [{"cycles": float(c), "quantity": q, "value": float(v), "std": float(s), "unit": si_unit(q),
                 "duty_bin": int(b)}
                for c, q, v, s, b in zip(self.cycles, self.quantity, self.value_si, self.std_si, self.duty_bin)]


def parse_observations(data: dict, quantities, cycle_limit: float, n_bins: int = 1) -> Observations:
    """Validate a mapping against the quantities a result set carries, its horizon and its
    number of duty bins."""
    f = validate(ObservationFile, data, root="observations")
    quantities = sorted(set(quantities) - NOT_OBSERVABLE)
    cyc, qs, vals, stds, bins = [], [], [], [], []
    for j, o in enumerate(f.observation):
        key = f"observation.{j}"
        if o.quantity not in quantities:
            near = [q for q in quantities if q.split("_")[0] == o.quantity.split("_")[0]][:6] or quantities[:6]
            raise SpecError(f"{key}.quantity", o.quantity, "not a column of the campaign's stage rows "
                            f"(docs/outputs.md), e.g. {', '.join(near)}")
        unit = si_unit(o.quantity)
        if o.unit not in UNITS[unit]:
            raise SpecError(f"{key}.unit", o.unit, f"{o.quantity} is in {unit}: give one of "
                            f"{', '.join(UNITS[unit])}")
        if o.cycles > cycle_limit:
            raise SpecError(f"{key}.cycles", o.cycles, f"beyond the campaign's horizon (cycle_limit "
                            f"{cycle_limit:g}): its samples say nothing there")
        if o.duty_bin >= n_bins:
            raise SpecError(f"{key}.duty_bin", o.duty_bin, f"the campaign has {n_bins} duty bin(s), 0 to {n_bins - 1}")
        scale = UNITS[unit][o.unit]
        bound = MAGNITUDE[unit]
        if not abs(o.value * scale) <= bound.high:
            raise SpecError(f"{key}.value", o.value, f"{o.quantity} of {o.value:g} {o.unit} is outside "
                            f"+-{bound.high:g} {unit}: {bound.reason}")
        if o.value < 0 and non_negative(o.quantity):
            raise SpecError(f"{key}.value", o.value, f"{o.quantity} cannot be negative")
        if o.std is not None and not o.std * scale <= bound.high:
            raise SpecError(f"{key}.std", o.std, f"a measurement error above {bound.high:g} {unit} carries no "
                            f"information about {o.quantity} ({bound.reason})")
        bins.append(o.duty_bin)
        cyc.append(o.cycles)
        qs.append(o.quantity)
        vals.append(o.value * scale)
        stds.append(o.std * scale if o.std is not None else o.relative_std * abs(o.value) * scale)
    last = max(cyc)
    alive = last if f.alive_at_cycles is None else f.alive_at_cycles
    if alive < last:
        raise SpecError("alive_at_cycles", alive, f"before the last observation ({last:g} cycles): the gearbox "
                        "ran at least until then")
    if alive > cycle_limit:
        raise SpecError("alive_at_cycles", alive, f"beyond the campaign's horizon (cycle_limit {cycle_limit:g})")
    return Observations(np.array(cyc), tuple(qs), np.array(vals), np.array(stds), float(alive), f.description,
                        tuple(bins))


def load_observations(path, quantities, cycle_limit: float, n_bins: int = 1) -> tuple[Observations, str]:
    """(observations, TOML text) of an observation file."""
    data, text = read_toml(path, "observations")
    return parse_observations(data, quantities, cycle_limit, n_bins), text


def synthesize(stages, quantities, cycles, seed: int, std: float | None = None,
               relative_std: float | None = None, description: str = "", duty_bin: int = 0) -> str:
    """The TOML text of an observation file taken from one simulated history (a twin
    experiment): each quantity interpolated at each cycle count (linear in cycles between
    stage starts, as :func:`taichi_wear.updating.likelihood.predict` reads them) plus
    Gaussian noise of the given absolute (SI) or relative standard deviation (relative to
    the true value; the file states the absolute one the noise was drawn with)."""
    if (std is None) == (relative_std is None):
        raise SpecError("std", std, "give exactly one of std and relative_std")
    rng = np.random.default_rng(seed)
    has_bins = "duty_bin" in stages
    s = (stages[stages["duty_bin"] == duty_bin] if has_bins else stages).sort_values("cycles")
    if s.empty:
        raise SpecError("duty_bin", duty_bin, "no stage rows of this duty bin")
    records = []
    for q in quantities:
        if q not in s or q in NOT_OBSERVABLE:
            raise SpecError("quantity", q, "not a column of the stage rows (docs/outputs.md)")
        for c in cycles:
            if c > s["cycles"].max() * (1 + 1e-12):
                raise SpecError("at", c, f"beyond the simulated history (its last stage starts at "
                                f"{s['cycles'].max():g} cycles)")
            true = float(np.interp(c, s["cycles"], s[q]))
            sd = std if std is not None else relative_std * abs(true)
            if not sd > 0:
                raise SpecError("relative_std", relative_std, f"{q} is 0 at {c:g} cycles: give an absolute std")
            noisy = true + sd * rng.standard_normal()
            records.append({"cycles": float(c), "quantity": q, "value": float(noisy), "unit": si_unit(q),
                            "std": float(sd), **({"duty_bin": duty_bin} if has_bins else {}),
                            "note": f"synthetic: true value {true!r}"})
    return to_toml({"description": description, "observation": records})
