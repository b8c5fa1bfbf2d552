"""Host-side description of the lumped planetary model: degrees of freedom, masses, mesh
and bearing geometry, linear (mean-stiffness) matrices and static equilibrium.

Coordinates (Lin & Parker, J. Vib. Acoust. 121 (1999) 316), in a frame turning with the
carrier, small vibrations about the nominal rotation, gyroscopic and centripetal terms
neglected as there:
* bodies sun, ring, carrier, then planet n (n = 0..N-1, at angle psi_n = 2 pi n/N);
* per body three DOFs: sun, ring, carrier (x, y, u); planet (zeta radial, eta tangential, u);
  u = r theta [m] (r: base radius, carrier: centre distance), rotations counterclockwise,
  the sun turning counterclockwise;
* every DOF vector and matrix is laid out by ``layouts.dof_layout(N)`` (``PlanetaryModel.dofs``):
  ``q[dofs.sun.u]``, ``q[dofs.planet[n].zeta]`` (docs/model.md section 4).

Mesh m (m < N: sun-planet of planet m; m >= N: ring-planet of planet m - N) has a
compression row J (delta = J . q, positive when the teeth press together) and a sliding
row G(rho) = G0 + rho G1: the tangential velocity of gear 1's contact point relative to
gear 2's is G . qdot_total, rho [m] the roll distance on gear 1 (sun or ring).  Each row
holds 6 coefficients (``layouts.MeshRow``): the central member's (x, y, u) then the planet's
(zeta, eta, u), the DOFs ``Dofs.mesh(m)``.
Derivation from the line-of-action vectors in docs of :func:`mesh_rows`; rigid rotation
and translation of the whole set leave every delta unchanged and make no sliding (tested).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..layouts import Central, CentralDof, CosSin, Dofs, MeshRow, PlanetDof, RowScalar, dof_layout


@dataclass(frozen=True)
class PlanetaryModel:
    n_planets: int
    mass_kg: np.ndarray          # [ndof] diagonal mass, laid out by ``dofs`` (u DOFs: I / r^2)
    radius_sun_m: float          # base radii (u = r theta)
    radius_planet_m: float
    radius_ring_m: float
    radius_carrier_m: float      # centre distance
    pressure_angle_sp_rad: float
    pressure_angle_rp_rad: float
    gear_ratio: float            # sun / carrier speed, ring held
    bearing_k: np.ndarray        # [Central, CentralDof] central bodies (x, y, u) to ground [N/m]
    bearing_c: np.ndarray        # [Central, CentralDof] [N s/m]
    planet_bearing_k: float      # [N/m], radial and tangential
    planet_bearing_c: float
    mesh_mass_kg: tuple[float, float]  # Eq. 16 equivalent masses of sp and rp meshes

    @property
    def cyclically_symmetric(self) -> bool:
        """Turning the set by one planet spacing 2 pi / N maps it onto itself: the planets are
        equally spaced and alike (``psi_rad``, always), and every central body's bearing is
        isotropic (the same stiffness and damping in x and y: what ``build_model`` makes today;
        the check guards a bearing model that is not).  Then, with every planet's mesh tables
        alike, the steady response of planet n is planet 0's delayed by its mesh phase
        gamma_n (``simulate.mesh_phases``: the same on the sun and the ring, by the assembly
        condition), and so is its contact history."""
        X, Y = CentralDof.X, CentralDof.Y
        return bool(np.array_equal(self.bearing_k[:, X], self.bearing_k[:, Y])
                    and np.array_equal(self.bearing_c[:, X], self.bearing_c[:, Y]))

    @property
    def dofs(self) -> Dofs:
        """The degrees of freedom (``layouts.dof_layout``): the rows of every DOF vector."""
        return dof_layout(self.n_planets)

    @property
    def ndof(self) -> int:
        return self.dofs.size

    @property
    def psi_rad(self) -> np.ndarray:
        return 2 * np.pi * np.arange(self.n_planets) / self.n_planets

    def mesh_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J, G0, G1), each [2N, MeshRow], see the module docstring.

        Sun-planet: with psi_sn = psi_n - alpha, the line of action runs along
        d = (-sin psi_sn, cos psi_sn) from the sun's base tangency T_s = r_bs t,
        t = (cos psi_sn, sin psi_sn), to the planet's; contact at T_s + rho d.
        Ring-planet: psi_rn = psi_n + alpha, d = (sin psi_rn, -cos psi_rn) (the direction the
        planet pushes the ring), t = (cos psi_rn, sin psi_rn), T_r = r_br t, the planet's
        tangency at T_r + L d, contact at T_r + rho d.
        Compression = (gear-1 point - gear-2 point) . d for sp, (planet - ring) . d for rp;
        sliding = (gear-1 point - gear-2 point) . t.
        """
        N = self.n_planets
        rs, rp, rr = self.radius_sun_m, self.radius_planet_m, self.radius_ring_m
        a_s, a_r = self.pressure_angle_sp_rad, self.pressure_angle_rp_rad
        L_sp = self.radius_carrier_m * math.sin(a_s)
        L_rp = self.radius_carrier_m * math.sin(a_r)
        J = np.zeros((2 * N, MeshRow.size()))
        G0 = np.zeros((2 * N, MeshRow.size()))
        G1 = np.zeros((2 * N, MeshRow.size()))
        for n, psi in enumerate(self.psi_rad):  # each row's coefficients in MeshRow order
            ps = psi - a_s
            J[n] = [-math.sin(ps), math.cos(ps), 1.0, -math.sin(a_s), -math.cos(a_s), 1.0]
            # sun tangential: -rho/r_bs per u_s; planet (subtracted): -(L - rho)/r_bp per u_n
            G0[n] = [math.cos(ps), math.sin(ps), 0.0, -math.cos(a_s), math.sin(a_s), -L_sp / rp]
            G1[n] = [0.0, 0.0, -1.0 / rs, 0.0, 0.0, 1.0 / rp]
            pr = psi + a_r
            J[N + n] = [-math.sin(pr), math.cos(pr), 1.0, math.sin(a_r), -math.cos(a_r), -1.0]
            # ring tangential: +rho/r_br per u_r; planet (subtracted): -(rho - L)/r_bp per u_n
            G0[N + n] = [math.cos(pr), math.sin(pr), 0.0, -math.cos(a_r), -math.sin(a_r), L_rp / rp]
            G1[N + n] = [0.0, 0.0, 1.0 / rr, 0.0, 0.0, -1.0 / rp]
        return J, G0, G1

    def mesh_row_parameters(self) -> tuple[np.ndarray, np.ndarray]:
        """What the kernel builds the rows of :meth:`mesh_rows` from: [2N, CosSin] of
        psi_n - alpha (sp) and psi_n + alpha (rp), and the scalars of
        :class:`~taichi_wear.layouts.RowScalar`."""
        N = self.n_planets
        a_s, a_r = self.pressure_angle_sp_rad, self.pressure_angle_rp_rad
        ang = np.r_[self.psi_rad - a_s, self.psi_rad + a_r]
        cs = CosSin.pack(cos=np.cos(ang), sin=np.sin(ang))
        rc, rp = self.radius_carrier_m, self.radius_planet_m
        scal = RowScalar.pack(sin_a_sp=math.sin(a_s), cos_a_sp=math.cos(a_s), sin_a_rp=math.sin(a_r),
                              cos_a_rp=math.cos(a_r), l_sp_rp=rc * math.sin(a_s) / rp,
                              l_rp_rp=rc * math.sin(a_r) / rp, inv_rs=1 / self.radius_sun_m,
                              inv_rr=1 / self.radius_ring_m, inv_rp=1 / rp)
        assert cs.shape[0] == 2 * N
        return cs, scal

    def mesh_excitation(self, pin_radial_m, pin_tangential_m, errors) -> np.ndarray:
        """[B, 2N, Excitation] displacement excitation of every mesh deflection by the carrier's
        pin-hole position errors ``pin_radial_m``, ``pin_tangential_m`` [B, N] and the run-outs of
        ``errors`` (``gearset.Errors``), after Bodas & Kahraman (2004) and Gu & Velex (2012).

        A gear centre displaced by d (in the carrier frame; a planet's in its radial and
        tangential directions) from where the coordinates measure it changes the compression of
        its mesh by the gear's part of the compression row J . d (:meth:`mesh_rows`).  A pin
        error e displaces the planet's bearing seat, so with planet coordinates measured from
        the displaced seat the bearing is unchanged and each of the planet's meshes sees
        J_planet . e, constant.  A run-out E at phase phi turns with its gear:
        d(t) = E (cos(phi + th), sin(phi + th)), th the gear's angle relative to the carrier,
        which expands into the cos th and sin th coefficients of :class:`Excitation`.  The
        inertia of the displaced centres is neglected (static errors, Gu & Velex 2012 Sec. 2)."""
        from ..layouts import Excitation as X

        N = self.n_planets
        J, _, _ = self.mesh_rows()
        pr = np.atleast_2d(np.asarray(pin_radial_m, dtype=float))
        pt = np.atleast_2d(np.asarray(pin_tangential_m, dtype=float))
        B = pr.shape[0]
        out = np.zeros((B, 2 * N, X.size()))
        planet = np.r_[np.arange(N), np.arange(N)]
        zeta, eta = MeshRow.PLANET_ZETA, MeshRow.PLANET_ETA
        out[:, :, X.CONST] = J[:, zeta][None] * pr[:, planet] + J[:, eta][None] * pt[:, planet]

        def turning(jx, jy, E, phi):  # (cos th, sin th) coefficients of (jx, jy) . E (cos, sin)(phi + th)
            return E * (jx * np.cos(phi) + jy * np.sin(phi)), E * (-jx * np.sin(phi) + jy * np.cos(phi))

        central_E = np.r_[np.full(N, errors.sun_runout_m), np.full(N, errors.ring_runout_m)]
        central_phi = np.radians(np.r_[np.full(N, errors.sun_runout_phase_deg),
                                       np.full(N, errors.ring_runout_phase_deg)])
        a, b = turning(J[:, MeshRow.CENTRAL_X], J[:, MeshRow.CENTRAL_Y], central_E, central_phi)
        out[:, :, X.COS_C], out[:, :, X.SIN_C] = a[None], b[None]
        E_p = errors.per_planet("planet_runout_m", N)[planet]
        phi_p = np.radians(errors.per_planet("planet_runout_phase_deg", N))[planet]
        a, b = turning(J[:, zeta], J[:, eta], E_p, phi_p)
        out[:, :, X.COS_P], out[:, :, X.SIN_P] = a[None], b[None]
        return out

    def mesh_dofs(self) -> np.ndarray:
        """[2N, MeshRow] global DOF index of each coefficient of the mesh rows (``Dofs.mesh``)."""
        N = self.n_planets
        idx = np.zeros((2 * N, MeshRow.size()), dtype=np.int32)
        for m in range(2 * N):
            idx[m] = self.dofs.mesh(m)
        return idx

    def full_rows(self, rows: np.ndarray) -> np.ndarray:
        """Scatter [2N, MeshRow] mesh rows into [2N, ndof]."""
        out = np.zeros((rows.shape[0], self.ndof))
        idx = self.mesh_dofs()
        for m in range(rows.shape[0]):
            out[m, idx[m]] = rows[m]
        return out

    def planet_bearing_rows(self) -> np.ndarray:
        """[N, (PlanetDof.ZETA, PlanetDof.ETA), ndof]: radial and tangential deflection of each
        planet bearing, delta_zeta = x_c cos psi + y_c sin psi - zeta, delta_eta = -x_c sin psi
        + y_c cos psi - eta + u_c (Lin & Parker 1999); assembled as C D C^T."""
        dofs = self.dofs
        cr = dofs.carrier
        rows = np.zeros((self.n_planets, 2, self.ndof))
        for n, psi in enumerate(self.psi_rad):
            c, s = math.cos(psi), math.sin(psi)
            p = dofs.planet[n]
            rows[n, PlanetDof.ZETA, [cr.x, cr.y, p.zeta]] = [c, s, -1.0]
            rows[n, PlanetDof.ETA, [cr.x, cr.y, cr.u, p.eta]] = [-s, c, 1.0, -1.0]
        return rows

    def bearing_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """Bearing stiffness and damping matrices [ndof, ndof]."""
        K = np.zeros((self.ndof, self.ndof))
        C = np.zeros_like(K)
        for b in Central:
            for c in CentralDof:
                j = self.dofs.central[b][c]
                K[j, j] += self.bearing_k[b, c]
                C[j, j] += self.bearing_c[b, c]
        for rows in self.planet_bearing_rows():
            for r in rows:
                K += self.planet_bearing_k * np.outer(r, r)
                C += self.planet_bearing_c * np.outer(r, r)
        return K, C

    def stiffness_matrix(self, k_sp_N_per_m: float, k_rp_N_per_m: float) -> np.ndarray:
        """Linear time-invariant stiffness matrix with constant mesh stiffnesses."""
        K, _ = self.bearing_matrices()
        Jf = self.full_rows(self.mesh_rows()[0])
        N = self.n_planets
        k = np.r_[np.full(N, k_sp_N_per_m), np.full(N, k_rp_N_per_m)]
        return K + (Jf.T * k) @ Jf

    def nominal_velocity(self, sun_speed_rad_s: float) -> np.ndarray:
        """[ndof] velocities of the nominal rigid motion in the carrier frame [m/s]."""
        dofs = self.dofs
        v = np.zeros(self.ndof)
        w_c = sun_speed_rad_s / self.gear_ratio
        w_rel = sun_speed_rad_s - w_c
        v[dofs.sun.u] = self.radius_sun_m * w_rel
        v[dofs.ring.u] = -self.radius_ring_m * w_c
        for p in dofs.planet:
            v[p.u] = -self.radius_sun_m * w_rel  # r_bp w_p = -r_bs w_rel
        return v

    def rigid_rotation(self) -> np.ndarray:
        """[ndof] displacement of a rigid rotation of the whole set by 1 rad."""
        dofs = self.dofs
        q = np.zeros(self.ndof)
        q[dofs.sun.u] = self.radius_sun_m
        q[dofs.ring.u] = self.radius_ring_m
        q[dofs.carrier.u] = self.radius_carrier_m
        for p in dofs.planet:
            q[p.eta] = self.radius_carrier_m
            q[p.u] = self.radius_planet_m
        return q

    def static_equilibrium(self, k_sp_N_per_m, k_rp_N_per_m, sun_torque_Nm) -> np.ndarray:
        """q solving K q = f for the sun input torque (least squares if K is singular)."""
        K = self.stiffness_matrix(k_sp_N_per_m, k_rp_N_per_m)
        f = np.zeros(self.ndof)
        f[self.dofs.sun.u] = sun_torque_Nm / self.radius_sun_m
        return np.linalg.lstsq(K, f, rcond=None)[0]


