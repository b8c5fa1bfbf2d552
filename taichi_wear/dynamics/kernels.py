"""RK4 integration of a whole batch of planetary models in one Taichi kernel.

One thread per sample integrates the whole time interval (engineering notes: per-step
launches would cost more than the arithmetic); the state lives in local vectors unrolled
for the number of planets and pair slots (template arguments, so each compiles once).  The
equations are those of :mod:`taichi_wear.dynamics.reference` (the NumPy batch version the
tests hold this kernel to):

    M qdd = f_ext - K_b q - C_b qd - sum_m F_m J_m + sum_m,i f_mi G_mi          (Eqs. 1-4)

with pair loads F_mi = max(0, k_mi(t) max(0, delta_m - e_mi) + c_m deltad_m k_mi / K_act)
(Eq. 20 with Eq. 16 damping shared in proportion to stiffness), friction
f_mi = -mu F_mi tanh(v_slide / v0) along the common tangent (Sec. 2.1), v_slide = G_mi .
(qd + qd_nominal), rho_mi(t) the nominal contact roll of pair slot i.

What makes it fast on a CPU (each measured with ``taichi-wear bench``): the contact states
are selects, not branches; the pair stiffness is looked up twice per step, not four times
(``contacts``); products with the structural zeros of the mesh rows are left out at compile
time; the samples are spread over at least 512 iterations per thread, Taichi's smallest
CPU block, so that a batch of 64 uses every core; and Taichi's fast_math (``backend``) lets
the optimisers simplify floating-point expressions within a sample (1.8x).
"""

import functools

import numpy as np

from ..backend import ti
from ..stiffness.kernels import func_flank_wear
from ..wear.archard import hertz_half_width_m, hertz_peak_pressure_Pa

# per-sample parameters
P_TORQUE, P_SPEED, P_MU, P_INV_V0, P_C_SP, P_C_RP = range(6)  # P_INV_V0: 1 / v0 [s/m]
N_PAR = 6
# mesh_info columns (per mesh type sp / rp); M_TABD holds 1 / (table spacing) [1/m]
M_START, M_END, M_PITCH, M_SLOTS, M_TAB0, M_TABD, M_INV_PITCH = range(7)
# geometry scalars
G_RS, G_RR, G_RC, G_RP, G_RATIO, G_KP, G_CP = range(7)
N_STATS = 4  # sum, sum of squares, min, max
N_HARM = 5
# energy integrals
E_IN, E_OUT, E_FRIC, E_DAMP = range(4)
# Hertz contact constants of the wear integrals (``hertz_constants``)
W_L_SP, W_L_RP, W_HALF_WIDTH, W_PEAK = range(4)


def hertz_constants(effective_modulus_Pa: float, face_width_m: float, line_sp_m: float, line_rp_m: float):
    """[4]: lengths of the lines of action (m) and the coefficients of the Hertz line contact
    of :mod:`taichi_wear.wear.archard` (paper Eq. 18) for the kernel: half-width
    a = sqrt(W_HALF_WIDTH F R), W_HALF_WIDTH [m/N] the square of a at unit F and R; peak
    pressure p0 = W_PEAK F / a, W_PEAK [1/m] the p0 at unit F and a."""
    return [line_sp_m, line_rp_m, float(hertz_half_width_m(1.0, 1.0, face_width_m, effective_modulus_Pa)) ** 2,
            float(hertz_peak_pressure_Pa(1.0, 1.0, face_width_m))]


def kernel_flank_grid(grid):
    """[4, 3]: first roll, spacing (m) and inverse spacing (1/m) of each flank's wear grid
    (``stiffness.tvms.flank_grid`` plus the reciprocal the kernels use)."""
    grid = np.asarray(grid, dtype=float)
    return np.ascontiguousarray(np.column_stack([grid[:, :2], 1.0 / grid[:, 1]]))


def n_channels(n_planets: int) -> int:
    return 6 * n_planets + 3


def n_diag(n_planets: int, wear: bool, slots: int) -> int:
    """Rows of the RHS diagnostics: mesh force, deflection, stiffness (2N each), friction and
    damping power, and with ``wear`` roll, load and sliding speed of every pair slot."""
    return 6 * n_planets + 2 + (6 * n_planets * slots if wear else 0)


