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
from ..layouts import BeamContact, BeamSection, ToothParam
from . import sainsot


def tooth_parameters(tooth: Tooth) -> np.ndarray:
    """Float64 [ToothParam] vector of the constants of one tooth (lengths m, angles rad)."""
    rb, rf, a2 = tooth.base_radius_m, tooth.root_radius_m, tooth.half_base_angle_rad
    if tooth.internal:  # involute from the root circle inwards, rigid rim (Eq. 14)
        alpha_root = math.acos(rb / rf)
        beta = float(tooth.half_angle_rad(alpha_root))
        return ToothParam.pack(rb=rb, a2=a2, internal=1.0, alpha_root=alpha_root,
                               x_root=rb * math.cos(beta) / math.cos(alpha_root), root_len=0.0, root_half=0.0,
                               fl=0.0, fm=0.0, fp=0.0, fq=0.0, sf=0.0, rf=rf, has_fillet=0.0)
    if rf < rb:  # root circle below the base circle: straight part, then involute from alpha=0
        alpha_root = 0.0
        root_half = rb * math.sin(a2)
        root_len = max(rb * math.cos(a2) - rf, 0.0)
        x_root = rf
        theta_f = math.asin(root_half / rf)
    else:  # involute reaches the root circle
        alpha_root = math.acos(rb / rf)
        root_half = root_len = 0.0
        theta_f = float(tooth.half_angle_rad(alpha_root))
        x_root = rf * math.cos(theta_f)
    fl, fm, fp, fq = sainsot.lmpq(rf / tooth.bore_radius_m, theta_f)  # Eq. 15
    return ToothParam.pack(rb=rb, a2=a2, internal=0.0, alpha_root=alpha_root, x_root=x_root, root_len=root_len,
                           root_half=root_half, fl=fl, fm=fm, fp=fp, fq=fq, sf=2 * rf * theta_f,  # arc length
                           rf=rf, has_fillet=1.0)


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

    Returns contact [n_s, BeamContact] (X_c m, h_c m, cos, sin, tan gamma) and sections
    [n_s, nq, BeamSection] (X m, h m, rho m, weight m).
    """
    rb, a2 = par[ToothParam.RB], par[ToothParam.A2]
    internal = par[ToothParam.INTERNAL] > 0.5
    sgn = 1.0 if internal else -1.0  # beta = a2 + sgn inv(alpha)
    rc = np.atleast_1d(np.asarray(roll_m, dtype=float))
    ac = np.arctan(rc / rb)
    bc = a2 + sgn * (np.tan(ac) - ac)
    gamma = ac + sgn * bc  # external alpha_c - beta_c, internal alpha_c + beta_c
    contact = BeamContact.pack(xc=rb * np.cos(bc) / np.cos(ac), hc=rb * np.sin(bc) / np.cos(ac),
                               cos_g=np.cos(gamma), sin_g=np.sin(gamma), tan_g=np.tan(gamma))
    alpha_root = np.full_like(ac, par[ToothParam.ALPHA_ROOT])
    lo, hi = (ac, alpha_root) if internal else (alpha_root, ac)
    span = (hi - lo)[:, None]
    al = lo[:, None] + span * nodes  # [n_s, nq]
    be = a2 + sgn * (np.tan(al) - al)
    jac = rb * np.tan(al) * np.cos(be + sgn * al) / np.cos(al) ** 2
    sections = BeamSection.pack(x=rb * np.cos(be) / np.cos(al), h=rb * np.sin(be) / np.cos(al), roll=rb * np.tan(al),
                                weight=span * weights * jac)
    return contact, sections


def hertz_stiffness_N_per_m(youngs_modulus_Pa: float, poisson_ratio: float, face_width_m: float) -> float:
    """k_h = pi E B / (4 (1 - nu^2)), paper Eq. 8 (Yang & Lin 1987): independent of position."""
    return math.pi * youngs_modulus_Pa * face_width_m / (4 * (1 - poisson_ratio**2))


def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w
