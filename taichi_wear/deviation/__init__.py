"""A flank's deviation from the involute: relief (a profile modification) plus wear, the one
profile that contact, load sharing and the tooth thickness see (docs/model.md sections 3 and 6).

Every flank carries its deviation [m] on a grid of equally spaced roll distances
(:func:`flank_grid`, a :class:`~taichi_wear.layouts.FlankGrid` row per flank), linear between
grid points (:func:`deviation_at` on the host, :func:`taichi_wear.deviation.kernels.func_deviation_at`
in kernels); contact sees its average over the Hertz zone (:func:`contact_averaged_deviation_m`);
the designed relief of a gear set is :func:`relief_profiles_m`.  Wear adds to the relief; the
wear limits apply to wear alone.  Arrays of deviations are [B, 4, n_profile], flank order of
:mod:`taichi_wear.geometry`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..choices import RELIEF_SHAPES
from ..layouts import FlankGrid

if TYPE_CHECKING:  # annotations only: the geometry builds on nothing here
    from ..geometry import Flank, PlanetaryGeometry, Tooth


def flank_grid(geo: PlanetaryGeometry, n_profile: int) -> np.ndarray:
    """[4, FlankGrid]: first roll distance, spacing [m] and its inverse [1/m] of each flank's
    wear grid of ``n_profile`` points."""
    roll0 = np.array([f.roll_min_m for f in geo.flanks])
    droll = np.array([(f.roll_max_m - f.roll_min_m) / (n_profile - 1) for f in geo.flanks])
    return FlankGrid.pack(roll0=roll0, droll=droll, inv_droll=1.0 / droll)


def deviation_at(profiles_m: np.ndarray, grid_row: np.ndarray, rho_m: np.ndarray) -> np.ndarray:
    """Profile deviation [m] (relief plus wear) of a flank at roll distances rho: linear between grid points, zero
    outside the active flank.  ``profiles_m`` [B, n]; ``grid_row`` the flank's
    :class:`~taichi_wear.layouts.FlankGrid` row; ``rho_m`` [B or 1, ...]."""
    n = profiles_m.shape[-1]
    idx = (rho_m - grid_row[FlankGrid.ROLL0]) / grid_row[FlankGrid.DROLL]
    valid = (idx >= 0.0) & (idx <= n - 1)
    i0 = np.clip(np.floor(idx), 0, n - 2).astype(np.int64)
    f = idx - i0
    b = np.arange(profiles_m.shape[0]).reshape((-1,) + (1,) * (rho_m.ndim - 1))
    val = (1.0 - f) * profiles_m[b, i0] + f * profiles_m[b, i0 + 1]
    return np.where(valid, val, 0.0)


def ellipse_area(u):
    """A(u) = int_0^u sqrt(1 - x^2) dx = (u sqrt(1 - u^2) + asin u) / 2, u in [-1, 1]."""
    u = np.clip(u, -1.0, 1.0)
    return 0.5 * (u * np.sqrt(1.0 - u * u) + np.arcsin(u))


def ellipse_moment(u):
    """M(u) = int_0^u x sqrt(1 - x^2) dx + 1/3 = -(1 - u^2)^(3/2) / 3 (up to a constant)."""
    u = np.clip(u, -1.0, 1.0)
    return -((1.0 - u * u) ** 1.5) / 3.0


def contact_averaged_deviation_m(profile_m, grid_row, rho_m, half_width_roll_m):
    """The profile deviation a line contact sees [m]: the flank's wear depth averaged over the
    Hertz zone centred at roll ``rho_m`` and weighted by its elliptical pressure (docs/model.md
    section 3).  A line contact does not follow a deviation shorter than its width 2a: the
    elastic contact carries it, not the pair's approach (Johnson, Contact Mechanics, 1985,
    Ch. 5), so load sharing that took the point value of a profile discretised finer than 2a
    would feed grid-scale features back into the wear (an ill-posed coupling that does not
    converge under grid refinement).

    The profile is linear between grid points, so the average is integrated exactly, segment
    by segment: with u = (x - rho) / h and e = alpha + beta u on a segment,
    int sqrt(1 - u^2) e du = alpha [A] + beta [M] (``ellipse_area``, ``ellipse_moment``).
    ``half_width_roll_m`` is the half-width in roll on this flank, a r_b / rho
    (ds = rho / r_b drho); the part of the zone beyond the active flank is left out and the
    weight renormalised (the tip edge truncates the contact).

    ``profile_m`` [B, n_prof]; ``rho_m`` and ``half_width_roll_m`` broadcast to [B, n]."""
    B, n = profile_m.shape
    rho = np.broadcast_to(np.asarray(rho_m, dtype=float), (B,) + np.shape(rho_m)[1:])
    h = np.broadcast_to(np.asarray(half_width_roll_m, dtype=float), rho.shape)
    x0, dx = grid_row[FlankGrid.ROLL0], grid_row[FlankGrid.DROLL]
    seg = np.floor((rho - x0) / dx).astype(np.int64)  # the segment holding the centre
    reach = int(np.ceil(np.max(h) / dx)) + 1
    rows = np.arange(B).reshape((B,) + (1,) * (rho.ndim - 1))
    num = np.zeros(rho.shape)
    den = np.zeros(rho.shape)
    for k in range(-reach, reach + 1):
        j = seg + k
        ok = (j >= 0) & (j <= n - 2)
        jj = np.clip(j, 0, n - 2)
        xa = x0 + jj * dx
        ua = np.clip((xa - rho) / h, -1.0, 1.0)
        ub = np.clip((xa + dx - rho) / h, -1.0, 1.0)
        ea, eb = profile_m[rows, jj], profile_m[rows, jj + 1]
        # e on the segment as alpha + beta u: e = ea + (eb - ea) (x - xa) / dx, x = rho + h u
        beta = (eb - ea) * h / dx
        alpha = ea + (eb - ea) * (rho - xa) / dx
        area = np.where(ok, ellipse_area(ub) - ellipse_area(ua), 0.0)
        moment = np.where(ok, ellipse_moment(ub) - ellipse_moment(ua), 0.0)
        num += alpha * area + beta * moment
        den += area
    point = deviation_at(profile_m, grid_row, rho)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 1e-12, num / den, point)


RELIEF_EXPONENT = dict(zip(RELIEF_SHAPES, (1.0, 2.0)))  # of the relief over its length


def relief_deviation_m(tooth: Tooth, flank: Flank, roll_m, tip_m: float = 0.0, tip_length_m: float = 0.0,
                       root_m: float = 0.0, root_length_m: float = 0.0, shape: str = "linear") -> np.ndarray:
    """Profile deviation [m] of a relieved spur flank at roll distances ``roll_m``: material
    removed normal to the involute, along the line of action (the direction of the profile
    error of load sharing, docs/model.md section 3).

    Tip relief C_a over a roll length L_a from the tip circle, root relief C_f over L_f
    from the start of the active profile (the flank's root-side end), each linear or
    parabolic: C (s / L)^p with s the roll distance into the relieved zone and p = 1 or 2
    (the usual forms, e.g. ISO 21771:2007 section 7.4; Smith, Gear Noise and Vibration,
    2003, ch. 2).  The tip of an internal gear lies at its smallest roll distance."""
    p = RELIEF_EXPONENT[shape]
    roll = np.asarray(roll_m, dtype=float)
    out = np.zeros_like(roll)
    tip_roll = tooth.tip_roll_m()
    if tip_m > 0:
        s = (tip_roll + tip_length_m - roll) if tooth.internal else (roll - (tip_roll - tip_length_m))
        out += tip_m * np.clip(s / tip_length_m, 0.0, None) ** p
    if root_m > 0:
        s = (roll - (flank.roll_max_m - root_length_m)) if tooth.internal else (flank.roll_min_m + root_length_m - roll)
        out += root_m * np.clip(s / root_length_m, 0.0, None) ** p
    return out


def relief_profiles_m(geo: PlanetaryGeometry, modifications, n_profile: int) -> np.ndarray:
    """[4, n_profile] relief of every flank on its wear grid (flank order of FLANK_NAMES);
    ``modifications`` has ``sun``, ``planet``, ``ring`` with the fields of
    ``gearset.ProfileModification``."""
    teeth = (geo.sun, geo.planet, geo.planet, geo.ring)
    mods = (modifications.sun, modifications.planet, modifications.planet, modifications.ring)
    return np.stack([relief_deviation_m(t, f, f.grid(n_profile), m.tip_relief_m, m.tip_relief_length_m,
                                        m.root_relief_m, m.root_relief_length_m, m.shape)
                     for t, f, m in zip(teeth, geo.flanks, mods)])