def n_record(n_planets: int, wear: bool, slots: int) -> int:
    """Rows of one recorded instant: channels, 4 powers, pair contacts with ``wear``."""
    return n_channels(n_planets) + 4 + (6 * n_planets * slots if wear else 0)


def channel_names(n_planets: int) -> list[str]:
    N = range(n_planets)
    return ([f"force_sp_{n}_N" for n in N] + [f"force_rp_{n}_N" for n in N]
            + [f"dte_sp_{n}_m" for n in N] + [f"dte_rp_{n}_m" for n in N]
            + ["sun_velocity_x_m_per_s", "sun_velocity_y_m_per_s", "gear_ratio"]
            + [f"load_sharing_dynamic_{n}" for n in N] + [f"load_sharing_static_{n}" for n in N])


# structure of the mesh rows over (central member x, y, u, planet x, y, u): the sliding rows
# G0, G1 vanish at these entries whatever the geometry, and the nominal velocity is a rotation;
# the products are skipped at compile time (0.0 * x cannot be folded under strict IEEE rules)
G0_NZ = (0, 1, 3, 4, 5)
G1_NZ = (2, 5)
ROT = (2, 5)
# geometry scalars of the mesh rows (see PlanetaryModel.mesh_rows)
R_SA_SP, R_CA_SP, R_SA_RP, R_CA_RP, R_L_SP_RP, R_L_RP_RP, R_INV_RS, R_INV_RR, R_INV_RP = range(9)


