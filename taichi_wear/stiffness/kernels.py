"""Taichi kernels of the potential-energy tooth compliances.

The same equations as :mod:`taichi_wear.stiffness.reference` (paper Eqs. 9-15; see there
for the derivation), one thread per (sample, contact position), float64.  The beam geometry
and quadrature (:func:`taichi_wear.stiffness.tooth.beam_sections`) are computed once on the
host and shared by the batch; the kernel does only what wear changes (worn thickness, worn
lever arm, the sums): 4x faster than evaluating the trigonometry per sample.
"""

from ..backend import ti
from ..deviation.kernels import func_deviation_at
from .tooth import (C_COS_G, C_HC, C_SIN_G, C_TAN_G, C_XC, P_FL, P_FM, P_FP, P_FQ, P_HAS_FILLET,
                    P_INTERNAL, P_RF, P_ROOT_HALF, P_ROOT_LEN, P_SF, P_X_ROOT, S_H, S_ROLL, S_WEIGHT, S_X)

f64 = ti.f64


@ti.kernel
def kernel_tooth_compliances(
    par: ti.types.ndarray(dtype=f64, ndim=2),      # [n_teeth, N_PARAMS]
    contact: ti.types.ndarray(dtype=f64, ndim=3),  # [n_s, n_teeth, N_CONTACT] (tooth.beam_sections)
    section: ti.types.ndarray(dtype=f64, ndim=4),  # [n_s, n_teeth, nq, N_SECTION]
    roll: ti.types.ndarray(dtype=f64, ndim=2),     # [n_s, n_teeth] contact roll on each tooth (m)
    flanks: ti.types.ndarray(dtype=ti.i32, ndim=2),  # [n_teeth, 2] contact and back flank (-1: none)
    wear: ti.types.ndarray(dtype=f64, ndim=3),     # [B, 4, n_prof] flank wear (m)
    grid: ti.types.ndarray(dtype=f64, ndim=2),     # [4, FlankGrid] wear grid of each flank
    nodes: ti.types.ndarray(dtype=f64, ndim=1),    # Gauss-Legendre on [0, 1]
    weights: ti.types.ndarray(dtype=f64, ndim=1),
    E: f64, G: f64, B: f64,
    out: ti.types.ndarray(dtype=f64, ndim=4),      # [B, n_s, n_teeth, 4] compliance (m/N)
):
    """The wear-dependent part only: the beam geometry comes precomputed (``contact``,
    ``section``), so each (sample, contact) does lookups and sums, no trigonometry."""
    n_b, n_s, n_t = out.shape[0], out.shape[1], out.shape[2]
    nq = nodes.shape[0]
    for b, s in ti.ndrange(n_b, n_s):
        for k in range(n_t):
            internal = par[k, P_INTERNAL] > 0.5
            cf = flanks[k, 0]
            bf = flanks[k, 1]
            xc = contact[s, k, C_XC]
            cg = contact[s, k, C_COS_G]
            sg = contact[s, k, C_SIN_G]
            lever = contact[s, k, C_HC] - func_deviation_at(wear, grid, b, cf, roll[s, k])  # worn half thickness
            sb = 0.0  # int M^2 / t^3 dX
            st = 0.0  # int 1 / t dX
            for q in range(nq):
                x = section[s, k, q, S_X]
                rho = section[s, k, q, S_ROLL]
                t = 2.0 * section[s, k, q, S_H] - func_deviation_at(wear, grid, b, cf, rho) \
                    - func_deviation_at(wear, grid, b, bf, rho)
                arm = xc - x
                if internal:
                    arm = x - xc
                m = cg * arm - sg * lever
                inv_t = 1.0 / t
                w_t = section[s, k, q, S_WEIGHT] * inv_t
                sb += m * m * w_t * inv_t * inv_t
                st += w_t
            cb = 12.0 / (E * B) * sb
            cs = 1.2 * cg * cg / (G * B) * st
            ca = sg * sg / (E * B) * st
            root_len = par[k, P_ROOT_LEN]
            if root_len > 0.0:  # straight part between root and base circle
                t0 = 2.0 * par[k, P_ROOT_HALF]
                for q in range(nq):
                    x = par[k, P_X_ROOT] + root_len * nodes[q]
                    m = cg * (xc - x) - sg * lever
                    cb += 12.0 * m * m / (E * B * t0 * t0 * t0) * (root_len * weights[q])
                cs += 1.2 * cg * cg / (G * B * t0) * root_len
                ca += sg * sg / (E * B * t0) * root_len
            cfil = 0.0
            if par[k, P_HAS_FILLET] > 0.5:  # Sainsot et al. (2004), Eq. 15
                tg = contact[s, k, C_TAN_G]
                r = (xc - lever * tg - par[k, P_RF]) / par[k, P_SF]
                cfil = cg * cg / (E * B) * (par[k, P_FL] * r * r + par[k, P_FM] * r
                                            + par[k, P_FP] * (1.0 + par[k, P_FQ] * tg * tg))
            out[b, s, k, 0] = cb
            out[b, s, k, 1] = cs
            out[b, s, k, 2] = ca
            out[b, s, k, 3] = cfil
