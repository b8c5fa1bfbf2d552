"""NumPy oracle of the worn-radius Hertz contact of a loaded tooth pair and of the contact
integrals it leaves on both flanks: the readable statement of what
:func:`taichi_wear.wear.kernels.func_accumulate_pair` (with ``func_accumulate_flank``)
computes, the reference its test holds it to (tests/test_wear.py).  It serves the tests
only: no production module imports it.

Per time step t_k of a pair's history (paper Sec. 2.3, Eqs. 18-19, Fig. 4; docs/model.md
section 5):

* rolls: rho_1 on gear 1 (sun or ring), rho_2 = L - rho_1 on the planet (sun-planet mesh),
  rho_2 = rho_1 - L (ring-planet), L the length of the line of action [m];
* worn radii of curvature: an involute's radius of curvature at roll rho is rho, worn
  rho - e; the ring is concave, rho + e; so (e the flank's deviation at the contact)
      sp: 1/R = 1/(rho_s - e_s) + 1/(rho_p - e_p),   rp: 1/R = 1/(rho_p - e_p) - 1/(rho_r + e_r);
* Hertz line contact (Eq. 18): a = sqrt(4 F R / (pi B E*)), p0 = 2 F / (pi a B)
  (``archard.hertz_half_width_m``, ``archard.hertz_peak_pressure_Pa``);
* on each flank (base radius r_b) the half-width in roll at grid point x_j is
  h_j = a r_b / x_j; over [t_k - dt/2, t_k + dt/2] the centre moves linearly by V dt, so the
  point's normalised position u = (x_j - rho)/h_j sweeps [u1, u2] = [d - V dt/2, d + V dt/2]/h_j
  clipped to [-1, 1], and the step adds
      int dt = (u2 - u1) h_j / V,  int p dt = p0 (A(u2) - A(u1)) h_j / V,
      passes = (u2 - u1) / 2,  with A(u) = (u sqrt(1 - u^2) + asin u) / 2
  (``deviation.ellipse_area``), and |v_slide| times the first two.
"""

from __future__ import annotations

import numpy as np

from ..geometry import N_FLANKS
from ..layouts import FlankGrid, WearIntegral
from ..deviation import deviation_at, ellipse_area
from .archard import hertz_half_width_m, hertz_peak_pressure_Pa

# flanks (geometry.FLANK_NAMES) of gear 1 and of the planet in each mesh
SP_FLANKS = (0, 1)  # sun, planet (sun side)
RP_FLANKS = (3, 2)  # ring, planet (ring side)


def worn_reduced_radius_m(rho1_m, rho2_m, e1_m, e2_m, ring_mesh: bool):
    """Reduced radius of curvature R [m] of the worn profiles (Eq. 18, docs/model.md section 5)."""
    if ring_mesh:  # the ring (gear 1) is concave: its radius grows with wear
        return 1.0 / (1.0 / (rho2_m - e2_m) - 1.0 / (rho1_m + e1_m))
    return 1.0 / (1.0 / (rho1_m - e1_m) + 1.0 / (rho2_m - e2_m))


def accumulate_flank(integrals, grid_row, base_radius_m, rho_m, half_width_m, peak_Pa, slide_m_per_s,
                     roll_speed_m_per_s, dt_s) -> None:
    """Add one step of a contact centred at roll ``rho_m`` to every point of one flank,
    ``integrals`` [n_prof, WearIntegral] (in place); see the module docstring."""
    n = integrals.shape[0]
    x = grid_row[FlankGrid.ROLL0] + np.arange(n) * grid_row[FlankGrid.DROLL]  # grid rolls [m]
    h = half_width_m * base_radius_m / x  # half-width in roll at each point [m]
    half_step = 0.5 * roll_speed_m_per_s * dt_s
    u1 = np.maximum((x - rho_m - half_step) / h, -1.0)
    u2 = np.minimum((x - rho_m + half_step) / h, 1.0)
    inside = u2 > u1
    t_in = np.where(inside, (u2 - u1) * h / roll_speed_m_per_s, 0.0)  # time in the zone [s]
    p_dt = np.where(inside, peak_Pa * (ellipse_area(u2) - ellipse_area(u1)) * h / roll_speed_m_per_s, 0.0)
    passes = np.where(inside, 0.5 * (u2 - u1), 0.0)
    integrals[:, WearIntegral.P_DT] += p_dt
    integrals[:, WearIntegral.DT] += t_in
    integrals[:, WearIntegral.SLIDE_DT] += slide_m_per_s * t_in
    integrals[:, WearIntegral.PASSES] += passes
    integrals[:, WearIntegral.P0_PASSES] += peak_Pa * passes
    integrals[:, WearIntegral.P_SLIDE_DT] += slide_m_per_s * p_dt


def pair_contact_integrals(profiles_m, grid, ring_mesh: bool, rho1_m, force_N, slide_m_per_s, line_of_action_m,
                           base_radius_1_m, base_radius_planet_m, face_width_m, e_star_Pa, roll_speed_m_per_s, dt_s):
    """Hertz contact and contact integrals of a loaded pair's history.

    ``profiles_m`` [4, n_prof]: deviation of every flank (wear, relief) [m] on the grids
    ``grid`` [4, FlankGrid]; ``ring_mesh``: ring-planet (else sun-planet) mesh; per step
    [n_t]: contact roll on gear 1 ``rho1_m`` [m], pair load ``force_N`` [N], |v_slide|
    ``slide_m_per_s`` [m/s]; base radii of gear 1 and of the planet [m]; face width [m];
    E* [Pa]; the contact's roll speed along every flank [m/s] and the step [s].

    Returns half-width [n_t] (m), peak pressure [n_t] (Pa) and the integrals
    [4, n_prof, WearIntegral] (only the mesh's two flanks nonzero).
    """
    f1, f2 = RP_FLANKS if ring_mesh else SP_FLANKS
    rho1 = np.asarray(rho1_m, dtype=float)
    rho2 = rho1 - line_of_action_m if ring_mesh else line_of_action_m - rho1  # roll on the planet
    e1 = deviation_at(profiles_m[None, f1], grid[f1], rho1[None])[0]
    e2 = deviation_at(profiles_m[None, f2], grid[f2], rho2[None])[0]
    R = worn_reduced_radius_m(rho1, rho2, e1, e2, ring_mesh)
    a = hertz_half_width_m(force_N, R, face_width_m, e_star_Pa)
    p0 = hertz_peak_pressure_Pa(force_N, a, face_width_m)
    out = np.zeros((N_FLANKS, profiles_m.shape[-1], WearIntegral.size()))
    for k in range(len(rho1)):  # in time order, as the kernel adds them
        for flank, rho, r_b in ((f1, rho1[k], base_radius_1_m), (f2, rho2[k], base_radius_planet_m)):
            accumulate_flank(out[flank], grid[flank], r_b, rho, a[k], p0[k], slide_m_per_s[k],
                             roll_speed_m_per_s, dt_s)
    return a, p0, out
