"""Wear laws as objects: what each reads from the dynamics, its rule of wear per pass, and whether
it is linear in the wear coefficient k (docs/model.md sections 5 and 12).

A :class:`WearLaw` declares
- ``integrals``: the Hertz-zone contact integrals of every flank point it reads (``WearIntegral``
  columns); the dynamics kernel accumulates only these (``DynamicsProblem.run``);
- ``per_pass(integrals, passes, k)``: the wear depth per engagement divided by k [Pa m] of every
  flank point from those integrals over ``passes`` engagements, at the samples' wear coefficients
  ``k`` [m^2/N] (a law linear in k ignores them);
- ``linear_in_k``: whether the depth is k times a k-free integral.  Then k is an exact scale of
  the coupled history (docs/model.md section 12): samples that differ in k alone share one history
  (``campaign.sharing``) and k can be integrated out exactly (``campaign.kscale``,
  ``updating.kintegral``); both consult this flag.  The coupled loop runs in k-normalised time
  lambda = k N for every law and hands ``k`` to ``per_pass``, so a law that is not linear in k
  runs too, each sample its own history.

The three laws of this package are all linear in k:
- ``improved`` (paper Eq. 17, Fig. 4): the mean Hertz pressure over the pass times the sliding distance;
- ``classic``: the peak Hertz pressure times the sliding distance;
- ``integral``: int p |v_slide| dt per pass (Archard's law integrated along the contact).
Under a constant load improved = integral (tested).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..choices import WEAR_MODELS
from ..layouts import WearIntegral


@dataclass(frozen=True)
class WearLaw:
    """A wear law of the coupled loop (see the module docstring)."""

    name: str
    integrals: tuple                  # WearIntegral members read by per_pass
    per_pass: Callable                # (integrals [..., WearIntegral], passes, k [..] m^2/N or None) -> [...] Pa m
    linear_in_k: bool
    source: str


def _slide(W, passes):
    return W[..., WearIntegral.SLIDE_DT] / passes


def _improved(W, passes, k=None):
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.where(W[..., WearIntegral.DT] > 0, W[..., WearIntegral.P_DT] / W[..., WearIntegral.DT], 0.0)
    return p * _slide(W, passes)


def _classic(W, passes, k=None):
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.where(W[..., WearIntegral.PASSES] > 0, W[..., WearIntegral.P0_PASSES] / W[..., WearIntegral.PASSES], 0.0)
    return p * _slide(W, passes)


def _integral(W, passes, k=None):
    return W[..., WearIntegral.P_SLIDE_DT] / passes


WEAR_LAWS = {
    "improved": WearLaw("improved", (WearIntegral.P_DT, WearIntegral.DT, WearIntegral.SLIDE_DT), _improved, True,
                        "Chen, Dong & Min (2023) Eq. 17: mean Hertz pressure over the pass x sliding distance"),
    "classic": WearLaw("classic", (WearIntegral.PASSES, WearIntegral.P0_PASSES, WearIntegral.SLIDE_DT), _classic, True,
                       "Flodin & Andersson (1997): peak Hertz pressure x sliding distance"),
    "integral": WearLaw("integral", (WearIntegral.P_SLIDE_DT,), _integral, True,
                        "Archard (1953) integrated along the contact: int p |v_slide| dt"),
}
assert tuple(WEAR_LAWS) == WEAR_MODELS  # the choices of the spec and the CLI (taichi_wear.choices)


def wear_law(name: str) -> WearLaw:
    """The law of ``wear_model = name``."""
    if name not in WEAR_LAWS:
        raise ValueError(f"wear_model = {name!r}: must be one of {', '.join(WEAR_LAWS)}")
    return WEAR_LAWS[name]


def linear_in_k(name: str) -> bool:
    """Whether the law ``name`` is k times a k-free integral (k an exact scale)."""
    return wear_law(name).linear_in_k
