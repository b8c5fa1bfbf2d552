"""Taichi kernels of the potential-energy tooth compliances.

The same equations as :mod:`taichi_wear.stiffness.reference` (paper Eqs. 9-15; see there
for the derivation), one thread per (sample, contact position), float64.  The beam geometry
and quadrature (:func:`taichi_wear.stiffness.tooth.beam_sections`) are computed once on the
host and shared by the batch; the kernel does only what wear changes (worn thickness, worn
lever arm, the sums): 4x faster than evaluating the trigonometry per sample.
"""

from ..backend import ti
from ..deviation.kernels import func_deviation_at
from ..layouts import BeamContact as BC, BeamSection as BS, Compliance, ToothFlanks as TF, ToothParam as TP

f64 = ti.f64


@ti.kernel
def kernel_tooth_compliances(
    par: ti.types.ndarray(dtype=f64, ndim=2),      # [n_teeth, ToothParam]
    contact: ti.types.ndarray(dtype=f64, ndim=3),  # [n_s, n_teeth, BeamContact] (tooth.beam_sections)
    section: ti.types.ndarray(dtype=f64, ndim=4),  # [n_s, n_teeth, nq, BeamSection]
    roll: ti.types.ndarray(dtype=f64, ndim=2),     # [n_s, n_teeth] contact roll on each tooth (m)
    flanks: ti.types.ndarray(dtype=ti.i32, ndim=2),  # [n_teeth, ToothFlanks] contact and back flank (-1: none)
    wear: ti.types.ndarray(dtype=f64, ndim=3),     # [B, 4, n_prof] flank wear (m)
    grid: ti.types.ndarray(dtype=f64, ndim=2),     # [4, FlankGrid] wear grid of each flank
    nodes: ti.types.ndarray(dtype=f64, ndim=1),    # Gauss-Legendre on [0, 1]
    weights: ti.types.ndarray(dtype=f64, ndim=1),
    E: f64, G: f64, B: f64,
    out: ti.types.ndarray(dtype=f64, ndim=4),      # [B, n_s, n_teeth, Compliance] (m/N)
):
    """The wear-dependent part only: the beam geometry comes precomputed (``contact``,
    ``section``), so each (sample, contact) does lookups and sums, no trigonometry."""
    n_b, n_s, n_t = out.shape[0], out.shape[1], out.shape[2]
    nq = nodes.shape[0]
    for b, s in ti.ndrange(n_b, n_s):
        for k in range(n_t):
            internal = par[k, TP.INTERNAL] > 0.5
            cf = flanks[k, TF.CONTACT]
            bf = flanks[k, TF.BACK]
            xc = contact[s, k, BC.XC]
            cg = contact[s, k, BC.COS_G]
            sg = contact[s, k, BC.SIN_G]
            lever = contact[s, k, BC.HC] - func_deviation_at(wear, grid, b, cf, roll[s, k])  # worn half thickness
            sb = 0.0  # int M^2 / t^3 dX
            st = 0.0  # int 1 / t dX
            for q in range(nq):
                x = section[s, k, q, BS.X]
                rho = section[s, k, q, BS.ROLL]
                t = 2.0 * section[s, k, q, BS.H] - func_deviation_at(wear, grid, b, cf, rho) \
                    - func_deviation_at(wear, grid, b, bf, rho)
                arm = xc - x
                if internal:
                    arm = x - xc
                m = cg * arm - sg * lever
                inv_t = 1.0 / t
                w_t = section[s, k, q, BS.WEIGHT] * inv_t
                sb += m * m * w_t * inv_t * inv_t
                st += w_t
            cb = 12.0 / (E * B) * sb
            cs = 1.2 * cg * cg / (G * B) * st
            ca = sg * sg / (E * B) * st
            root_len = par[k, TP.ROOT_LEN]
            if root_len > 0.0:  # straight part between root and base circle
                t0 = 2.0 * par[k, TP.ROOT_HALF]
                for q in range(nq):
                    x = par[k, TP.X_ROOT] + root_len * nodes[q]
                    m = cg * (xc - x) - sg * lever
                    cb += 12.0 * m * m / (E * B * t0 * t0 * t0) * (root_len * weights[q])
                cs += 1.2 * cg * cg / (G * B * t0) * root_len
                ca += sg * sg / (E * B * t0) * root_len
            cfil = 0.0
            if par[k, TP.HAS_FILLET] > 0.5:  # Sainsot et al. (2004), Eq. 15
                tg = contact[s, k, BC.TAN_G]
                r = (xc - lever * tg - par[k, TP.RF]) / par[k, TP.SF]
                cfil = cg * cg / (E * B) * (par[k, TP.FL] * r * r + par[k, TP.FM] * r
                                            + par[k, TP.FP] * (1.0 + par[k, TP.FQ] * tg * tg))
            out[b, s, k, Compliance.BENDING] = cb
            out[b, s, k, Compliance.SHEAR] = cs
            out[b, s, k, Compliance.AXIAL] = ca
            out[b, s, k, Compliance.FILLET] = cfil
