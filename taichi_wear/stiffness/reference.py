"""NumPy reference of the potential-energy tooth compliances (paper Eqs. 9-15).

Readable and vectorised, not fast: the tests hold the Taichi kernels
(:mod:`taichi_wear.stiffness.kernels`) to this to 1e-9 relative.  One tooth is a cantilever
along its centre line; with a unit load along the line of action at the contact point
(load angle gamma to the normal of the centre line) the section at axial coordinate X
carries the moment M = cos(gamma) |X - X_c| - sin(gamma) (h_c - e_c)  (Eq. 10), and

    1/k_b = int 12 M^2 / (E B t^3) dX,  1/k_s = int 1.2 cos^2(gamma) / (G B t) dX,
    1/k_a = int sin^2(gamma) / (E B t) dX                               (Eqs. 9, 11-13)

with t = 2h - e_contact - e_back the worn section thickness [m] (the paper's h_alpha) and
h_c - e_c the worn half thickness at the contact.  The involute part is integrated in the
profile pressure angle alpha by Gauss-Legendre quadrature; its geometry, which wear does not
change, is :func:`taichi_wear.stiffness.tooth.beam_sections`, shared with the kernels.
"""

from __future__ import annotations

import numpy as np

from ..deviation import deviation_at
from ..layouts import BeamContact as BC, BeamSection as BS, Compliance, ToothParam as TP
from . import sainsot
from .tooth import beam_sections

TERMS = tuple(term.name.lower() for term in Compliance)  # bending, shear, axial, fillet


def tooth_compliances(par, roll_m, wear_m, flank_grid, contact_flank, back_flank,
                      youngs_modulus_Pa, shear_modulus_Pa, face_width_m, nodes, weights):
    """Bending, shear, axial and fillet-foundation compliance [m/N] of one tooth.

    par: tooth constants [ToothParam] (:func:`tooth_parameters`); roll_m [n_s]: roll distance
    of the contact on this tooth; wear_m [B, 4, n_prof]; flank_grid [4, FlankGrid];
    back_flank = -1 for none.  Returns [B, n_s, Compliance].
    """
    E, G, B = youngs_modulus_Pa, shear_modulus_Pa, face_width_m
    internal = par[TP.INTERNAL] > 0.5

    def wear(flank, rho):
        if flank < 0:
            return np.zeros(wear_m.shape[:1] + rho.shape[1:])
        return deviation_at(wear_m[:, flank], flank_grid[flank], rho)

    contact, sec = beam_sections(par, roll_m, nodes, weights)  # wear-independent geometry
    Xc, cg, sg = contact[None, :, BC.XC], contact[None, :, BC.COS_G], contact[None, :, BC.SIN_G]
    rc = np.asarray(roll_m, dtype=float)[None, :]  # [1, n_s]
    lever = contact[None, :, BC.HC] - wear(contact_flank, rc)  # worn half thickness at the contact [B, n_s]
    X, rho, wq = sec[None, ..., BS.X], sec[None, ..., BS.ROLL], sec[None, ..., BS.WEIGHT]
    t = 2 * sec[None, ..., BS.H] - wear(contact_flank, rho) - wear(back_flank, rho)  # [B, n_s, nq]
    arm = (X - Xc[..., None]) if internal else (Xc[..., None] - X)
    M = cg[..., None] * arm - sg[..., None] * lever[..., None]
    dx_t = np.sum(wq / t, axis=-1)  # int dX / t, shared by shear and axial
    out = np.zeros(wear_m.shape[:1] + rc.shape[1:] + (Compliance.size(),))
    out[..., Compliance.BENDING] = np.sum(12 * M**2 / (E * B * t**3) * wq, axis=-1)
    out[..., Compliance.SHEAR] = 1.2 * cg**2 / (G * B) * dx_t
    out[..., Compliance.AXIAL] = sg**2 / (E * B) * dx_t

    if par[TP.ROOT_LEN] > 0:  # straight part between root and base circle (Eqs. 11-13, 2nd integrals)
        x = par[TP.X_ROOT] + par[TP.ROOT_LEN] * nodes  # [nq]
        t0 = 2 * par[TP.ROOT_HALF]
        M0 = cg[..., None] * (Xc[..., None] - x) - sg[..., None] * lever[..., None]
        w0 = par[TP.ROOT_LEN] * weights
        out[..., Compliance.BENDING] += np.sum(12 * M0**2 / (E * B * t0**3) * w0, axis=-1)
        out[..., Compliance.SHEAR] += 1.2 * cg**2 / (G * B * t0) * par[TP.ROOT_LEN]
        out[..., Compliance.AXIAL] += sg**2 / (E * B * t0) * par[TP.ROOT_LEN]

    if par[TP.HAS_FILLET] > 0.5:
        u_f = Xc - lever * contact[None, :, BC.TAN_G] - par[TP.RF]
        lmpq = par[[TP.FL, TP.FM, TP.FP, TP.FQ]]  # Sainsot L*, M*, P*, Q*
        out[..., Compliance.FILLET] = sainsot.compliance_m_per_N(u_f, par[TP.SF], cg, contact[None, :, BC.TAN_G],
                                                                 lmpq, E, B)
    return out
