"""NumPy version of the dynamics right-hand side and RK4, vectorised over the batch and
the meshes: the readable statement of what :mod:`taichi_wear.dynamics.kernels` computes,
the reference its tests hold it to, and the NumPy baseline of ``taichi-wear bench``."""

from __future__ import annotations

import numpy as np

from ..layouts import Excitation, MeshInfo as MI, SampleParam as P
from .rk4 import RK4


class NumpyDynamics:
    """Same inputs as the kernel, taken from a :class:`DynamicsProblem`."""

    def __init__(self, problem):
        p, m = problem, problem.model
        self.N = m.n_planets
        self.ndof = m.ndof
        dofs = self.dofs = m.dofs  # the rows of every DOF vector (layouts.dof_layout)
        J, G0, G1 = (p._shared[k] for k in ("J", "G0", "G1"))
        self.Jf, self.G0f, self.G1f = m.full_rows(J), m.full_rows(G0), m.full_rows(G1)
        self.Kb, self.Cb = m.bearing_matrices()
        self.minv = 1.0 / m.mass_kg
        self.par = p.par
        self.tab_k = p.tables.per_mesh(p.tables.k_N_per_m, self.N)  # [B, 2N, n]: each mesh its own table
        self.tab_e = p.tables.per_mesh(p.tables.e_m, self.N)
        self.info = p.tables.info
        self.xi0 = p.xi0
        self.mt = np.r_[np.zeros(self.N, int), np.ones(self.N, int)]  # mesh type of each mesh
        self.rs, self.ratio = m.radius_sun_m, m.gear_ratio
        self.vnom = m.nominal_velocity(1.0)[None, :] * p.par[:, P.SPEED, None]  # nominal rotation
        # the manufacturing errors' excitation (model.mesh_excitation), [B, 2N, Excitation], and the
        # angular speeds relative to the carrier of each mesh's central gear and planet, from the
        # nominal rotation (u = r theta): sun, ring, planet
        self.exc = p.excitation_m if p.excite else None
        w = m.nominal_velocity(1.0) * p.par[0, P.SPEED]
        N = self.N
        self.w_central = np.r_[np.full(N, w[dofs.sun.u] / m.radius_sun_m), np.full(N, w[dofs.ring.u] / m.radius_ring_m)]
        self.w_planet = w[dofs.planet[0].u] / m.radius_planet_m

    def excitation(self, t):
        """eps [B, 2N] and its rate at time t [s] (zero without errors)."""
        if self.exc is None:
            return 0.0, 0.0
        X = Excitation
        tc, tp = self.w_central * t, self.w_planet * t
        e = self.exc
        eps = (e[..., X.CONST] + e[..., X.COS_C] * np.cos(tc) + e[..., X.SIN_C] * np.sin(tc)
               + e[..., X.COS_P] * np.cos(tp) + e[..., X.SIN_P] * np.sin(tp))
        deps = (self.w_central * (-e[..., X.COS_C] * np.sin(tc) + e[..., X.SIN_C] * np.cos(tc))
                + self.w_planet * (-e[..., X.COS_P] * np.sin(tp) + e[..., X.SIN_P] * np.cos(tp)))
        return eps, deps

    def rhs(self, q, v, t):
        """Accelerations [B, ndof] (Eqs. 1-4 with Eq. 20 load sharing and friction)."""
        par, info = self.par, self.info
        Q = -(q @ self.Kb.T) - (v @ self.Cb.T)      # bearings (Kb, Cb symmetric)
        Q[:, self.dofs.sun.u] += par[:, P.TORQUE] / self.rs  # input torque on the sun
        eps, deps = self.excitation(t)
        delta, ddelta = q @ self.Jf.T + eps, v @ self.Jf.T + deps  # [B, 2N], with the errors' excitation
        vt = v + self.vnom
        g0v, g1v = vt @ self.G0f.T, vt @ self.G1f.T
        w_rel = par[0, P.SPEED] * (1 - 1 / self.ratio)
        pitch = info[self.mt, MI.PITCH]
        pos = np.mod(self.xi0 + self.rs * w_rel * t, pitch)
        slots = np.arange(int(info[:, MI.SLOTS].max()))  # the pair slots the kernel evaluates
        rho = info[self.mt, MI.START][:, None] + pos[:, None] + slots[None, :] * pitch[:, None]  # [2N, S]
        inpath = (slots[None, :] < info[self.mt, MI.SLOTS][:, None]) & (rho <= info[self.mt, MI.END][:, None])
        n = self.tab_k.shape[2]
        idx = (rho - info[self.mt, MI.TAB0][:, None]) / info[self.mt, MI.TAB_DX][:, None]
        i0 = np.minimum(idx.astype(int), n - 2)
        f = np.minimum(idx - i0, 1.0)
        m_ = np.arange(2 * self.N)[:, None]
        k = (1 - f) * self.tab_k[:, m_, i0] + f * self.tab_k[:, m_, i0 + 1]  # [B, 2N, S]
        e = (1 - f) * self.tab_e[:, m_, i0] + f * self.tab_e[:, m_, i0 + 1]
        k = np.where(inpath, k, 0.0)
        active = inpath & (delta[..., None] > e)
        k_act = np.sum(np.where(active, k, 0.0), -1)
        c_mesh = np.where(self.mt[None, :] == 0, par[:, P.C_SP, None], par[:, P.C_RP, None])
        with np.errstate(divide="ignore", invalid="ignore"):
            fi = k * (delta[..., None] - e) + (c_mesh * ddelta)[..., None] * k / k_act[..., None]
        fi = np.where(active, np.maximum(fi, 0.0), 0.0)
        vs = g0v[..., None] + rho[None] * g1v[..., None]
        x = vs * par[:, P.INV_V0, None, None]
        fr = -par[:, P.MU, None, None] * fi * x / np.sqrt(1 + x * x)
        F = fi.sum(-1)
        Q += fr.sum(-1) @ self.G0f + (fr * rho[None]).sum(-1) @ self.G1f - F @ self.Jf
        return Q * self.minv

    def step(self, q, v, t, t_next):
        """One step of the tableau :data:`~taichi_wear.dynamics.rk4.RK4` (classical RK4) of the
        second-order system from t to ``t_next`` [s], the contacts taken at the stage times
        ``RK4.inset_c`` (just inside the step at its ends) as the kernel takes them."""
        dt = t_next - t
        kq, kv = np.zeros_like(q), np.zeros_like(v)
        sq, sv = np.zeros_like(q), np.zeros_like(v)
        for c, ci, w in zip(RK4.c, RK4.inset_c, RK4.b_numerator):
            qs, vs = q + (c * dt) * kq, v + (c * dt) * kv
            kq, kv = vs, self.rhs(qs, vs, t + ci * dt)
            sq, sv = sq + w * kq, sv + w * kv
        return q + (dt / RK4.b_denominator) * sq, v + (dt / RK4.b_denominator) * sv
