"""Contact mechanics and Archard wear laws (paper Sec. 2.3).

* Hertz line contact of two cylinders (Eq. 18): 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2,
  half-width a = sqrt(4 F R / (pi B E*)), peak pressure p0 = 2 F / (pi a B),
  p(x) = p0 sqrt(1 - x^2/a^2).
* Sliding distance of a surface point in one pass (Eq. 18): s_1 = 2 a |v1 - v2| / v1.
* Archard (Eq. 17): depth = k p s [m], k the dimensional wear coefficient [m^2/N = 1/Pa].
* Wear coefficient from a reciprocating test (Eq. 22): k = V / (2 W L Q t).

The wear laws that turn the contact integrals into wear per pass: :mod:`taichi_wear.wear.laws`.
"""

from __future__ import annotations

import numpy as np

from ..layouts import HertzConst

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
