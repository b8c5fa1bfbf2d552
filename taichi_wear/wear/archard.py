"""Contact mechanics and Archard wear laws (paper Sec. 2.3).

* Hertz line contact of two cylinders (Eq. 18): 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2,
  half-width a = sqrt(4 F R / (pi B E*)), peak pressure p0 = 2 F / (pi a B),
  p(x) = p0 sqrt(1 - x^2/a^2).
* Sliding distance of a surface point in one pass (Eq. 18): s_1 = 2 a |v1 - v2| / v1.
* Archard (Eq. 17): depth = k p s [m], k the dimensional wear coefficient [m^2/N = 1/Pa].
* Wear coefficient from a reciprocating test (Eq. 22): k = V / (2 W L Q t).
"""

from __future__ import annotations

import numpy as np

from ..layouts import WearIntegral

# Paper Table 3: wear coefficients [m^2/N] of the reciprocating tests (Sec. 3.1): 30 N at
# 2, 3, 4, 5 Hz, then 3 Hz at 10, 30, 50, 70 N (3 Hz at 30 N appears in both series).
TABLE3_WEAR_COEFFICIENT_M2_PER_N = {
    "30N_2Hz": 2.74e-15, "30N_3Hz": 1.67e-15, "30N_4Hz": 1.19e-15, "30N_5Hz": 1.83e-15,
    "10N_3Hz": 1.79e-15, "30N_3Hz_load_series": 1.67e-15, "50N_3Hz": 1.75e-15, "70N_3Hz": 1.49e-15,
}
# Sec. 3.2: the value the paper's simulations use.
PAPER_WEAR_COEFFICIENT_M2_PER_N = 1.8e-15


def effective_modulus_Pa(E1_Pa: float, nu1: float, E2_Pa: float | None = None, nu2: float | None = None) -> float:
    """E* with 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2 (Eq. 18)."""
    E2_Pa = E1_Pa if E2_Pa is None else E2_Pa
    nu2 = nu1 if nu2 is None else nu2
    return 1.0 / ((1 - nu1**2) / E1_Pa + (1 - nu2**2) / E2_Pa)


def hertz_half_width_m(force_N, radius_m, face_width_m, e_star_Pa):
    """a = sqrt(4 F R / (pi B E*)) (Eq. 18); R the reduced radius of curvature."""
    return np.sqrt(4 * np.asarray(force_N) * radius_m / (np.pi * face_width_m * e_star_Pa))


def hertz_peak_pressure_Pa(force_N, half_width_m, face_width_m):
    """p0 = 2 F / (pi a B) (Eq. 18)."""
    return 2 * np.asarray(force_N) / (np.pi * half_width_m * face_width_m)


def sliding_distance_m(half_width_m, v_self_m_per_s, v_other_m_per_s):
    """s = 2 a |v_self - v_other| / v_self: slip of a surface point during one pass (Eq. 18)."""
    return 2 * half_width_m * np.abs(v_self_m_per_s - v_other_m_per_s) / np.abs(v_self_m_per_s)


def archard_depth_m(wear_coefficient_m2_per_N, pressure_Pa, sliding_m, engagements=1.0):
    """Delta e = k p s per engagement, times the number of engagements (Eqs. 17, 19)."""
    return wear_coefficient_m2_per_N * np.asarray(pressure_Pa) * np.asarray(sliding_m) * engagements


def wear_coefficient_from_test(volume_m3: float, load_N: float, stroke_m: float,
                               frequency_Hz: float, duration_s: float) -> float:
    """k = V / (2 W L Q t) (Eq. 22): worn volume V [m^3] after t [s] of reciprocating
    sliding at load W [N], stroke L [m] and frequency Q [Hz] (2 L Q t is the sliding
    distance)."""
    for name, val in (("volume_m3", volume_m3), ("load_N", load_N), ("stroke_m", stroke_m),
                      ("frequency_Hz", frequency_Hz), ("duration_s", duration_s)):
        if not val > 0:
            raise ValueError(f"{name} = {val!r}: must be positive")
    return volume_m3 / (2 * load_N * stroke_m * frequency_Hz * duration_s)


def engagements_per_sun_revolution(z_sun: int, z_planet: int, z_ring: int, n_planets: int) -> np.ndarray:
    """Engagements of one tooth flank per revolution of the sun (fixed frame), in the
    flank order sun, planet (sun side), planet (ring side), ring (docs/model.md section 5):
    i = 1 + z_r/z_s; sun N_p (1 - 1/i); planet (z_s/z_p)(1 - 1/i) on each flank;
    ring N_p / i.  A "cycle" of this package is one sun revolution."""
    i = 1 + z_ring / z_sun
    planet = z_sun / z_planet * (1 - 1 / i)
    return np.array([n_planets * (1 - 1 / i), planet, planet, n_planets / i])


WEAR_MODELS = ("improved", "classic", "integral")


def wear_per_pass(integrals: np.ndarray, passes: float, model: str) -> np.ndarray:
    """Wear depth per engagement divided by k [Pa m], [B, 4, n_prof], from the contact
    integrals of the recorded periods ([..., WearIntegral], ``wear.kernels``) over
    ``passes`` engagements of every flank point.

    improved: mean pressure over the pass x sliding distance (paper Eq. 17, Fig. 4);
    classic: peak pressure x sliding distance; integral: int p |v_slide| dt per pass.
    Under a constant load improved = integral (tested).
    """
    if model not in WEAR_MODELS:
        raise ValueError(f"wear_model = {model!r}: must be one of {', '.join(WEAR_MODELS)}")
    W = integrals
    slide = W[..., WearIntegral.SLIDE_DT] / passes
    if model == "integral":
        return W[..., WearIntegral.P_SLIDE_DT] / passes
    with np.errstate(divide="ignore", invalid="ignore"):
        if model == "improved":
            p = np.where(W[..., WearIntegral.DT] > 0, W[..., WearIntegral.P_DT] / W[..., WearIntegral.DT], 0.0)
        else:
            p = np.where(W[..., WearIntegral.PASSES] > 0,
                         W[..., WearIntegral.P0_PASSES] / W[..., WearIntegral.PASSES], 0.0)
    return p * slide


def _ellipse_area(u):
    """A(u) = int_0^u sqrt(1 - x^2) dx = (u sqrt(1 - u^2) + asin u) / 2, u in [-1, 1]."""
    u = np.clip(u, -1.0, 1.0)
    return 0.5 * (u * np.sqrt(1.0 - u * u) + np.arcsin(u))


def _ellipse_moment(u):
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
    int sqrt(1 - u^2) e du = alpha [A] + beta [M] (``_ellipse_area``, ``_ellipse_moment``).
    ``half_width_roll_m`` is the half-width in roll on this flank, a r_b / rho
    (ds = rho / r_b drho); the part of the zone beyond the active flank is left out and the
    weight renormalised (the tip edge truncates the contact).

    ``profile_m`` [B, n_prof]; ``rho_m`` and ``half_width_roll_m`` broadcast to [B, n]."""
    from ..layouts import FlankGrid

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
        area = np.where(ok, _ellipse_area(ub) - _ellipse_area(ua), 0.0)
        moment = np.where(ok, _ellipse_moment(ub) - _ellipse_moment(ua), 0.0)
        num += alpha * area + beta * moment
        den += area
    from ..stiffness.reference import flank_wear_at

    point = flank_wear_at(profile_m, grid_row, rho)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 1e-12, num / den, point)
