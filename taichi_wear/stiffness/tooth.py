"""Constants of one tooth for the potential-energy integrals, shared by the NumPy reference
and the Taichi kernels so that both integrate the same beam.

The tooth is a cantilever along its centre line (axial coordinate X [m], measured from the
gear centre).  External teeth (sun, planet): a straight part of constant half thickness
r_b sin(alpha_2) from the root circle to the base circle (the second integrals of the
paper's Eqs. 11-13), then the involute; the body below the root circle is the
fillet-foundation term (Eq. 15).  The internal ring tooth (Eq. 14): involute from the root
circle inwards to the contact; its rim is taken as rigid (no fillet-foundation term), the
treatment of e.g. Chen & Shao, Mech. Mach. Theory 62 (2013) 63, for a ring with a thick,
held rim.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import Tooth
from . import sainsot

# Index of each constant in a tooth's parameter vector.
(P_RB, P_A2, P_INTERNAL, P_ALPHA_ROOT, P_X_ROOT, P_ROOT_LEN, P_ROOT_HALF,
 P_FL, P_FM, P_FP, P_FQ, P_SF, P_RF, P_HAS_FILLET) = range(14)
N_PARAMS = 14


def tooth_parameters(tooth: Tooth) -> np.ndarray:
    """Float64 vector of the constants above for one tooth (lengths m, angles rad)."""
    p = np.zeros(N_PARAMS)
    rb, rf, a2 = tooth.base_radius_m, tooth.root_radius_m, tooth.half_base_angle_rad
    p[P_RB], p[P_A2], p[P_RF] = rb, a2, rf
    if tooth.internal:
        p[P_INTERNAL] = 1.0
        alpha_root = math.acos(rb / rf)
        p[P_ALPHA_ROOT] = alpha_root
        beta = float(tooth.half_angle_rad(alpha_root))
        p[P_X_ROOT] = rb * math.cos(beta) / math.cos(alpha_root)
        return p
    if rf < rb:  # root circle below the base circle: straight part, then involute from alpha=0
        p[P_ALPHA_ROOT] = 0.0
        p[P_ROOT_HALF] = rb * math.sin(a2)
        p[P_ROOT_LEN] = max(rb * math.cos(a2) - rf, 0.0)
        p[P_X_ROOT] = rf
        theta_f = math.asin(p[P_ROOT_HALF] / rf)
    else:  # involute reaches the root circle
        alpha_root = math.acos(rb / rf)
        p[P_ALPHA_ROOT] = alpha_root
        theta_f = float(tooth.half_angle_rad(alpha_root))
        p[P_X_ROOT] = rf * math.cos(theta_f)
    p[P_FL:P_FQ + 1] = sainsot.lmpq(rf / tooth.bore_radius_m, theta_f)
    p[P_SF] = 2 * rf * theta_f  # arc length
    p[P_HAS_FILLET] = 1.0
    return p


# Columns of the wear-independent beam geometry of :func:`beam_sections`
C_XC, C_HC, C_COS_G, C_SIN_G, C_TAN_G = range(5)  # per contact
N_CONTACT = 5
S_X, S_H, S_ROLL, S_WEIGHT = range(4)  # per quadrature node of the involute part
N_SECTION = 4


def beam_sections(par: np.ndarray, roll_m, nodes: np.ndarray, weights: np.ndarray):
    """Geometry of one tooth's beam (constants ``par``) loaded at contact rolls ``roll_m``
    [n_s] (m).  None of it depends on wear, so it is computed once per table of contacts
    and shared by a whole batch of wear states (the kernels then do no trigonometry).

    Contact (paper Eqs. 9-14): pressure angle alpha_c = atan(rho_c / r_b), half angle
    beta_c = a2 -/+ inv(alpha_c) (external/internal), centre-line coordinate
    X_c = r_b cos(beta_c)/cos(alpha_c), half thickness h_c = r_b sin(beta_c)/cos(alpha_c),
    load angle gamma = alpha_c -/+ beta_c.  Involute sections, Gauss-Legendre in alpha from
    the root to the contact (internal: contact to root): X = r_b cos(beta)/cos(alpha),
    h = r_b sin(beta)/cos(alpha), flank roll rho = r_b tan(alpha), and the weight
    span w_q dX/dalpha with dX/dalpha = r_b tan(alpha) cos(beta -/+ alpha)/cos^2(alpha).

    Returns contact [n_s, N_CONTACT] (X_c m, h_c m, cos, sin, tan gamma) and sections
    [n_s, nq, N_SECTION] (X m, h m, rho m, weight m).
    """
    rb, a2 = par[P_RB], par[P_A2]
    internal = par[P_INTERNAL] > 0.5
    sgn = 1.0 if internal else -1.0  # beta = a2 + sgn inv(alpha)
    rc = np.atleast_1d(np.asarray(roll_m, dtype=float))
    ac = np.arctan(rc / rb)
    bc = a2 + sgn * (np.tan(ac) - ac)
    gamma = ac + sgn * bc  # external alpha_c - beta_c, internal alpha_c + beta_c
    contact = np.stack([rb * np.cos(bc) / np.cos(ac), rb * np.sin(bc) / np.cos(ac),
                        np.cos(gamma), np.sin(gamma), np.tan(gamma)], axis=-1)
    lo, hi = (ac, np.full_like(ac, par[P_ALPHA_ROOT])) if internal else (np.full_like(ac, par[P_ALPHA_ROOT]), ac)
    span = (hi - lo)[:, None]
    al = lo[:, None] + span * nodes  # [n_s, nq]
    be = a2 + sgn * (np.tan(al) - al)
    jac = rb * np.tan(al) * np.cos(be + sgn * al) / np.cos(al) ** 2
    sections = np.stack([rb * np.cos(be) / np.cos(al), rb * np.sin(be) / np.cos(al), rb * np.tan(al),
                         span * weights * jac], axis=-1)
    return contact, sections


def hertz_stiffness_N_per_m(youngs_modulus_Pa: float, poisson_ratio: float, face_width_m: float) -> float:
    """k_h = pi E B / (4 (1 - nu^2)), paper Eq. 8 (Yang & Lin 1987): independent of position."""
    return math.pi * youngs_modulus_Pa * face_width_m / (4 * (1 - poisson_ratio**2))


def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w
