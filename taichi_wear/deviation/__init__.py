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


# Gauss-Chebyshev nodes of the Hertz-zone average (:func:`contact_averaged_deviation_m`), by a
# convergence measurement against the exact segment integral (taichi_wear/deviation/reference.py)
# on worn chen2023 profiles (5e4 cycles) and a worn-like synthetic one at 161 to 1281 flank
# points and mesh_tables' half-widths: max error 2e-6 to 4.3e-6 of max |e| with 16 nodes
# (8: 3e-5 to 7e-5, 12: 5e-6 to 1.2e-5, 24: 2e-7 to 1.3e-6; the error falls as n^-4); 16 also
# holds a random profile under 1-3 cell zones to 1e-5 of its mean (tests/test_wear.py)
CONTACT_NODES = 16
NARROW_ZONE_CELLS = 0.5  # a zone narrower than a grid cell each side is integrated exactly (below)


def _chebyshev_nodes(n_nodes: int):
    """u_i = cos theta_i, theta_i = (2 i - 1) pi / (2 n), and 1 / (1 - u_i^2), i = 1..n."""
    theta = (2.0 * np.arange(1, n_nodes + 1) - 1.0) * np.pi / (2.0 * n_nodes)
    return np.cos(theta), 1.0 / np.sin(theta) ** 2


def _segment_integrals(profile_m, rows, rho, h, x0, dx, j):
    """Exact int sqrt(1 - u^2) e(rho + h u) du and int sqrt(1 - u^2) du over the part of the
    zone on grid segment ``j`` (zero for a j off the flank): e = alpha + beta u there,
    int = alpha [A] + beta [M] (``ellipse_area``, ``ellipse_moment``)."""
    n = profile_m.shape[-1]
    ok = (j >= 0) & (j <= n - 2)
    jj = np.clip(j, 0, n - 2)
    xa = x0 + jj * dx
    ua = np.clip((xa - rho) / h, -1.0, 1.0)
    ub = np.clip((xa + dx - rho) / h, -1.0, 1.0)
    ea, eb = profile_m[rows, jj], profile_m[rows, jj + 1]
    beta = (eb - ea) * h / dx
    alpha = ea + (eb - ea) * (rho - xa) / dx
    area = np.where(ok, ellipse_area(ub) - ellipse_area(ua), 0.0)
    moment = np.where(ok, ellipse_moment(ub) - ellipse_moment(ua), 0.0)
    return alpha * area + beta * moment, area


