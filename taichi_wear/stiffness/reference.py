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
from . import sainsot
from .tooth import (C_COS_G, C_HC, C_SIN_G, C_TAN_G, C_XC, P_FL, P_FQ, P_HAS_FILLET, P_INTERNAL,
                    P_RF, P_ROOT_HALF, P_ROOT_LEN, P_SF, P_X_ROOT, S_H, S_ROLL, S_WEIGHT, S_X,
                    beam_sections)

TERMS = ("bending", "shear", "axial", "fillet")


def tooth_compliances(par, roll_m, wear_m, flank_grid, contact_flank, back_flank,
                      youngs_modulus_Pa, shear_modulus_Pa, face_width_m, nodes, weights):
    """Bending, shear, axial and fillet-foundation compliance [m/N] of one tooth.

    par: tooth constants (:func:`tooth_parameters`); roll_m [n_s]: roll distance of the
    contact on this tooth; wear_m [B, 4, n_prof]; flank_grid [4, FlankGrid];
    back_flank = -1 for none.  Returns [B, n_s, 4].
    """
    E, G, B = youngs_modulus_Pa, shear_modulus_Pa, face_width_m
    internal = par[P_INTERNAL] > 0.5

    def wear(flank, rho):
        if flank < 0:
            return np.zeros(wear_m.shape[:1] + rho.shape[1:])
        return deviation_at(wear_m[:, flank], flank_grid[flank], rho)

    contact, sec = beam_sections(par, roll_m, nodes, weights)  # wear-independent geometry
    Xc, cg, sg = contact[None, :, C_XC], contact[None, :, C_COS_G], contact[None, :, C_SIN_G]
    rc = np.asarray(roll_m, dtype=float)[None, :]  # [1, n_s]
    lever = contact[None, :, C_HC] - wear(contact_flank, rc)  # worn half thickness at the contact [B, n_s]
    X, rho, wq = sec[None, ..., S_X], sec[None, ..., S_ROLL], sec[None, ..., S_WEIGHT]
    t = 2 * sec[None, ..., S_H] - wear(contact_flank, rho) - wear(back_flank, rho)  # [B, n_s, nq]
    arm = (X - Xc[..., None]) if internal else (Xc[..., None] - X)
    M = cg[..., None] * arm - sg[..., None] * lever[..., None]
    dx_t = np.sum(wq / t, axis=-1)  # int dX / t, shared by shear and axial
    out = np.zeros(wear_m.shape[:1] + rc.shape[1:] + (4,))
    out[..., 0] = np.sum(12 * M**2 / (E * B * t**3) * wq, axis=-1)
    out[..., 1] = 1.2 * cg**2 / (G * B) * dx_t
    out[..., 2] = sg**2 / (E * B) * dx_t

    if par[P_ROOT_LEN] > 0:  # straight part between root and base circle (Eqs. 11-13, 2nd integrals)
        x = par[P_X_ROOT] + par[P_ROOT_LEN] * nodes  # [nq]
        t0 = 2 * par[P_ROOT_HALF]
        M0 = cg[..., None] * (Xc[..., None] - x) - sg[..., None] * lever[..., None]
        w0 = par[P_ROOT_LEN] * weights
        out[..., 0] += np.sum(12 * M0**2 / (E * B * t0**3) * w0, axis=-1)
        out[..., 1] += 1.2 * cg**2 / (G * B * t0) * par[P_ROOT_LEN]
        out[..., 2] += sg**2 / (E * B * t0) * par[P_ROOT_LEN]

    if par[P_HAS_FILLET] > 0.5:
        u_f = Xc - lever * contact[None, :, C_TAN_G] - par[P_RF]
        out[..., 3] = sainsot.compliance_m_per_N(u_f, par[P_SF], cg, contact[None, :, C_TAN_G],
                                                 par[P_FL:P_FQ + 1], E, B)
    return out