@functools.lru_cache(maxsize=None)
def integrator(real_name: str = "f64"):
    """The RK4 kernel for float type ``real_name`` ('f64' or 'f32')."""
    real = ti.f64 if real_name == "f64" else ti.f32
    arr = lambda nd: ti.types.ndarray(dtype=real, ndim=nd)  # noqa: E731

    @ti.func
    def table(tab: ti.template(), b, mt, rho, x0, inv_dx):
        """Linear interpolation of pair stiffness and profile error at roll rho (>= x0)."""
        n = tab.shape[2]
        idx = (rho - x0) * inv_dx
        i0 = ti.min(int(idx), n - 2)  # rho >= x0: truncation is the floor
        f = ti.min(idx - i0, 1.0)
        k = (1.0 - f) * tab[b, mt, i0, 0] + f * tab[b, mt, i0 + 1, 0]
        e = (1.0 - f) * tab[b, mt, i0, 1] + f * tab[b, mt, i0 + 1, 1]
        return k, e

    @ti.func
    def mesh_rows(internal: ti.template(), c, s, rg: ti.template()):
        """Compression row J and sliding rows G0, G1 of one mesh, the closed form of
        PlanetaryModel.mesh_rows with (c, s) = cos, sin of psi_n -/+ alpha; the structural
        zeros are compile-time constants."""
        J = ti.Vector.zero(real, 6)
        G0 = ti.Vector.zero(real, 6)
        G1 = ti.Vector.zero(real, 6)
        if ti.static(not internal):
            J = ti.Vector([-s, c, 1.0, -rg[R_SA_SP], -rg[R_CA_SP], 1.0], real)
            G0 = ti.Vector([c, s, 0.0, -rg[R_CA_SP], rg[R_SA_SP], -rg[R_L_SP_RP]], real)
            G1 = ti.Vector([0.0, 0.0, -rg[R_INV_RS], 0.0, 0.0, rg[R_INV_RP]], real)
        else:
            J = ti.Vector([-s, c, 1.0, rg[R_SA_RP], -rg[R_CA_RP], -1.0], real)
            G0 = ti.Vector([c, s, 0.0, -rg[R_CA_RP], -rg[R_SA_RP], rg[R_L_RP_RP]], real)
            G1 = ti.Vector([0.0, 0.0, rg[R_INV_RR], 0.0, 0.0, -rg[R_INV_RP]], real)
        return J, G0, G1

    @ti.func
    def planet_bearing_deflection(x, p: ti.template(), c, s):
        """Radial and tangential deflection [m] (or its rate, for x = velocities) of the
        bearing of the planet whose DOF start at p, between the carrier (x[6:9]) and the
        planet, planet angle psi with (c, s) = cos, sin psi (Lin & Parker 1999)."""
        return x[6] * c + x[7] * s - x[p], -x[6] * s + x[7] * c - x[p + 1] + x[8]

    @ti.func
    def contacts(N: ti.template(), S: ti.template(), b, t, roll_speed, minfo, xi0, tab: ti.template()):
        """Nominal roll rho [m], stiffness k [N/m] (zero out of contact) and profile error e [m]
        of the S pair slots of every mesh at time t [s], each [2N, S].  They depend on time
        only, so one evaluation serves the two midpoint stages of a step and the end of a step
        serves the start of the next (2 per step instead of 4)."""
        rho = ti.Matrix.zero(real, 2 * N, S)
        kk = ti.Matrix.zero(real, 2 * N, S)
        ee = ti.Matrix.zero(real, 2 * N, S)
        for m in ti.static(range(2 * N)):
            mt = ti.static(0 if m < N else 1)
            pitch = minfo[mt, M_PITCH]
            pos = xi0[m] + roll_speed * t
            pos = pos - ti.floor(pos * minfo[mt, M_INV_PITCH]) * pitch  # within one base pitch
            for i in ti.static(range(S)):
                rho[m, i] = minfo[mt, M_START] + pos + i * pitch  # slot i one pitch behind slot i - 1
                if i < minfo[mt, M_SLOTS] and rho[m, i] <= minfo[mt, M_END]:
                    kk[m, i], ee[m, i] = table(tab, b, mt, rho[m, i], minfo[mt, M_TAB0], minfo[mt, M_TABD])
        return rho, kk, ee

    @ti.func
    def rhs(N: ti.template(), S: ti.template(), wear: ti.template(), q, v, rho, kk, ee, pl, mcs, rg, minv,
            kb, cb, geo, vnom):
        """Accelerations and diagnostics at the contacts (rho, kk, ee) of ``contacts``;
        every argument is a local copy."""
        ndof = ti.static(3 * (N + 3))
        Q = ti.Vector.zero(real, ndof)
        diag = ti.Vector.zero(real, ti.static(n_diag(N, wear, S)))
        # input torque on the sun (u = r_bs theta)
        Q[2] += pl[P_TORQUE] / geo[G_RS]
        # bearings of sun, ring, carrier to ground
        for j in ti.static(range(9)):
            Q[j] -= kb[j] * q[j] + cb[j] * v[j]
        # planet bearings on the carrier (Lin & Parker 1999)
        kp = geo[G_KP]
        cp = geo[G_CP]
        for n in ti.static(range(N)):
            p = ti.static(9 + 3 * n)
            c = mcs[2 * N + n, 0]
            s = mcs[2 * N + n, 1]
            dz, de = planet_bearing_deflection(q, p, c, s)
            vz, ve = planet_bearing_deflection(v, p, c, s)
            fz = kp * dz + cp * vz
            fe = kp * de + cp * ve
            Q[p] += fz
            Q[p + 1] += fe
            Q[6] -= fz * c - fe * s
            Q[7] -= fz * s + fe * c
            Q[8] -= fe
        # meshes
        mu = pl[P_MU]
        inv_v0 = pl[P_INV_V0]
        p_fric = 0.0
        p_damp = 0.0
        for m in ti.static(range(2 * N)):
            mt = ti.static(0 if m < N else 1)
            # DOF of the central member (sun 0..2 or ring 3..5) and of the planet
            dofs = ti.static([(0 if m < N else 3) + j for j in range(3)]
                             + [9 + 3 * (m % N) + j for j in range(3)])
            J, G0, G1 = mesh_rows(ti.static(m >= N), mcs[m, 0], mcs[m, 1], rg)
            delta = 0.0
            ddelta = 0.0
            g0v = 0.0
            g1v = 0.0
            for j in ti.static(range(6)):
                delta += J[j] * q[dofs[j]]
                ddelta += J[j] * v[dofs[j]]
                vt = v[dofs[j]]
                if ti.static(j in ROT):
                    vt += vnom[dofs[j]]  # sliding includes the nominal rotation
                if ti.static(j in G0_NZ):
                    g0v += G0[j] * vt
                if ti.static(j in G1_NZ):
                    g1v += G1[j] * vt
            k_act = 0.0
            k_geo = 0.0
            for i in ti.static(range(S)):
                k_geo += kk[m, i]
                k_act += ti.select(delta > ee[m, i], kk[m, i], 0.0)
            F = 0.0
            fr_sum = 0.0
            fr_rho = 0.0
            # branch-free: every slot is evaluated and the loads of pairs out of contact are
            # zero (selects), which the CPU runs faster than unpredictable contact branches
            damp_per_k = pl[P_C_SP + mt] * ddelta / ti.select(k_act > 0.0, k_act, 1.0)
            for i in ti.static(range(S)):
                active = (kk[m, i] > 0.0) & (delta > ee[m, i])  # pair in contact (Eq. 20)
                fe_ = kk[m, i] * (delta - ee[m, i])
                fi = ti.select(active, ti.max(fe_ + damp_per_k * kk[m, i], 0.0), 0.0)
                F += fi
                p_damp += ti.select(active, (fi - fe_) * ddelta, 0.0)
                vs = g0v + rho[m, i] * g1v  # sliding velocity of this pair
                x = vs * inv_v0
                fr = -mu * fi * x / ti.sqrt(1.0 + x * x)
                p_fric -= fr * vs
                fr_sum += fr
                fr_rho += fr * rho[m, i]
                if ti.static(wear):
                    diag[6 * N + 2 + 3 * (S * m + i)] = rho[m, i]
                    diag[6 * N + 3 + 3 * (S * m + i)] = fi
                    diag[6 * N + 4 + 3 * (S * m + i)] = vs
            for j in ti.static(range(6)):
                if ti.static(j in G1_NZ):
                    Q[dofs[j]] += fr_sum * G0[j] + fr_rho * G1[j] - F * J[j]
                elif ti.static(j in G0_NZ):
                    Q[dofs[j]] += fr_sum * G0[j] - F * J[j]
                else:
                    Q[dofs[j]] -= F * J[j]
            diag[m] = F
            diag[2 * N + m] = delta
            diag[4 * N + m] = k_geo
        diag[6 * N] = p_fric
        diag[6 * N + 1] = p_damp
        acc = ti.Vector.zero(real, ndof)
        for j in ti.static(range(ndof)):
            acc[j] = Q[j] * minv[j]
        return acc, diag

    @ti.func
    def record_values(N: ti.template(), S: ti.template(), wear: ti.template(), q, v, diag, pl, w_s, w_c,
                      geo, kb, cb, mcs):
        """One recorded instant: the output channels (``channel_names``), the powers of the
        energy balance (W) and, with ``wear``, the contact of every pair slot (roll, load,
        sliding speed)."""
        nch = ti.static(6 * N + 3)
        rec = ti.Vector.zero(real, ti.static(n_record(N, wear, S)))
        fsum = 0.0
        ksum = 0.0
        for n in ti.static(range(N)):
            fsum += diag[n]
            ksum += diag[4 * N + n]
        for m in ti.static(range(2 * N)):
            rec[m] = diag[m]
            rec[2 * N + m] = diag[2 * N + m]
        rec[4 * N] = v[0]
        rec[4 * N + 1] = v[1]
        rec[4 * N + 2] = (w_s + v[2] / geo[G_RS]) / (w_c + v[8] / geo[G_RC])
        for n in ti.static(range(N)):
            rec[4 * N + 3 + n] = diag[n] / fsum
            rec[5 * N + 3 + n] = diag[4 * N + n] / ksum
        # power balance (fixed frame): in, out (carrier load), losses
        t_load = -geo[G_RC] * (kb[8] * q[8] + cb[8] * v[8])
        rec[nch + E_IN] = pl[P_TORQUE] * (w_s + v[2] / geo[G_RS])
        rec[nch + E_OUT] = -t_load * (w_c + v[8] / geo[G_RC])
        rec[nch + E_FRIC] = diag[6 * N]
        p_bear = 0.0
        for j in ti.static(range(9)):
            p_bear += cb[j] * v[j] * v[j]
        for n in ti.static(range(N)):
            p = ti.static(9 + 3 * n)
            vz, ve = planet_bearing_deflection(v, p, mcs[2 * N + n, 0], mcs[2 * N + n, 1])
            p_bear += geo[G_CP] * (vz * vz + ve * ve)
        rec[nch + E_DAMP] = diag[6 * N + 1] + p_bear
        if ti.static(wear):
            for m in ti.static(range(2 * N)):  # nested: static loops of <= 32 entries compile faster
                for k in ti.static(range(3 * S * m, 3 * S * (m + 1))):
                    rec[nch + 4 + k] = diag[6 * N + 2 + k]
        return rec

    @ti.func
    def half_disc_strip(u1, u2):
        """int_u1^u2 sqrt(1 - x^2) dx for -1 <= u1 <= u2 <= 1, with one arcsine:
        asin u2 - asin u1 = asin(u2 c1 - u1 c2), c = sqrt(1 - u^2), which holds when
        u1 u2 >= 0 or u1^2 + u2^2 <= 1 (always, for a time step short against the contact
        zone; two arcsines otherwise).  The difference form also avoids the cancellation
        of two nearly equal areas."""
        c1 = ti.sqrt(ti.max(1.0 - u1 * u1, 0.0))
        c2 = ti.sqrt(ti.max(1.0 - u2 * u2, 0.0))
        d_asin = 0.0
        if u1 * u2 >= 0.0 or u1 * u1 + u2 * u2 <= 1.0:
            d_asin = ti.asin(ti.min(ti.max(u2 * c1 - u1 * c2, -1.0), 1.0))
        else:
            d_asin = ti.asin(u2) - ti.asin(u1)
        return 0.5 * (u2 * c2 - u1 * c1 + d_asin)

    @ti.func
    def accumulate_flank(wgrid: ti.template(), wacc: ti.template(), b, flank,
                         rho_g, r_b, a, p0, vs_abs, half_step, inv_v):
        """Add one time step of a contact of half-width a [m] and peak pressure p0 [Pa],
        centred at roll rho_g [m] of ``flank`` and moving along it at V = 1 / inv_v [m/s],
        to every flank grid point it covers (improved Archard model, paper Sec. 2.3, Fig. 4).

        Over the step [t - dt/2, t + dt/2] (half_step = V dt / 2) the centre moves
        linearly, so each point's normalised position u in the Hertz zone sweeps [u1, u2] and the
        integrals are exact: time in contact (u2 - u1) h / V, passes (u2 - u1) / 2,
        int p dt = p0 (A(u2) - A(u1)) h / V with A the area under sqrt(1 - u^2),
        h = a r_b / rho_j the half-width in roll distance at the point (ds = rho / r_b drho).
        Per point: int p dt, int dt, int |v_slide| dt, passes, p0 x passes,
        int p |v_slide| dt.  Each sample belongs to one thread: the sums are plain loads and
        stores (``+=`` on a global would be an atomic, a locked compare-and-swap loop).
        One division per point: the rest are products with reciprocals (``wgrid`` [4, 3]
        holds 1 / spacing, ``kernel_flank_grid``)."""
        n = wacc.shape[2]
        x0 = wgrid[flank, 0]
        inv_dx = wgrid[flank, 2]
        a_rb = a * r_b
        inv_a_rb = 1.0 / a_rb
        h = a_rb / rho_g
        # candidate points (2 h covers the half-width at any point of the zone for h << rho)
        j_lo = ti.max(int(ti.ceil((rho_g - 2.0 * h - half_step - x0) * inv_dx)), 0)
        j_hi = ti.min(int(ti.floor((rho_g + 2.0 * h + half_step - x0) * inv_dx)), n - 1)
        for j in range(j_lo, j_hi + 1):
            x = x0 + j * wgrid[flank, 1]
            inv_hj = x * inv_a_rb  # 1 / half-width in roll at the point itself
            d = x - rho_g
            u1 = ti.max((d - half_step) * inv_hj, -1.0)
            u2 = ti.min((d + half_step) * inv_hj, 1.0)
            if u2 > u1:
                hj_v = a_rb / x * inv_v
                t_in = (u2 - u1) * hj_v
                p_dt = p0 * half_disc_strip(u1, u2) * hj_v
                passes = 0.5 * (u2 - u1)
                wacc[b, flank, j, 0] = wacc[b, flank, j, 0] + p_dt
                wacc[b, flank, j, 1] = wacc[b, flank, j, 1] + t_in
                wacc[b, flank, j, 2] = wacc[b, flank, j, 2] + vs_abs * t_in
                wacc[b, flank, j, 3] = wacc[b, flank, j, 3] + passes
                wacc[b, flank, j, 4] = wacc[b, flank, j, 4] + p0 * passes
                wacc[b, flank, j, 5] = wacc[b, flank, j, 5] + vs_abs * p_dt

    @ti.kernel
    def kernel_contact_history(hist: arr(2), flank: ti.template(), r_b: real, roll_speed: real, dt: real,
                               wgrid: arr(2), wacc: arr(4)):
        """Wear integrals of one flank from a contact history [n_t, 4]: centre roll (m),
        half-width (m), peak pressure (Pa), |v_slide| (m/s) at steps dt apart (sample 0);
        ``wgrid`` as ``kernel_flank_grid``."""
        for _ in range(1):
            for k in range(hist.shape[0]):
                accumulate_flank(wgrid, wacc, 0, flank, hist[k, 0], r_b, hist[k, 1], hist[k, 2], hist[k, 3],
                                 0.5 * roll_speed * dt, 1.0 / roll_speed)

    @ti.func
    def record(N: ti.template(), S: ti.template(), wear: ti.template(), b, r, rec, cs1, sn1, dt,
               stats: ti.template(), harm: ti.template(), energy: ti.template(), series: ti.template(),
               scratch: ti.template(), wprof: ti.template(), wgrid: ti.template(), wpar: ti.template(),
               wacc: ti.template(), geo, roll_speed):
        """Add recorded step ``r`` of sample ``b`` (``record_values`` ``rec``) to the
        statistics, the DTE Fourier sums (cos, sin of the mesh phase: cs1, sn1), the work
        integrals and, with ``wear``, the flank wear integrals."""
        nch = ti.static(6 * N + 3)
        for j in ti.static(range(nch)):
            x = rec[j]
            if r == 0:
                stats[b, j, 2] = x
                stats[b, j, 3] = x
            stats[b, j, 0] = stats[b, j, 0] + x
            stats[b, j, 1] = stats[b, j, 1] + x * x
            stats[b, j, 2] = ti.min(stats[b, j, 2], x)
            stats[b, j, 3] = ti.max(stats[b, j, 3], x)
            if r < series.shape[1]:
                series[b, r, j] = x
        cs = cs1
        sn = sn1
        for h in ti.static(range(N_HARM)):
            if h > 0:  # cos/sin of (h+1) ph by the angle-addition recurrence
                cn = cs * cs1 - sn * sn1
                sn = sn * cs1 + cs * sn1
                cs = cn
            harm[b, 0, h, 0] = harm[b, 0, h, 0] + rec[2 * N] * cs
            harm[b, 0, h, 1] = harm[b, 0, h, 1] + rec[2 * N] * sn
            harm[b, 1, h, 0] = harm[b, 1, h, 0] + rec[3 * N] * cs
            harm[b, 1, h, 1] = harm[b, 1, h, 1] + rec[3 * N] * sn
        for e in ti.static(range(4)):
            energy[b, e] = energy[b, e] + rec[nch + e] * dt
        if ti.static(wear):
            # through a per-sample row of global memory, so that one copy of the wear code
            # serves every pair slot (a loop over a local vector would be unrolled 6 N S times)
            for m in ti.static(range(2 * N)):
                for k in ti.static(range(3 * S * m, 3 * S * (m + 1))):
                    scratch[b, k] = rec[nch + 4 + k]
            half_step = 0.5 * roll_speed * dt
            inv_v = 1.0 / roll_speed
            for k in range(2 * N * S):  # pair slot k = S m + i of mesh m
                fi = scratch[b, 3 * k + 1]
                if fi > 0.0:
                    m = k // S
                    rho1 = scratch[b, 3 * k]
                    vs_abs = ti.abs(scratch[b, 3 * k + 2])
                    # gear 1: sun (flank 0, convex) or ring (flank 3, concave);
                    # gear 2: the planet's flank 1 or 2
                    f1, f2, sgn, line, r_b1 = 0, 1, 1.0, wpar[W_L_SP], geo[G_RS]
                    if m >= N:
                        f1, f2, sgn, line, r_b1 = 3, 2, -1.0, wpar[W_L_RP], geo[G_RR]
                    rho2 = sgn * (line - rho1)
                    r1 = rho1 - sgn * func_flank_wear(wprof, wgrid, b, f1, rho1)
                    r2 = rho2 - func_flank_wear(wprof, wgrid, b, f2, rho2)
                    R = r1 * r2 / (sgn * r2 + r1)  # Eq. 18, worn radii: 1/R = sgn/r1 + 1/r2
                    hw = ti.sqrt(wpar[W_HALF_WIDTH] * fi * R)  # Hertz half-width
                    p0 = wpar[W_PEAK] * fi / hw
                    accumulate_flank(wgrid, wacc, b, f1, rho1, r_b1, hw, p0, vs_abs, half_step, inv_v)
                    accumulate_flank(wgrid, wacc, b, f2, rho2, geo[G_RP], hw, p0, vs_abs, half_step, inv_v)

    @ti.kernel
    def kernel_rk4(
        N: ti.template(),
        S: ti.template(),                      # pair slots per mesh (most pairs in contact at once)
        wear: ti.template(),
        q_io: arr(2), v_io: arr(2),            # [B, ndof] state, updated in place
        par: arr(2),                           # [B, N_PAR]
        tab: arr(4),                           # [B, 2, n_tab, 2] pair stiffness (N/m), profile error (m)
        mcs: arr(2), rg: arr(1),               # [2N, 2] cos, sin of psi -/+ alpha; row scalars
        minv: arr(1), kb: arr(1), cb: arr(1), geo: arr(1),
        minfo: arr(2), xi0: arr(1), cpsi: arr(1), spsi: arr(1),
        t0: real, dt: real, n_steps: ti.i32, record_from: ti.i32, w_mesh: real,
        n_workers: ti.i32,                     # parallel iterations (see DynamicsProblem.run)
        stats: arr(3),                         # [B, n_ch, 4]
        harm: arr(4),                          # [B, 2, N_HARM, 2] DTE of planet 0 (sp, rp)
        energy: arr(2),                        # [B, 4] work integrals (J)
        series: arr(3),                        # [B, n_series, n_ch]; n_series 0 or >= recorded steps
        wprof: arr(3),                         # [B, 4, n_prof] flank wear (m), for worn radii
        wgrid: arr(2),                         # [4, 3] flank roll0, droll (m), 1/droll (kernel_flank_grid)
        wpar: arr(1),                          # [4] hertz_constants
        wacc: arr(4),                          # [B, 4, n_prof, 6] wear integrals (see accumulate_flank)
        scratch: arr(2),                       # [B, 6 N S] pair contacts of one instant (wear)
        todo: ti.types.ndarray(dtype=ti.i32, ndim=1),  # the samples to integrate (the others are left as they are)
    ):
        ndof = ti.static(3 * (N + 3))
        n_todo = todo.shape[0]
        # iteration w integrates samples todo[w n / W : (w + 1) n / W]: the work is spread
        # evenly over the W iterations whatever block size Taichi's CPU scheduler gives a
        # range-for (at least 512 iterations), so that small batches use every thread
        for w in range(n_workers):
            lo = ti.cast(ti.cast(w, ti.i64) * n_todo // n_workers, ti.i32)  # 64-bit product: no overflow
            hi = ti.cast(ti.cast(w + 1, ti.i64) * n_todo // n_workers, ti.i32)
            for k in range(lo, hi):
                b = todo[k]
                q = ti.Vector([q_io[b, j] for j in ti.static(range(ndof))], real)
                v = ti.Vector([v_io[b, j] for j in ti.static(range(ndof))], real)
                # local copies of the constants, read once per sample instead of every stage
                pl = ti.Vector([par[b, j] for j in ti.static(range(N_PAR))], real)
                mcs_l = ti.Matrix([[mcs[m, 0], mcs[m, 1]] for m in ti.static(range(2 * N))]
                                  + [[cpsi[n], spsi[n]] for n in ti.static(range(N))], real)  # + planet angles
                rg_l = ti.Vector([rg[j] for j in ti.static(range(9))], real)
                minv_l = ti.Vector([minv[j] for j in ti.static(range(ndof))], real)
                kb_l = ti.Vector([kb[j] for j in ti.static(range(9))], real)
                cb_l = ti.Vector([cb[j] for j in ti.static(range(9))], real)
                geo_l = ti.Vector([geo[j] for j in ti.static(range(7))], real)
                minfo_l = ti.Matrix([[minfo[mt, j] for j in ti.static(range(7))] for mt in ti.static(range(2))],
                                    real)
                xi0_l = ti.Vector([xi0[m] for m in ti.static(range(2 * N))], real)
                w_s = pl[P_SPEED]
                w_c = w_s / geo_l[G_RATIO]
                roll_speed = geo_l[G_RS] * (w_s - w_c)  # m/s along the line of action and every flank
                vnom = ti.Vector.zero(real, ndof)
                vnom[2] = geo_l[G_RS] * (w_s - w_c)
                vnom[5] = -geo_l[G_RR] * w_c
                for n in ti.static(range(N)):
                    vnom[9 + 3 * n + 2] = -geo_l[G_RS] * (w_s - w_c)
                rho0, k0, e0 = contacts(N, S, b, t0, roll_speed, minfo_l, xi0_l, tab)
                for step in range(n_steps):
                    t = t0 + step * dt
                    kq = ti.Vector.zero(real, ndof)
                    kv = ti.Vector.zero(real, ndof)
                    sq = ti.Vector.zero(real, ndof)
                    sv = ti.Vector.zero(real, ndof)
                    rho, kk, ee = rho0, k0, e0
                    for stage in range(4):
                        c = 0.0
                        w8 = 1.0
                        if stage == 1 or stage == 2:
                            c = 0.5
                            w8 = 2.0
                        if stage == 1:
                            rho, kk, ee = contacts(N, S, b, t + 0.5 * dt, roll_speed, minfo_l, xi0_l, tab)
                        if stage == 3:
                            c = 1.0
                            # the end of this step is the start of the next: the same expression of t
                            rho, kk, ee = contacts(N, S, b, t0 + (step + 1) * dt, roll_speed, minfo_l, xi0_l, tab)
                            rho0, k0, e0 = rho, kk, ee
                        qs = q + (c * dt) * kq
                        vs = v + (c * dt) * kv
                        a, diag = rhs(N, S, wear, qs, vs, rho, kk, ee, pl, mcs_l, rg_l, minv_l, kb_l, cb_l,
                                      geo_l, vnom)
                        kq = vs
                        kv = a
                        sq += w8 * kq
                        sv += w8 * kv
                        if stage == 0 and step >= record_from:
                            rec = record_values(N, S, wear, q, v, diag, pl, w_s, w_c, geo_l, kb_l, cb_l, mcs_l)
                            ph = w_mesh * (t - t0 - record_from * dt)
                            record(N, S, wear, b, step - record_from, rec, ti.cos(ph), ti.sin(ph), dt, stats,
                                   harm, energy, series, scratch, wprof, wgrid, wpar, wacc, geo_l, roll_speed)
                    q += (dt / 6.0) * sq
                    v += (dt / 6.0) * sv
                for j in ti.static(range(ndof)):
                    q_io[b, j] = q[j]
                    v_io[b, j] = v[j]

    return kernel_rk4, kernel_contact_history