def contact_averaged_deviation_m(profile_m, grid_row, rho_m, half_width_roll_m, n_nodes: int = CONTACT_NODES):
    """The profile deviation a line contact sees [m]: the flank's wear depth averaged over the
    Hertz zone centred at roll ``rho_m`` and weighted by its elliptical pressure (docs/model.md
    section 3).  A line contact does not follow a deviation shorter than its width 2a: the
    elastic contact carries it, not the pair's approach (Johnson, Contact Mechanics, 1985,
    Ch. 5), so load sharing that took the point value of a profile discretised finer than 2a
    would feed grid-scale features back into the wear (an ill-posed coupling that does not
    converge under grid refinement).

    The average is e_c = N / D, N = int_{-1}^{1} sqrt(1 - u^2) e(rho + h u) du over the part of
    the zone [rho - h, rho + h] on the flank [x0, x0 + (n - 1) dx], D the weight of that part,
    D = [A] (``ellipse_area``, exact): the part beyond the flank is left out and the weight
    renormalised (the tip edge truncates the contact).  ``half_width_roll_m`` is the
    half-width in roll on this flank, a r_b / rho (ds = rho / r_b drho).

    N costs the same at every flank grid, through prefix sums.  The profile (linear between grid
    points) is extended past each flank end along its end segment, and the extension's part of
    the zone, linear in u, is taken off exactly (alpha [A] + beta [M], ``ellipse_moment``).
    Over the whole zone, with E = int e and G = int E the prefix integrals (exact: cumulative
    sums at the nodes, quadratic and cubic between), two integrations by parts (the weight and
    G's chord term vanish at u = +-1; u = cos theta) turn N into
        N = int_0^pi G[rho - h, rho + h cos theta, rho + h] d theta,
    the integral of the second divided difference of G (half the mean of e under the hat with
    knots rho - h, x, rho + h, its Peano kernel).  The midpoint rule in theta is the n-point
    Gauss-Chebyshev rule of the first kind, int f / sqrt(1 - u^2) du ~ (pi / n) sum f(u_i),
    u_i = cos((2 i - 1) pi / (2 n)) (Abramowitz & Stegun 25.4.38):
        N ~ -(pi / n) h^-2 sum_i [G(rho + h u_i) - chord_i] / (1 - u_i^2).
    G is C2 (its third derivative jumps at the nodes, where e kinks), so the rule converges as
    n^-4, not spectrally: ``n_nodes`` = 16 is within 5e-6 of max |e| of the exact
    segment-by-segment integral (taichi_wear/deviation/reference.py) on worn profiles at every
    grid (``CONTACT_NODES``); divided by D, that error grows for a zone mostly off the flank
    (a factor 2 at most for a centre on it, as in mesh_tables).  A flat or linear profile is
    averaged exactly (G is then a polynomial of degree <= 3, which the rule integrates exactly;
    the flank's chord is taken out of e first, so G carries only the rest).  Rounding in G
    grows as (n_prof dx / h)^2 (1e-8 of max |e| at h = dx / 2 on 1281 points): a zone narrower
    than ``NARROW_ZONE_CELLS`` grid cells each side holds at most one grid node and is
    integrated exactly on its two segments instead.  Where D ~ 0 (a zone off the flank,
    h = 0) the point value is returned.  Cost: n_nodes + 2 evaluations of the piecewise cubic G
    per point, plus O(n_prof) per flank for the prefix sums.

    ``profile_m`` [B, n_prof]; ``rho_m`` and ``half_width_roll_m`` broadcast to [B, n]."""
    B, n = profile_m.shape
    rho = np.broadcast_to(np.asarray(rho_m, dtype=float), (B,) + np.shape(rho_m)[1:])
    h = np.broadcast_to(np.asarray(half_width_roll_m, dtype=float), rho.shape)
    x0, dx = grid_row[FlankGrid.ROLL0], grid_row[FlankGrid.DROLL]
    length = dx * (n - 1)
    e = profile_m
    rows = np.arange(B).reshape((B,) + (1,) * (rho.ndim - 1))
    # the rest r = e - chord and its prefix integrals in grid-cell units of x, E / dx and G / dx^2 at the nodes
    r = e - (e[:, :1] + (e[:, -1:] - e[:, :1]) * (np.arange(n) / (n - 1)))
    big_e = np.cumsum(r, axis=1)
    big_e -= 0.5 * (r[:, :1] + r)                     # E_j = sum_{k<j} (r_k + r_k+1) / 2
    big_g = np.zeros((B, n - 1))
    np.cumsum(big_e[:, :-2] + r[:, :-2] / 3.0 + r[:, 1:-1] / 6.0, axis=1, out=big_g[:, 1:])
    # on segment j, G(x0 + (j + t) dx) / dx^2 = G_j + E_j t + r_j t^2 / 2 + (r_j+1 - r_j) t^3 / 6;
    # t beyond [0, 1] on an end segment: the extension past the flank end
    coefs = (big_g.ravel(), big_e[:, :-1].ravel(), 0.5 * r[:, :-1].ravel(), ((r[:, 1:] - r[:, :-1]) / 6.0).ravel())
    base = rows * (n - 1)

    def g_at(cell):  # G / dx^2 at x0 + cell dx, a fresh array
        j = np.clip(cell, 0, n - 2).astype(np.intp)  # the segment: floor, clipped to the flank's
        t = cell - j
        j += base
        c0, c1, c2, c3 = (np.take(c, j, mode="clip") for c in coefs)
        c3 *= t
        c3 += c2
        c3 *= t
        c3 += c1
        c3 *= t
        c3 += c0
        return c3

    centre = (rho - x0) / dx
    hc = h / dx
    u, q = _chebyshev_nodes(n_nodes)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        acc = g_at(centre - hc)
        acc += g_at(centre + hc)
        acc *= -0.5 * q.sum()  # the chord: sum_i q_i (1 -+ u_i) / 2 = sum_i q_i / 2
        for ui, qi in zip(u, q):
            cell = hc * ui
            cell += centre
            g = g_at(cell)
            g *= qi
            acc += g
        acc *= (np.pi / n_nodes) / (hc * hc)
        chord = e[rows, 0] + (e[rows, -1] - e[rows, 0]) * ((rho - x0) / length)
        num = chord * (0.5 * np.pi) - acc               # over the whole zone, the profile extended
        den = np.full(rho.shape, 0.5 * np.pi)
        ua = np.clip((x0 - rho) / h, -1.0, 1.0)         # the flank in u
        ub = np.clip((x0 + length - rho) / h, -1.0, 1.0)
        edge = (ua > -1.0) | (ub < 1.0)
        if edge.any():  # the zone beyond a flank end: its extension, linear in u, taken off exactly
            bi, ua, ub, er, eh = np.nonzero(edge)[0], ua[edge], ub[edge], rho[edge], h[edge]
            e0, e1 = e[bi, 0], e[bi, -1]
            s0, s1 = (e[bi, 1] - e0) / dx, (e1 - e[bi, -2]) / dx  # end-segment slopes [m/m]
            num[edge] -= ((e0 + s0 * (er - x0)) * (ellipse_area(ua) - ellipse_area(-1.0))
                          + s0 * eh * (ellipse_moment(ua) - ellipse_moment(-1.0))
                          + (e1 + s1 * (er - x0 - length)) * (ellipse_area(1.0) - ellipse_area(ub))
                          + s1 * eh * (ellipse_moment(1.0) - ellipse_moment(ub)))
            den[edge] = ellipse_area(ub) - ellipse_area(ua)
        narrow = hc < NARROW_ZONE_CELLS
        if narrow.any():  # within [x_k - dx, x_k + dx], x_k the nearest node: segments k - 1 and k, exactly
            bi, nr, nh = np.nonzero(narrow)[0], rho[narrow], h[narrow]
            k = np.round(centre[narrow]).astype(np.int64)
            num_a, den_a = _segment_integrals(e, bi, nr, nh, x0, dx, k - 1)
            num_b, den_b = _segment_integrals(e, bi, nr, nh, x0, dx, k)
            num[narrow], den[narrow] = num_a + num_b, den_a + den_b
        out = num / den
        off = ~(den > 1e-12)
        if off.any():  # no weight on the flank: the point value
            out[off] = deviation_at(profile_m, grid_row, rho)[off]
        return out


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

