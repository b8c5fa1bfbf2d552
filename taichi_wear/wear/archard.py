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

from ..choices import WEAR_MODELS
from ..layouts import FlankGrid, HertzConst, PassIntegral, WearIntegral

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


def hertz_constants(effective_modulus_Pa: float, face_width_m: float, line_sp_m: float, line_rp_m: float):
    """[HertzConst]: lengths of the lines of action (m) and the coefficients of the Hertz line
    contact of :mod:`taichi_wear.wear.archard` (Eq. 18): half-width a = sqrt(HALF_WIDTH_SQ F R)
    and peak pressure p0 = PEAK F / a."""
    return HertzConst.pack(line_sp=line_sp_m, line_rp=line_rp_m,
                           half_width_sq=float(hertz_half_width_m(1.0, 1.0, face_width_m, effective_modulus_Pa)) ** 2,
                           peak=float(hertz_peak_pressure_Pa(1.0, 1.0, face_width_m)))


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




# wear laws linear in the wear coefficient: each is k times a k-free contact integral (wear_per_pass),
# so k is an exact scale of the coupled history (docs/model.md section 12)
LINEAR_IN_K = WEAR_MODELS


def pass_factor_per_N(flank_roll_m: np.ndarray, base_radii_m, face_width_m: float, roll_speed_m_per_s) -> np.ndarray:
    """[B or 1, 4, n_prof] r_b / (rho B V) [s/m^2]: the
    depth per pass over k of a unit load x |sliding speed| at roll rho [m] of each flank
    (docs/model.md section 5): mean Hertz pressure F / (2 a B) times the sliding distance
    2 a |v_s| r_b / (rho V) of a point crossed at the contact speed V rho / r_b (Eq. 18), the
    half-width a cancelling.  ``base_radii_m`` [4] of the flanks' gears, V [B] or scalar [m/s]."""
    r_b = np.asarray(base_radii_m, dtype=float)[:, None]
    V = np.reshape(np.asarray(roll_speed_m_per_s, dtype=float), (-1, 1, 1))
    return (r_b / (flank_roll_m * face_width_m))[None] / V


def flank_half_width_roll_m(flank_roll_m: np.ndarray, base_radii_m, line_sp_m: float, line_rp_m: float,
                            half_width_sq_m_per_N: float, load_N) -> np.ndarray:
    """[B, 4, n_prof] Hertz half-width in roll on each flank [m], a r_b / rho, where each flank
    point meets its mate under the pair load ``load_N`` [B] on the unworn radii of curvature
    (Eq. 18: 1/R = 1/rho_1 + 1/rho_2, the ring concave: 1/rho_p - 1/rho_r).  ``base_radii_m``
    [4] of the flanks' gears (sun, planet, planet, ring); ``half_width_sq_m_per_N`` = a^2 / (F R)
    (``HertzConst.HALF_WIDTH_SQ``)."""
    x = np.asarray(flank_roll_m, dtype=float)
    # the two rolls of each flank point's contact: (gear 1, planet), from the lines of action
    sun, pl_s = x[0], line_sp_m - x[0]
    ring, pl_r = x[3], x[3] - line_rp_m
    inv_r = np.stack([1 / sun + 1 / pl_s, 1 / x[1] + 1 / (line_sp_m - x[1]),
                      1 / x[2] - 1 / (x[2] + line_rp_m), 1 / pl_r - 1 / ring])
    a = np.sqrt(half_width_sq_m_per_N * np.reshape(np.asarray(load_N, dtype=float), (-1, 1, 1)) / inv_r[None])
    return a * (np.asarray(base_radii_m, dtype=float)[:, None] / x)[None]


def zone_wear_per_pass(sums: np.ndarray, passes: float, model: str, grid: np.ndarray, half_width_roll_m: np.ndarray,
                       pass_factor: np.ndarray) -> np.ndarray:
    """Wear depth per engagement divided by k [Pa m], [B, 4, n_prof], from the point-by-point
    pass sums [B, 4, n_prof, PassIntegral] (``wear.kernels.func_deposit_flank``), spread over
    the Hertz zone on the host (docs/model.md section 5).

    A flank point x sees every contact centre within its zone [x - h, x + h], h the half-width
    in roll (``flank_half_width_roll_m``, at the nominal load); the centre crosses the zone at
    the speed V, so the exact integrals are averages over the zone of the centre's values at
    each position, which the pass sums sample:
    improved (Eq. 17): mean pressure <F>_ell / (2 a B) (elliptic weight, over the part of the
    zone on the flank) x sliding distance (2 h / V) <|v_s|>_box (box weight, the part beyond the
    flank zero), with h = a r_b / x: <F>_ell <|v_s|>_box r_b / (x B V);
    integral: <F |v_s|>_ell r_b / (x B V) times the flank part of the ellipse;
    classic: 4 / pi <F>_box <|v_s|>_box r_b / (x B V).
    ``pass_factor`` = r_b / (x B V) (:func:`pass_factor_per_N`), ``grid`` [4, FlankGrid]."""
    from ..deviation import contact_averaged_deviation_m, ellipse_area, zone_box_sum

    if model not in WEAR_MODELS:
        raise ValueError(f"wear_model = {model!r}: must be one of {', '.join(WEAR_MODELS)}")
    B, n_f, n = sums.shape[:3]
    out = np.empty((B, n_f, n))
    for f in range(n_f):
        g = grid[f]
        x = g[FlankGrid.ROLL0] + g[FlankGrid.DROLL] * np.arange(n)
        h = np.broadcast_to(half_width_roll_m[:, f], (B, n))
        F, S, FS = (sums[:, f, :, c] / passes for c in (PassIntegral.LOAD, PassIntegral.SLIDE, PassIntegral.LOAD_SLIDE))
        if model == "integral":
            ua = np.clip((x[0] - x) / h, -1.0, 1.0)
            ub = np.clip((x[-1] - x) / h, -1.0, 1.0)
            on_flank = (ellipse_area(ub) - ellipse_area(ua)) / (0.5 * np.pi)
            out[:, f] = contact_averaged_deviation_m(FS, g, x[None], h) * on_flank
        elif model == "improved":
            out[:, f] = contact_averaged_deviation_m(F, g, x[None], h) * zone_box_sum(S, g, h)
        else:
            ua = np.clip((x[0] - x) / h, -1.0, 1.0)
            ub = np.clip((x[-1] - x) / h, -1.0, 1.0)
            with np.errstate(invalid="ignore", divide="ignore"):
                box_f = np.where(ub > ua, zone_box_sum(F, g, h) * 2.0 / (ub - ua), F)  # the flank part's average
            out[:, f] = 4.0 / np.pi * box_f * zone_box_sum(S, g, h)
    return out * pass_factor


def wear_per_pass(integrals: np.ndarray, passes: float, model: str) -> np.ndarray:
    """Wear depth per engagement divided by k [Pa m], [B, 4, n_prof], from the exact Hertz-zone
    integrals [..., WearIntegral] of the recorded periods (``wear.kernels.func_accumulate_flank``)
    over ``passes`` engagements of every flank point:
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
