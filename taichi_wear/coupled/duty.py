"""Load spectra: a gearbox that runs part of its life at one torque and speed and part at
others (a load duration distribution, the form of ISO 6336-6:2019 Annex A), as bins of
constant torque and speed with the share of time or of sun revolutions each takes.

In the coupled loop (docs/model.md section 6) every stage evaluates the wear rate of every
bin for the current profiles (the bins batched beside the samples, one dynamic run per
distinct speed) and advances wear by their cycle-weighted sum, the mean rate per sun
revolution over the spectrum (Palmgren-Miner-type linear accumulation of wear depth, which
holds for Archard wear: the depth added per revolution at each load adds, as long as the
profile changes little within a stage).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from .. import limits as L
from ..choices import DUTY_BASES
from ..config import Strict, read_toml, validate
from ..errors import SpecError

FRACTION_SUM_TOLERANCE = 1e-6  # fractions read from a table with 6-7 significant digits
# bins of one spectrum: each is a batched dynamic run per stage; ISO 6336-6 load spectra have ~10-30 levels
MAX_BINS = 64


class DutyBin(Strict):
    torque_Nm: L.INPUT_TORQUE_NM.float_type   # sun input torque of the bin [N m]
    speed_rpm: L.INPUT_SPEED_RPM.float_type   # sun input speed of the bin [rpm]
    fraction: Annotated[float, Field(gt=0, le=1)]  # share of time or of sun revolutions


class DutyTable(Strict):
    """The ``[duty]`` table of a campaign spec or of ``simulate --duty``::

        [duty]
        basis = "time"          # fractions of operating time; "cycles": of sun revolutions
        [[duty.bin]]
        torque_Nm = 50.0
        speed_rpm = 1500.0
        fraction = 0.6
    """

    basis: Literal[DUTY_BASES] = "time"
    bin: Annotated[list[DutyBin], Field(min_length=1, max_length=MAX_BINS)]

    @model_validator(mode="after")
    def _sum_to_one(self):
        total = sum(b.fraction for b in self.bin)
        if abs(total - 1.0) > FRACTION_SUM_TOLERANCE:
            raise ValueError(f"the bins' fractions sum to {total:.9g}, not 1")
        return self

    def cycle(self) -> "DutyCycle":
        t = np.array([b.fraction for b in self.bin])
        n = np.array([b.speed_rpm for b in self.bin])
        c = t * n / np.sum(t * n) if self.basis == "time" else t / t.sum()
        return DutyCycle(tuple(float(b.torque_Nm) for b in self.bin), tuple(map(float, n)), tuple(map(float, c)))


@dataclass(frozen=True)
class DutyCycle:
    """Bins of constant sun torque [N m] and speed [rpm], each with its share of sun
    revolutions (summing to one)."""

    torque_Nm: tuple
    speed_rpm: tuple
    cycle_fraction: tuple

    @property
    def n_bins(self) -> int:
        return len(self.torque_Nm)

    @property
    def hours_per_cycle(self) -> float:
        """Operating hours per sun revolution over the spectrum, sum_b c_b / (60 n_b)."""
        return float(sum(c / (60.0 * n) for c, n in zip(self.cycle_fraction, self.speed_rpm)))

    def speed_groups(self) -> list[tuple[float, list[int]]]:
        """(speed, bin indices) per distinct speed, in order of first appearance: a dynamic
        run shares one time step, so bins of one speed run in one batch."""
        out: dict[float, list[int]] = {}
        for j, n in enumerate(self.speed_rpm):
            out.setdefault(n, []).append(j)
        return list(out.items())


def load_duty(path) -> DutyTable:
    """The ``[duty]`` table of a TOML file (a campaign spec or a file of its own); errors name
    the key ``duty`` (the file) or ``duty.<key>``."""
    data, _ = read_toml(path, "duty")
    if not isinstance(data.get("duty"), dict):
        raise SpecError("duty", str(path), "has no [duty] table")
    if isinstance(data["duty"].get("bin"), list) and len(data["duty"]["bin"]) > MAX_BINS:
        raise SpecError("duty.bin", data["duty"]["bin"], f"at most {MAX_BINS} bins (a load spectrum of ISO 6336-6 "
                        "has some tens of levels; merge neighbouring bins)")
    return validate(DutyTable, data["duty"], prefix="duty", root="duty")
