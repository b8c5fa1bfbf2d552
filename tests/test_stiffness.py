"""Potential-energy TVMS: kernel against the NumPy reference, closed forms, published
reference values, convergence, load sharing with wear, batch independence."""

import math

import numpy as np
import pytest
from scipy import integrate

from taichi_wear.geometry import N_FLANKS
from taichi_wear.stiffness import iso6336, sainsot
from taichi_wear.stiffness.reference import tooth_compliances
from taichi_wear.layouts import Compliance, ToothParam
from taichi_wear.stiffness.tooth import gauss_legendre, tooth_parameters
from taichi_wear.deviation import flank_grid
from taichi_wear.stiffness.tvms import mesh_stiffness

N_PROF = 41


def random_wear(rng, n, scale_m=20e-6):
    """Smooth, non-negative random wear profiles [n, 4, N_PROF] (m)."""
    x = np.linspace(0, 1, N_PROF)
    a = rng.uniform(0, 1, (n, N_FLANKS, 3))
    prof = a[..., :1] * (1 - x) ** 2 + a[..., 1:2] * x**2 + a[..., 2:3] * 0.2
    return scale_m * prof


def uniform_wear(depth_m, n=1):
    return np.full((n, N_FLANKS, N_PROF), depth_m)


@pytest.mark.parametrize("mesh", ["sp", "rp"])
def test_kernel_equals_reference_every_term(geo, chen, rng, mesh):
    wear = np.concatenate([np.zeros((1, N_FLANKS, N_PROF)), random_wear(rng, 5)])
    a = mesh_stiffness(geo, chen.material, mesh, wear, n_positions=60)
    b = mesh_stiffness(geo, chen.material, mesh, wear, n_positions=60, oracle=tooth_compliances)
    ca, cb = a.compliance_m_per_N, b.compliance_m_per_N
    nonzero = cb != 0  # the ring has no fillet-foundation term (rigid rim)
    # float64, same operations in a different order: 1e-9 relative is ~1e6 ulp of margin
    assert np.all(np.abs(ca[nonzero] - cb[nonzero]) <= 1e-9 * np.abs(cb[nonzero]))
    assert np.all(ca[~nonzero] == 0)
    for term in Compliance:  # every term is exercised
        assert np.any(cb[..., 1, term] > 0)
    assert np.allclose(a.pair_stiffness_N_per_m, b.pair_stiffness_N_per_m, rtol=1e-9, atol=0)


def test_hertz_closed_form(geo, chen):
    ms = mesh_stiffness(geo, chen.material, "sp", None, n_positions=16)
    E, nu, B = chen.material.youngs_modulus_Pa, chen.material.poisson_ratio, geo.face_width_m
    assert ms.hertz_N_per_m == pytest.approx(math.pi * E * B / (4 * (1 - nu**2)), rel=1e-15)
    # The pair stiffness is the series sum including 1/k_h exactly once.
    c = ms.compliance_m_per_N[0].sum(axis=(-1, -2))
    k = ms.pair_stiffness_N_per_m[0]
    assert np.allclose(1 / k[ms.in_contact] - c[ms.in_contact], 1 / ms.hertz_N_per_m, rtol=1e-12)


def test_involute_part_matches_tian_formulation(geo, chen):
    """Independent check of our axial-coordinate integrals against the angle form of Tian
    (2004) / Wu et al. (2008) for the involute part of an external tooth, integrated with
    adaptive quadrature (scipy.integrate.quad)."""
    E, G, nu, B = (chen.material.youngs_modulus_Pa, chen.material.shear_modulus_Pa,
                   chen.material.poisson_ratio, geo.face_width_m)
    tooth = geo.sun
    par = tooth_parameters(tooth)
    par[ToothParam.ROOT_LEN] = 0.0  # involute part only
    a2 = tooth.half_base_angle_rad
    nodes, weights = gauss_legendre(64)
    zero = np.zeros((1, N_FLANKS, 2))
    grid = flank_grid(geo, 2)
    for roll in (0.005, 0.009, 0.013):
        ours = tooth_compliances(par, np.array([roll]), zero, grid, 0, -1, E, G, B, nodes, weights)[0, 0]
        a1 = math.tan(math.atan(roll / tooth.base_radius_m)) - a2  # load angle
        den = lambda a: math.sin(a) + (a2 - a) * math.cos(a)
        kb = integrate.quad(lambda a: 3 * (1 + math.cos(a1) * ((a2 - a) * math.sin(a) - math.cos(a))) ** 2
                            * (a2 - a) * math.cos(a) / (2 * E * B * den(a) ** 3), -a1, a2, epsabs=0)[0]
        ks = integrate.quad(lambda a: 1.2 * (1 + nu) * (a2 - a) * math.cos(a) * math.cos(a1) ** 2
                            / (E * B * den(a)), -a1, a2, epsabs=0)[0]
        ka = integrate.quad(lambda a: (a2 - a) * math.cos(a) * math.sin(a1) ** 2
                            / (2 * E * B * den(a)), -a1, a2, epsabs=0)[0]
        # 64-point Gauss on a smooth integrand: agreement to 1e-10 relative
        assert ours[Compliance.BENDING] == pytest.approx(kb / tooth.base_radius_m * tooth.base_radius_m, rel=1e-10)
        assert ours[Compliance.SHEAR] == pytest.approx(ks, rel=1e-10)
        assert ours[Compliance.AXIAL] == pytest.approx(ka, rel=1e-10)