def _bearing_damping(k, m, zeta):
    """c = 2 zeta sqrt(k m), a ratio of critical damping."""
    return 2.0 * zeta * math.sqrt(k * m)


def build_model(stage) -> PlanetaryModel:
    """The lumped model of an involute or lumped stage (:class:`taichi_wear.stage.Stage`), built
    once per stage (:meth:`~taichi_wear.stage.Stage.once`) and shared by every run on it."""
    return stage.once("dynamic_model", lambda: _assemble(stage))


def _assemble(stage) -> PlanetaryModel:
    """The masses, bearings and mesh geometry of the lumped model (docs/model.md section 5)."""
    gs = stage.gearset
    N = gs.n_planets
    if not stage.involute:
        rs, rp, rr, rc = gs.base_radius_sun_m, gs.base_radius_planet_m, gs.base_radius_ring_m, gs.carrier_radius_m
        alpha_sp = alpha_rp = math.radians(gs.pressure_angle_deg)
        ratio = 1.0 + rr / rs
    else:
        geo = stage.geometry
        rs, rp, rr = geo.sun.base_radius_m, geo.planet.base_radius_m, geo.ring.base_radius_m
        rc = geo.centre_distance_m  # operating centre distance: the carrier arm
        alpha_sp, alpha_rp = geo.sp.pressure_angle_rad, geo.rp.pressure_angle_rad  # operating, per mesh
        ratio = geo.gear_ratio
    dofs = dof_layout(N)
    # the central members in Central order: body, radius of u = r theta, bearing (lateral, torsional) [N/m]
    br = gs.bearings
    central = {Central.SUN: (gs.sun, rs, br.sun_N_per_m, br.sun_torsional_N_per_m),
               Central.RING: (gs.ring, rr, br.ring_N_per_m, br.ring_torsional_N_per_m),
               Central.CARRIER: (gs.carrier, rc, br.carrier_N_per_m, br.carrier_torsional_N_per_m)}
    mass = np.zeros(dofs.size)
    k = np.zeros((len(Central), len(CentralDof)))
    for b, (body, r, lateral, torsional) in central.items():
        d = dofs.central[b]
        mass[d.x] = mass[d.y] = body.mass_kg
        mass[d.u] = body.inertia_kg_m2 / r**2
        k[b, CentralDof.X] = k[b, CentralDof.Y] = lateral
        k[b, CentralDof.U] = torsional
    for p in dofs.planet:
        mass[p.zeta] = mass[p.eta] = gs.planet.mass_kg
        mass[p.u] = gs.planet.inertia_kg_m2 / rp**2
    c = np.zeros_like(k)
    for b in Central:
        for comp in CentralDof:
            torsional_carrier = (b, comp) == (Central.CARRIER, CentralDof.U)
            zeta = br.carrier_torsional_damping_ratio if torsional_carrier else br.damping_ratio
            c[b, comp] = _bearing_damping(k[b, comp], mass[dofs.central[b][comp]], zeta)
    m_p = gs.planet.inertia_kg_m2 / rp**2
    m_s = gs.sun.inertia_kg_m2 / rs**2
    m_r = gs.ring.inertia_kg_m2 / rr**2
    return PlanetaryModel(
        n_planets=N, mass_kg=mass, radius_sun_m=rs, radius_planet_m=rp, radius_ring_m=rr,
        radius_carrier_m=rc, pressure_angle_sp_rad=alpha_sp, pressure_angle_rp_rad=alpha_rp,
        gear_ratio=ratio, bearing_k=k, bearing_c=c, planet_bearing_k=br.planet_N_per_m,
        planet_bearing_c=_bearing_damping(br.planet_N_per_m, gs.planet.mass_kg, br.damping_ratio),
        # Eq. 16: m = I / r_b^2 of each gear, m1 m2 / (m1 + m2)
        mesh_mass_kg=(m_s * m_p / (m_s + m_p), m_r * m_p / (m_r + m_p)),
    )
