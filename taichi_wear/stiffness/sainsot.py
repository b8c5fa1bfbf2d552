"""Fillet-foundation (gear body) flexibility of Sainsot, Velex & Duverger, J. Mech. Des. 126
(2004) 748 -- the paper's Eq. 15 and ref. 39.

Conventions stated here, since public codes differ (docs/model.md section 2):
* theta_f [rad] is the half angle of the tooth at the root circle, seen from the gear centre;
* S_f [m] is the arc 2 r_f theta_f (not the chord);
* u_f [m] is the distance along the tooth centre line from the root circle to the point
  where the line of action crosses the centre line;
* h_fi = r_f / r_int, r_int the bore radius.
"""

from __future__ import annotations

import numpy as np

# Sainsot et al. (2004), Table 1: X* = A/theta_f^2 + B h_fi^2 + C h_fi/theta_f + D/theta_f
# + E h_fi + F, rows L*, M*, P*, Q*, columns A..F (docs/model.md section 2, checked there against
# two sources; D of L* is 4.7702e-3).
COEFFICIENTS = np.array([
    [-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045],
    [60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086],
    [-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236],
    [-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904],
])


def lmpq(h_fi: float, theta_f_rad: float) -> tuple[float, float, float, float]:
    """(L*, M*, P*, Q*) of Sainsot et al. (2004) at h_fi = r_f/r_int and theta_f [rad]."""
    basis = np.array([1 / theta_f_rad**2, h_fi**2, h_fi / theta_f_rad, 1 / theta_f_rad, h_fi, 1.0])
    return tuple(float(v) for v in COEFFICIENTS @ basis)


def compliance_m_per_N(u_f_m, s_f_m, cos_load_angle, tan_load_angle, coeffs, youngs_modulus_Pa, face_width_m):
    """1/k_f = cos^2(g)/(E B) [L* (u_f/S_f)^2 + M* (u_f/S_f) + P* (1 + Q* tan^2 g)] (Eq. 15),
    g the load angle, given by its cosine and tangent."""
    L, M, P, Q = coeffs
    r = u_f_m / s_f_m
    c = cos_load_angle
    return c * c / (youngs_modulus_Pa * face_width_m) * (L * r * r + M * r + P * (1 + Q * tan_load_angle**2))