def test_sainsot_check_point():
    # docs/model.md section 9: h_fi = 3.4, theta_f = 0.0456585 rad; values given to 4 decimals
    L, M, P, Q = sainsot.lmpq(3.4, 0.0456585)
    assert L == pytest.approx(6.9341, abs=6e-5)
    assert M == pytest.approx(1.2353, abs=6e-5)
    assert P == pytest.approx(4.9756, abs=6e-5)
    assert Q == pytest.approx(0.4062, abs=6e-5)


def test_quadrature_converges(geo, chen, rng):
    for wear, tol in ((np.zeros((1, N_FLANKS, N_PROF)), 1e-9), (random_wear(rng, 2), 1e-4)):
        for m in ("sp", "rp"):
            ref = mesh_stiffness(geo, chen.material, m, wear, 24, 256).pair_stiffness_N_per_m
            errs = []
            for nq in (4, 8, 16, 32):
                k = mesh_stiffness(geo, chen.material, m, wear, 24, nq).pair_stiffness_N_per_m
                errs.append(np.max(np.abs(k - ref) / np.maximum(ref, 1)))
            assert all(e2 < e1 for e1, e2 in zip(errs, errs[1:])), errs
            # Unworn: smooth integrand, Gauss converges spectrally (1e-9 at 32 points).
            # Worn: the thickness jumps where the active flank ends (wear there, none
            # below), so convergence is algebraic; 32 points hold 1e-4.
            assert errs[-1] < tol, (m, errs)


def test_iso6336_comparison(geo, chen):
    for m, z1, z2 in (("sp", 25, 31), ("rp", 31, 87)):
        mesh = geo.sp if m == "sp" else geo.rp
        _, iso = iso6336.mesh_stiffness_N_per_m(z1, z2, mesh.internal, mesh.contact_ratio, geo.face_width_m)
        ours = mesh_stiffness(geo, chen.material, m, None, 200).geometric_stiffness_N_per_m.mean()
        # potential-energy method and ISO differ by tens of percent (docs/model.md section 2);
        # 30 % is the bound the issue asks us to explain beyond.
        assert 0.7 < ours / iso < 1.3, (m, ours / iso)
    # ISO arithmetic: standard rack C_B = 0.975; c_th of z 25/31 gives 16.19 N/(mm um)
    assert iso6336.basic_rack_factor() == pytest.approx(0.975)
    single, _ = iso6336.mesh_stiffness_N_per_m(25, 31, False, 1.0, 1e-3)
    assert single / 1e6 == pytest.approx(1 / (0.04723 + 0.15551 / 25 + 0.25791 / 31) * 0.8 * 0.975, rel=1e-12)


@pytest.mark.parametrize("mesh", ["sp", "rp"])
def test_uniform_wear_keeps_load_sharing(geo, chen, mesh):
    force = geo.nominal_planet_load_N(chen.operating.input_torque_Nm)
    w = 10e-6
    unworn = mesh_stiffness(geo, chen.material, mesh, uniform_wear(0.0), 80)
    worn = mesh_stiffness(geo, chen.material, mesh, uniform_wear(w), 80)
    k = worn.pair_stiffness_N_per_m[0]
    delta, forces, loaded, effective = worn.loaded(force)
    # every pair has the same error 2w (two flanks): it shifts the deflection, nothing else
    assert np.allclose(worn.profile_error_m[0][worn.in_contact], 2 * w, rtol=1e-12)
    share = forces[0] / force
    assert np.allclose(share, k / k.sum(-1, keepdims=True), rtol=1e-12, atol=1e-15)
    assert np.allclose(delta[0] - 2 * w, force / k.sum(-1), rtol=1e-12)
    assert np.allclose(loaded[0], worn.geometric_stiffness_N_per_m[0], rtol=1e-12)
    assert np.allclose(effective[0], worn.geometric_stiffness_N_per_m[0], rtol=1e-12)
    # a thinner tooth is more compliant: stiffness drops, but by little for 10 um
    ratio = worn.geometric_stiffness_N_per_m / unworn.geometric_stiffness_N_per_m
    assert np.all(ratio < 1) and np.all(ratio > 0.97)


def test_unequal_wear_lowers_loaded_stiffness_then_contact_loss(geo, chen):
    mesh = geo.sp
    force = geo.nominal_planet_load_N(chen.operating.input_torque_Nm)
    sun = geo.flanks[0]
    rho = sun.grid(N_PROF)
    _, hi = mesh.single_tooth_zone_m()
    ramp = np.clip((rho - hi) / (sun.roll_max_m - hi), 0, 1)  # wear on the sun addendum only

    def run(depth):
        wear = np.zeros((1, N_FLANKS, N_PROF))
        wear[0, 0] = depth * ramp
        ms = mesh_stiffness(geo, chen.material, "sp", wear, 120)
        return ms, ms.loaded(force)

    ms0, (d0, f0, k0, s0) = run(0.0)
    two = ms0.in_contact.sum(-1) == 2
    small, (d1, f1, k1, s1) = run(2e-6)   # smaller than the deflection (~2.5 um)
    big, (d2, f2, k2, s2) = run(40e-6)    # far larger than the deflection
    # small unequal wear, both pairs still in contact: the worn pair carries less and the
    # effective stiffness F/(delta - e_min) of the double zone drops
    e1 = small.profile_error_m[0]
    worn_zone = two & (e1.max(-1) > 0)
    assert worn_zone.any() and np.all(d1[0][worn_zone] > e1.max(-1)[worn_zone])
    worn_pair = np.argmax(e1, -1)[worn_zone]
    rows = np.nonzero(worn_zone)[0]
    assert np.all(f1[0][rows, worn_pair] < f0[0][rows, worn_pair])
    assert np.all(s1[0][worn_zone] < s0[0][worn_zone])
    # contacts whose sections all lie a grid step below the ramp see no wear at all
    clear = np.where(ms0.in_contact, ms0.roll1_m, 0).max(-1) < hi - (rho[1] - rho[0])
    assert clear.any()
    assert np.allclose(s1[0][clear], s0[0][clear], rtol=1e-12)
    # large: the worn pair loses contact; tangent and effective stiffness are one pair's
    lost = two & (big.profile_error_m[0].max(-1) > d2[0])
    assert lost.any()
    assert np.all((f2[0][lost] == 0).sum(-1) == 1)
    e2 = np.where(big.in_contact, big.profile_error_m[0], np.inf)[lost]
    carrying = np.take_along_axis(big.pair_stiffness_N_per_m[0][lost], np.argmin(e2, -1)[:, None], -1)[:, 0]
    assert np.allclose(k2[0][lost], carrying, rtol=1e-12)
    assert np.allclose(s2[0][lost], carrying, rtol=1e-12)
    assert np.all(k2[0][lost] < k0[0][lost])
    assert np.allclose(f2[0].sum(-1), force, rtol=1e-12)


@pytest.mark.slow  # 1000 single-sample kernel calls
def test_batch_of_1000_equals_one_by_one(geo, chen, rng):
    wear = random_wear(rng, 1000)
    batch = mesh_stiffness(geo, chen.material, "sp", wear, 16, 16).compliance_m_per_N
    for i in range(wear.shape[0]):
        one = mesh_stiffness(geo, chen.material, "sp", wear[i:i + 1], 16, 16).compliance_m_per_N
        assert np.array_equal(one[0], batch[i])


def test_back_flank_wear_thins_the_planet(geo, chen):
    """Wear on the planet's ring-side flank, which never meets the sun, still lowers the
    sun-planet stiffness (planet teeth wear on both flanks)."""
    wear = np.zeros((1, N_FLANKS, N_PROF))
    wear[0, 2] = 20e-6
    k0 = mesh_stiffness(geo, chen.material, "sp", None, 30).geometric_stiffness_N_per_m
    k1 = mesh_stiffness(geo, chen.material, "sp", wear, 30)
    assert np.all(k1.geometric_stiffness_N_per_m < k0)
    assert np.all(k1.profile_error_m == 0)  # not a profile error of this mesh


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=200, deadline=None)
@given(k=st.lists(st.floats(1e7, 1e9), min_size=1, max_size=3),
       e=st.lists(st.floats(0, 5e-5), min_size=3, max_size=3),
       F=st.floats(1.0, 1e5))
def test_load_sharing_solves_eq20(k, e, F):
    """For any stiffnesses, errors and load: sum k_i max(0, delta - e_i) = F, no pair pulls,
    and the tangent stiffness is the sum over the pairs in contact."""
    from taichi_wear.stiffness.load_sharing import solve_deflection

    k = np.array(k)
    e = np.array(e[:len(k)])
    delta, forces, tangent, effective = solve_deflection(k, e, F)
    assert np.all(forces >= 0)
    assert forces.sum() == pytest.approx(F, rel=1e-9)
    assert np.allclose(forces, k * np.maximum(0, delta - e), rtol=1e-9, atol=1e-9 * F)
    assert tangent == pytest.approx(k[delta > e].sum(), rel=1e-12)
    # delta - e_min cancels digits when the error dwarfs the deflection (50 um vs 1 nm):
    # eps * e / (delta - e) ~ 1e-8 at worst here, so 1e-6
    assert effective <= k.sum() * (1 + 1e-6)
