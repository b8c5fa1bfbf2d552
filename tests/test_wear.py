"""Wear: Archard laws against closed forms, the contact integrals of the kernel against
the analytic constant-load pass, and the coupled loop's invariants and paper trends."""

import math

import numpy as np
import pytest

from taichi_wear.stage import SampleInputs, Stage
from taichi_wear.coupled import reproduce as R
from taichi_wear.gearset import load_gearset
from taichi_wear.layouts import ContactSample, PairContact, WearIntegral
from taichi_wear.deviation import flank_grid
from taichi_wear.wear import archard
from taichi_wear.coupled.history import stages_frame
from taichi_wear.coupled.loop import run_coupled
from taichi_wear.coupled.settings import WearSettings
from taichi_wear.wear.laws import wear_law
from taichi_wear.wear.archard import hertz_constants
from taichi_wear.wear.kernels import integrals_from_history, pair_integrals
from taichi_wear.wear.reference import RP_FLANKS, SP_FLANKS, pair_contact_integrals


def test_table3_and_eq22():
    k = np.array(list(archard.TABLE3_WEAR_COEFFICIENT_M2_PER_N.values()))
    assert k.min() == 1.19e-15 and k.max() == 2.74e-15
    assert np.mean(k) == pytest.approx(archard.PAPER_WEAR_COEFFICIENT_M2_PER_N, rel=0.03)
    # Eq. 22 inverted: a volume produced by k over sliding distance 2 L Q t under W
    W, L, Q, t, kk = 30.0, 2e-3, 3.0, 3600.0, 1.67e-15
    V = kk * W * 2 * L * Q * t
    assert archard.wear_coefficient_from_test(V, W, L, Q, t) == pytest.approx(kk, rel=1e-15)
    with pytest.raises(ValueError, match="load_N"):
        archard.wear_coefficient_from_test(V, 0.0, L, Q, t)


def test_hertz_closed_forms():
    E = archard.effective_modulus_Pa(207e9, 0.29)
    assert E == pytest.approx(207e9 / (2 * (1 - 0.29**2)), rel=1e-15)
    a = archard.hertz_half_width_m(1000.0, 4e-3, 0.02, E)
    p0 = archard.hertz_peak_pressure_Pa(1000.0, a, 0.02)
    # the elliptical pressure carries the load: int p dx B = pi/2 p0 a B = F
    assert math.pi / 2 * p0 * a * 0.02 == pytest.approx(1000.0, rel=1e-14)
    assert archard.sliding_distance_m(a, 2.0, 1.5) == pytest.approx(2 * a * 0.25, rel=1e-15)


def test_engagement_counts(geo):
    n = archard.engagements_per_sun_revolution(25, 31, 87, 4)
    i = 4.48
    assert n[0] == pytest.approx(4 * (1 - 1 / i))
    assert n[1] == n[2] == pytest.approx(25 / 31 * (1 - 1 / i))
    assert n[3] == pytest.approx(4 / i)
    assert n[0] > n[3] > n[1]  # the sun wears fastest (docs/model.md section 5)
    # kinematic check: planet revolutions relative to the carrier per sun revolution
    assert n[1] == pytest.approx((1 - 1 / i) * 25 / 31)


def _constant_pass(geo, flank=0, steps_per_half_width=40.0):
    """A contact of constant load and slip swept across the whole sun flank."""
    grid = flank_grid(geo, 41)
    r_b = geo.sun.base_radius_m
    a, p0, v_sl, V = 60e-6, 8e8, 0.7, 1.5  # m, Pa, m/s, m/s
    f = geo.flanks[flank]
    rho = f.roll_min_m - 0.002
    h_max = a * r_b / f.roll_min_m
    dt = h_max / V / steps_per_half_width
    n = int((f.roll_max_m + 0.002 - rho) / (V * dt))
    hist = ContactSample.pack(roll=rho + V * dt * np.arange(n), half_width=a, peak=p0, slide=v_sl)
    wacc = integrals_from_history(hist, flank, r_b, V, dt, grid, 41)
    return wacc, dict(a=a, p0=p0, v_sl=v_sl, V=V, r_b=r_b, roll=f.grid(41))


def test_constant_load_pass_is_analytic(geo):
    wacc, c = _constant_pass(geo)
    k, engagements = 1.8e-15, 3.1
    # one pass over every point: mean pressure pi/4 p0; slip 2a |v1 - v2| / v1 with
    # v1 = V rho / r_b the rolling speed of the surface (Eq. 19)
    v_roll = c["V"] * c["roll"] / c["r_b"]
    s = archard.sliding_distance_m(c["a"], v_roll, v_roll - c["v_sl"])
    expected = archard.archard_depth_m(k, math.pi / 4 * c["p0"], s, engagements)
    improved = k * engagements * wear_law("improved").per_pass(wacc, 1.0)[0, 0]
    integral = k * engagements * wear_law("integral").per_pass(wacc, 1.0)[0, 0]
    classic = k * engagements * wear_law("classic").per_pass(wacc, 1.0)[0, 0]
    # the kernel integrates each step exactly for a linearly moving centre: 1e-9
    assert np.allclose(wacc[0, 0, :, WearIntegral.PASSES], 1.0, rtol=1e-9)  # exactly one pass everywhere
    assert np.allclose(improved, expected, rtol=1e-9)
    assert np.allclose(integral, improved, rtol=1e-9)   # constant load: the two coincide
    assert np.allclose(classic, 4 / math.pi * improved, rtol=1e-9)  # peak vs mean pressure


def test_contact_integrals_converge_with_time_step(geo):
    coarse, _ = _constant_pass(geo, steps_per_half_width=0.7)  # steps longer than the zone
    fine, _ = _constant_pass(geo, steps_per_half_width=40.0)
    # exact per-step integration: independent of the step length for a steady contact
    assert np.allclose(coarse[0, 0], fine[0, 0], rtol=1e-9)


@pytest.mark.parametrize("mesh_name", ["sp", "rp"])
def test_worn_pair_contact_equals_numpy_oracle(geo, chen, mesh_name):
    """func_accumulate_pair (through kernel_pair_history) against the NumPy oracle
    wear.reference.pair_contact_integrals: worn radii of curvature, Hertz half-width and
    peak pressure (Eq. 18) and the contact integrals on both flanks of the mesh, on deep
    wear that changes the reduced radius by ~1e-3."""
    n_prof = 41
    mesh = geo.sp if mesh_name == "sp" else geo.rp
    ring = mesh.internal
    grid = flank_grid(geo, n_prof)
    s = np.linspace(0.0, 1.0, n_prof)
    depth = np.array([60e-6, 40e-6, 35e-6, 50e-6])[:, None]  # m, far beyond a wear limit: R must change
    profiles = depth * (0.4 + (2 * s - 1) ** 2)  # [4, n_prof], worn most at root and tip
    V, dt = 2.0, 2.5e-6  # roll speed (m/s) and step (s): 5 um per step, 20-45 steps per half-width
    rho1 = np.arange(mesh.roll_start_m + 1e-4, mesh.roll_end_m - 1e-4, V * dt)  # strictly inside the flanks
    x = (rho1 - rho1[0]) / (rho1[-1] - rho1[0])
    force = 1500.0 + 800.0 * np.sin(7 * x)  # N
    slide = 1.2 * (x - 0.45)  # m/s, through zero near the pitch point, signed
    pairs = PairContact.pack(roll=rho1, force=force, slide=slide)
    mat = chen.material
    e_star = archard.effective_modulus_Pa(mat.youngs_modulus_Pa, mat.poisson_ratio)
    hertz = hertz_constants(e_star, geo.face_width_m, geo.sp.line_of_action_m, geo.rp.line_of_action_m)
    radii = (geo.sun.base_radius_m, geo.ring.base_radius_m, geo.planet.base_radius_m)
    contact, wacc = pair_integrals(pairs, ring, profiles, grid, hertz, radii, V, dt)
    r_b1 = geo.ring.base_radius_m if ring else geo.sun.base_radius_m

    def oracle(prof):
        return pair_contact_integrals(prof, grid, ring, rho1, force, np.abs(slide), mesh.line_of_action_m, r_b1,
                                      geo.planet.base_radius_m, geo.face_width_m, e_star, V, dt)

    a, p0, ref = oracle(profiles)
    # Tolerance 1e-12 relative, point by point: float64 on both sides, the same quantities by
    # different exact formulas (R = r1 r2 / (sgn r2 + r1) against 1/(sgn/r1 + 1/r2); a from the
    # precomputed a^2 / (F R); the kernel's one-arcsine strip area against A(u2) - A(u1); h_j by a
    # reciprocal), so they differ by rounding only: a handful of ulp per operation, summed over
    # the 40-90 steps a point sees, ~1e-15 (measured 4e-15).  1e-12 leaves a margin of 250 and
    # is still 1e9 times below the effect of the wear on R (asserted at the end).  Every point
    # the zone touches gets O(1) strips, so none is a lone near-cancelling edge strip; a point
    # it never touches must be exactly 0 in both (atol=0).
    assert np.allclose(contact[:, ContactSample.HALF_WIDTH], a, rtol=1e-12, atol=0)
    assert np.allclose(contact[:, ContactSample.PEAK], p0, rtol=1e-12, atol=0)
    assert np.array_equal(contact[:, ContactSample.ROLL], rho1)
    assert np.array_equal(contact[:, ContactSample.SLIDE], np.abs(slide))
    f1, f2 = RP_FLANKS if ring else SP_FLANKS
    for f in range(4):
        if f not in (f1, f2):  # the other mesh's flanks are left alone
            assert not wacc[0, f].any() and not ref[f].any()
            continue
        for col in WearIntegral:
            assert ref[f, :, col].any(), (f, col.name)
            assert np.allclose(wacc[0, f, :, col], ref[f, :, col], rtol=1e-12, atol=0), (f, col.name)
    assert ref[f1, :, WearIntegral.PASSES].max() > 0.99  # the history passes the zone over the flank middle
    # the worn radius matters here: on the unworn radii every step's half-width, and the
    # pressure integral of both flanks, differ by ~1e-3, 1e9 times the tolerance
    a0, _, ref0 = oracle(np.zeros_like(profiles))
    assert np.abs(a / a0 - 1).min() > 5e-4
    for f in (f1, f2):
        p_dt, p_dt0 = ref[f, :, WearIntegral.P_DT], ref0[f, :, WearIntegral.P_DT]
        assert np.abs(p_dt0 - p_dt).max() > 5e-4 * np.abs(p_dt).max()


@pytest.fixture(scope="module")
def paper_runs():
    """The paper's set to 8e4 cycles: all flanks, sun only, and without friction."""
    gs = load_gearset("chen2023")
    base = run_coupled(Stage.build(gs), settings=WearSettings(cycle_limit=8e4))
    return {
        "base": base,
        "sun_only": run_coupled(Stage.build(gs), SampleInputs.from_gearset(gs, sun_only=1.0), WearSettings(cycle_limit=8e4)),
        "no_friction": run_coupled(Stage.build(load_gearset("chen2023", ["mesh.friction_coefficient=0"])),
                                   settings=WearSettings(cycle_limit=8e4)),
    }


@pytest.mark.slow  # full-resolution paper runs
def test_wear_never_negative_never_decreases(paper_runs):
    for h in paper_runs.values():
        prof = np.array(h.profiles_m)
        assert np.all(prof >= 0)
        assert np.all(np.diff(prof, axis=0) >= 0)
        assert h.cycles[-1][0] == pytest.approx(8e4, rel=1e-12)


@pytest.mark.slow  # full-resolution paper runs
@pytest.mark.study  # stage-length convergence
def test_stage_length_convergence(paper_runs):
    gs = load_gearset("chen2023")
    half = run_coupled(Stage.build(gs), settings=WearSettings(cycle_limit=8e4, max_increment_m=0.5e-6))
    w1, w2 = paper_runs["base"].profiles_m[-1], half.profiles_m[-1]
    # halving the stage length moves the maximum wear of every flank by < 2 % at 8e4
    rel = np.abs(w2.max(-1) / w1.max(-1) - 1)
    assert np.all(rel < 0.02), rel


@pytest.mark.slow  # full-resolution paper runs
def test_paper_trends(paper_runs, geo):
    h = paper_runs["base"]
    final = h.profiles_m[-1][0]
    # the sun wears most (docs/model.md section 9)
    assert final[0].max() > final[1:].max()
    # least near the pitch line, and not zero
    roll = h.flank_roll_m[0]
    pitch = geo.sun.base_radius_m * math.tan(geo.sun.pressure_angle_rad)
    j = np.argmin(final[0])
    # wear at a point is the mean over the contact passing it, so the minimum is defined to
    # the width of the contact: 2 a r_b / rho in roll at the pitch point (0.29 mm here)
    width = R.contact_width_at_pitch_roll_m(Stage.build(load_gearset("chen2023")))
    assert 0.2e-3 < width < 0.4e-3
    assert abs(roll[j] - pitch) <= width and final[0, j] > 0
    # planet and ring wear are not negligible by 8e4 (> 5 % of the sun's)
    assert final[1:].max(-1).min() > 0.05 * final[0].max()
    # the dedendum maximum moves toward the pitch line as wear grows
    ded = [abs(roll[np.argmax(np.where(roll < pitch, p[0, 0], -1))] - pitch) for p in h.profiles_m[1:]]
    assert ded[-1] < ded[0]
    # loaded stiffness of the double-tooth zone drops with wear; the geometric one hardly
    st = stages_frame(h)
    assert st["loaded_stiffness_sp_mean_N_per_m"].iloc[-1] < 0.9 * st["loaded_stiffness_sp_mean_N_per_m"].iloc[0]
    assert st["mesh_stiffness_sp_mean_N_per_m"].iloc[-1] > 0.99 * st["mesh_stiffness_sp_mean_N_per_m"].iloc[0]
    # higher DTE harmonics grow with wear (the paper's growth of the mesh-force fluctuation is
    # not reproduced by the converged, contact-averaged model: the report says so, computed)
    assert st["dte_sp_h3_m"].iloc[-1] > st["dte_sp_h3_m"].iloc[0]
    # early wear calms the system (DTE std drops first), later it deteriorates
    dte = st["dte_sp_m_std"].to_numpy()
    assert dte[1:4].min() < dte[0] < dte[-1]


@pytest.mark.slow  # full-resolution paper runs
def test_variants_against_paper(paper_runs):
    base, sun_only, nofric = (stages_frame(paper_runs[k]) for k in ("base", "sun_only", "no_friction"))
    # sun-only wear gives a close sun wear depth (within 10 %) but planets and ring stay new
    assert sun_only["wear_max_sun_m"].iloc[-1] == pytest.approx(base["wear_max_sun_m"].iloc[-1], rel=0.1)
    assert sun_only["wear_max_ring_m"].iloc[-1] == 0
    # and the DTE differs (the paper: up to 8.1 %; here more, see results/chen2023)
    assert abs(sun_only["dte_rp_m_std"].iloc[-1] / base["dte_rp_m_std"].iloc[-1] - 1) > 0.02
    # friction raises vibration: sun velocity peak (paper +75.5 %)
    assert base["sun_velocity_x_m_per_s_max"].iloc[0] > 1.3 * nofric["sun_velocity_x_m_per_s_max"].iloc[0]


@pytest.mark.slow  # a batch of 256 to 8e4 cycles
def test_batch_of_256_runs_and_samples_are_independent():
    gs = load_gearset("chen2023")
    from taichi_wear.stage import SampleInputs

    rng = np.random.default_rng(7)
    B = 256
    k = rng.choice(list(archard.TABLE3_WEAR_COEFFICIENT_M2_PER_N.values()), B)
    mu = rng.uniform(0.1, 0.2, B)
    fast = WearSettings(cycle_limit=8e4, max_increment_m=2e-6, steps_per_period=128, n_profile=41,
                        first_settle_periods=10, settle_periods=3, record_periods=2)
    inputs = SampleInputs.from_gearset(gs, B, wear_coefficient_m2_per_N=k, friction_coefficient=mu)
    h = run_coupled(Stage.build(gs), inputs, fast)
    assert np.allclose(h.end_cycles, 8e4)
    for i in (3, 200):
        one = run_coupled(Stage.build(gs), SampleInputs.from_gearset(gs, 1, wear_coefficient_m2_per_N=k[i],
                                                        friction_coefficient=mu[i]), fast)
        assert len(one.profiles_m) <= len(h.profiles_m)
        assert np.array_equal(one.profiles_m[-1][0], h.profiles_m[-1][i])


@pytest.mark.slow  # full-resolution paper runs
def test_reproduction_verdicts_are_computed(paper_runs):
    """Each verdict of the reproduction report follows from its criterion: the trends the
    tests above hold are reproduced, and a regression in a number flips its verdict."""
    from taichi_wear.coupled import reproduce as R

    study = {"stage": Stage.build(load_gearset("chen2023")),
             "all flanks, friction": (paper_runs["base"], stages_frame(paper_runs["base"])),
             "sun only, friction": (paper_runs["sun_only"], stages_frame(paper_runs["sun_only"])),
             "all flanks, no friction": (paper_runs["no_friction"], stages_frame(paper_runs["no_friction"]))}
    m = R.metrics(study)

    def verdicts(mm):
        return {f["paper"]: f["verdict"] for f in R.findings(mm)}

    v = verdicts(m)
    for paper in ("sun wears most", "dedendum and addendum wear most, pitch line least but not zero",
                  "maximum moves toward the pitch line", "planet and ring wear not negligible by 8e4",
                  "sun-only gives close sun wear depth", "early wear calms the system, later it deteriorates",
                  "higher DTE harmonics grow"):
        assert v[paper] == R.REPRODUCED, paper  # asserted as trends in test_paper_trends / test_variants
    # a planet wearing more than the sun is no longer "the sun wears most"
    assert verdicts(dict(m, wear_max_planet_sun_side_m=2 * m["wear_max_sun_m"]))["sun wears most"] == R.NOT_REPRODUCED
    key = "friction raises DTE std (s-p): +54.4 %"
    assert verdicts(dict(m, friction_change_dte_sp_m_std=-0.1))[key] == R.NOT_REPRODUCED
    assert verdicts(dict(m, friction_change_dte_sp_m_std=0.544 * 3))[key] == R.DIRECTION_ONLY
    assert verdicts(dict(m, friction_change_dte_sp_m_std=0.5))[key] == R.REPRODUCED
    key = "fluctuation of mesh force grows with wear"
    assert verdicts(dict(m, mesh_force_sp_N_std_last=0.5 * m["mesh_force_sp_N_std_first"]))[key] == R.NOT_REPRODUCED
    assert verdicts(dict(m, mesh_force_sp_N_std_last=2.0 * m["mesh_force_sp_N_std_first"]))[key] == R.REPRODUCED


def test_contact_averaged_deviation_is_exact_and_well_posed():
    """The deviation a line contact sees: the exact Hertz-weighted mean of the piecewise-linear
    profile (checked against brute-force quadrature); uniform wear is seen as it is; and a
    profile refined under the contact width gives the same mean (the point value would not)."""
    from taichi_wear.layouts import FlankGrid
    from taichi_wear.deviation import contact_averaged_deviation_m

    rng = np.random.default_rng(0)
    x0, dx, n = 1e-3, 1e-4, 41
    grid = FlankGrid.pack(roll0=x0, droll=dx, inv_droll=1 / dx)
    prof = rng.random((2, n)) * 1e-6
    rho, h = np.array([[1.5e-3, 2.33e-3, 1.02e-3]]), np.array([[2.5e-4, 1e-4, 3e-4]])
    got = contact_averaged_deviation_m(prof, grid, rho, h)
    xs = x0 + dx * np.arange(n)
    u = np.linspace(-1, 1, 400001)
    for b in range(2):
        for i in range(3):
            x = rho[0, i] + h[0, i] * u
            w = np.sqrt(1 - u**2) * ((x >= xs[0]) & (x <= xs[-1]))
            # brute force: 4e5 nodes, error ~1e-6 relative near the truncated edge
            assert got[b, i] == pytest.approx((w * np.interp(x, xs, prof[b])).sum() / w.sum(), rel=1e-5)
    flat = np.full((1, n), 3e-6)
    assert np.allclose(contact_averaged_deviation_m(flat, grid, rho, h), 3e-6, rtol=1e-12)
    # a zigzag of the grid scale, refined 4x under a contact 5 cells wide: the mean of the
    # smooth part is kept and the zigzag is averaged away
    fine_dx = dx / 4
    xf = x0 + fine_dx * np.arange(4 * (n - 1) + 1)
    smooth = 1e-6 * (xf - x0) / (xf[-1] - x0)
    zig = smooth + 2e-7 * (-1.0) ** np.arange(len(xf))
    gf = FlankGrid.pack(roll0=x0, droll=fine_dx, inv_droll=1 / fine_dx)
    r, hh = np.array([[2.5e-3]]), np.array([[2.5e-4]])
    mean_smooth = contact_averaged_deviation_m(smooth[None], gf, r, hh)[0, 0]
    mean_zig = contact_averaged_deviation_m(zig[None], gf, r, hh)[0, 0]
    assert abs(mean_zig - mean_smooth) < 0.05 * 2e-7  # the point value would differ by up to 2e-7
    assert mean_smooth == pytest.approx(1e-6 * (2.5e-3 - x0) / (xf[-1] - x0), rel=1e-9)  # linear: its centre


def test_contact_average_holds_to_the_exact_segment_integral():
    """The Hertz-zone average by prefix sums and Gauss-Chebyshev nodes (a cost that does not grow
    with the flank grid) against the exact segment-by-segment integral (the oracle,
    taichi_wear/deviation/reference.py) on flank grids of 161 to 1281 points, half-widths in roll
    of 1/120 to 1/30 of the flank (those of mesh_tables on chen2023) and zones that overhang
    either flank end; narrow zones, zones off the flank, flat and linear profiles exactly."""
    from taichi_wear.deviation import contact_averaged_deviation_m
    from taichi_wear.deviation.reference import contact_averaged_deviation_exact_m
    from taichi_wear.layouts import FlankGrid

    rng = np.random.default_rng(3)
    x0, length = 4.2e-3, 9.6e-3
    for n in (161, 321, 641, 1281):
        dx = length / (n - 1)
        grid = FlankGrid.pack(roll0=x0, droll=dx, inv_droll=1 / dx)
        s = np.arange(n) / (n - 1)
        # a worn-like profile: smooth, a peak of the Hertz width at the root end, a kink mid-flank
        # and a tip ramp, plus grid-scale roughness
        prof = 1e-6 * (2 + np.sin(2.3 * s + 0.4) + s**2 + 3 * np.clip(1 - np.abs(s - 0.012) / 0.012, 0, None)
                       + 2 * np.clip((s - 0.97) / 0.03, 0, None) + np.abs(s - 0.4))
        prof = prof[None] * np.array([[1.0], [0.5]]) + 2e-8 * rng.standard_normal((2, n))
        rho = x0 + length * np.linspace(-0.01, 1.01, 257)[None]
        h = length * rng.uniform(1 / 120, 1 / 30, (2, 257))
        got = contact_averaged_deviation_m(prof, grid, rho, h)
        exact = contact_averaged_deviation_exact_m(prof, grid, rho, h)
        # 16 nodes: the rule's error falls as n^-4 (G, the second prefix integral, is C2; its third
        # derivative jumps where the profile kinks); measured 3.2e-6 to 4.3e-6 of max |e| here
        # over the four grids and 2e-6 to 3.5e-6 on worn chen2023 profiles (8 nodes: 7e-5), so
        # 1e-5 leaves a factor 2 of margin and is 10x under the 1e-4 aimed at (1 nm of a 10 um
        # profile error, against micrometre wear increments per stage)
        assert np.abs(got - exact).max() < 1e-5 * np.abs(prof).max(), n
        # zones under half a cell each side (and h = 0), a zone off the flank: exact, or the point value
        ends = [[x0 - 0.3 * dx, x0 + length + 0.2 * dx, x0 - 0.1, x0 + 7.5 * dx]]
        rho_n = np.concatenate([rho[:, ::16], ends], axis=1)
        h_n = np.concatenate([dx * rng.uniform(0.0, 0.5, (2, rho_n.shape[1] - 1)), np.zeros((2, 1))], axis=1)
        assert np.allclose(contact_averaged_deviation_m(prof, grid, rho_n, h_n),
                           contact_averaged_deviation_exact_m(prof, grid, rho_n, h_n), rtol=1e-12, atol=0)
        # a linear profile: G is cubic, integrated exactly, in the zone and across the flank ends
        lin = 1e-6 * (1.0 + 2.0 * s)[None]
        assert np.allclose(contact_averaged_deviation_m(lin, grid, rho, h[:1]),
                           contact_averaged_deviation_exact_m(lin, grid, rho, h[:1]), rtol=1e-12, atol=0)


def test_the_pressure_strip_is_the_area_under_the_half_disc():
    """func_half_disc_strip(u1, u2) = int_u1^u2 sqrt(1 - x^2) dx against the closed form
    A(u2) - A(u1), A(u) = (u sqrt(1 - u^2) + asin u) / 2, at strips of every place in the zone
    and widths from 1e-4 to half the half-width, on both sides of its series threshold (an angle
    of 0.05).  Tolerance: rounding, a few ulp of the strip; the closed form's own cancellation
    for a narrow strip is covered by an absolute term of 1e-15 of the half disc's area."""
    from taichi_wear.backend import ensure_init, ti
    from taichi_wear.wear.kernels import func_half_disc_strip

    ensure_init()

    @ti.kernel
    def strips(u: ti.types.ndarray(dtype=ti.f64, ndim=2), out: ti.types.ndarray(dtype=ti.f64, ndim=1)):
        for i in range(u.shape[0]):
            out[i] = func_half_disc_strip(u[i, 0], u[i, 1])

    rng = np.random.default_rng(5)
    centre = rng.uniform(-1, 1, 20000)
    # the kernel's strips are one interval's sweep (0.08 of the half-width at 512 steps); a strip
    # near the whole disc is ill-conditioned in the one-arcsine form (asin near 1)
    width = 10.0 ** rng.uniform(-4, np.log10(0.5), centre.size)
    u = np.clip(np.stack([centre - width / 2, centre + width / 2], 1), -1, 1)
    got = np.zeros(len(u))
    strips(np.ascontiguousarray(u), got)
    A = lambda v: 0.5 * (v * np.sqrt(1 - v * v) + np.arcsin(v))
    assert np.allclose(got, A(u[:, 1]) - A(u[:, 0]), rtol=1e-13, atol=1e-15 * np.pi / 2)


def test_ab2_stage_update_is_second_order():
    """The stage rate extrapolates the last two rates linearly: exact for a rate linear in
    cycles (the mean over the stage is the rate at its midpoint), bounded, never negative."""
    from taichi_wear.coupled.loop import stage_rate

    r0, r1 = np.full((1, 4, 3), 2.0), np.full((1, 4, 3), 1.5)  # rate falling 0.5 per 100 cycles
    dN_prev, dN = np.array([100.0]), np.array([60.0])
    got = stage_rate(r1, r0, dN, dN_prev)
    assert np.allclose(got, 1.5 - 0.5 * 30 / 100, rtol=1e-14)  # rate at the stage midpoint
    # a long stage after a short one extrapolates only two previous stage lengths ahead
    assert np.allclose(stage_rate(r1, r0, np.array([1e4]), dN_prev), 1.5 - 0.5 * 200 * 0.5 / 100, rtol=1e-14)
    assert np.all(stage_rate(r1, np.full((1, 4, 3), 4.0), np.array([1e4]), dN_prev) == 0.0)  # clipped: never shrinks
    assert stage_rate(r1, None, dN, None) is r1


def test_relaxed_stage_update_integrates_a_linear_self_relief_exactly():
    """A flank point whose rate falls linearly with its own depth, de/dlam = a - c e (the stiff
    self-relief of docs/model.md section 6), is integrated exactly by the relaxed update at any
    sequence of stage lengths, a stage five times the last included, once the last stage gave
    the secant; AB2 overshoots it and, at c dN > 1, oscillates.  Where the rate rose the update
    is AB2's; it is never negative."""
    from taichi_wear.coupled.loop import relaxed_stage_rate, stage_rate

    a, c = 2.0, 0.5  # rate [m per unit lam] at e = 0 and its fall per metre of own wear [1 / unit lam]
    exact = lambda lam: a / c * (1.0 - np.exp(-c * lam))  # e(lam) from e(0) = 0
    rate_at = lambda e: np.full((1, 4, 3), a - c * e)
    sequences = {"short": [0.1] * 12, "long": [3.0] * 12,  # c dN 0.05 and 1.5 (past AB2's stability limit)
                 "varying": [0.3, 1.0, 0.4, 2.5, 0.2, 1.0, 4.0, 0.5, 3.0]}  # 0.2 -> 1.0 and 0.5 -> 3.0: past 2x
    for name, lengths in sequences.items():
        e, lam, prev, dN_prev, step = 0.0, 0.0, None, None, None
        e_ab2, prev_ab2 = 0.0, None
        for i, dN in enumerate(lengths):
            r = rate_at(e)
            if prev is None:  # the first stage: exact from the exact state, as the loop has no secant yet
                e_new = exact(dN)
            else:
                e_new = e + dN * relaxed_stage_rate(r, prev, np.array([dN]), np.array([dN_prev]), step)[0, 0, 0]
            r_ab2 = rate_at(e_ab2)
            e_ab2_new = exact(dN) if prev_ab2 is None else \
                e_ab2 + dN * stage_rate(r_ab2, prev_ab2, np.array([dN]), np.array([dN_prev]))[0, 0, 0]
            prev, step = r, np.full((1, 4, 3), e_new - e)  # the loop's prev_step: the last stage's increment
            prev_ab2, e, e_ab2, lam, dN_prev = r_ab2, e_new, e_ab2_new, lam + dN, dN
            # rounding only: the secant of a linear rate is its slope (to ~1e-8 of it late in the
            # long run, where it multiplies a rate of ~1e-7), phi(z) evaluated by expm1
            assert abs(e - exact(lam)) <= 1e-13 * a / c, (name, i)
        if name == "long":
            assert abs(e_ab2 - exact(lam)) > 0.1 * a / c  # AB2 at c dN = 1.5 is far off (unstable)
    # a rising rate: the AB2 extrapolation itself
    r0, r1 = np.full((1, 4, 3), 1.5), np.full((1, 4, 3), 2.0)
    dN, dN_prev, step = np.array([60.0]), np.array([100.0]), np.full((1, 4, 3), 175.0)
    assert np.array_equal(relaxed_stage_rate(r1, r0, dN, dN_prev, step), stage_rate(r1, r0, dN, dN_prev))
    # a point that did not wear over the last stage has no secant: AB2 as well
    falling = relaxed_stage_rate(r0, r1, dN, dN_prev, np.zeros((1, 4, 3)))
    assert np.array_equal(falling, stage_rate(r0, r1, dN, dN_prev))
    # never negative, however steep the fall (z clipped at -1e3: a floor of 1e-3 of the stage-start
    # rate, where the exact mean would be 1 / |z|, smaller still)
    steep = relaxed_stage_rate(np.full((1, 4, 3), 1e-3), np.full((1, 4, 3), 5.0), np.array([1e4]), dN_prev,
                               np.full((1, 4, 3), 1e-9))
    assert np.all(steep > 0) and np.all(steep <= 1e-3)
    # a finished sample (dN = 0) keeps the stage-start rate, finite
    assert np.array_equal(relaxed_stage_rate(r0, r1, np.array([0.0]), dN_prev, step), r0)
    assert relaxed_stage_rate(r1, None, dN, None, None) is r1


def test_planet_0_stands_for_every_planet_in_a_symmetric_set():
    """Cyclic symmetry (docs/model.md section 10): in the steady response every planet's two
    meshes put on the sun's, the ring's and the planet flanks what planet 0's put there, so
    planet 0's integrals x N equal every planet's up to the unsymmetric remainder of the settling
    transient, which decays (measured: 9e-3 of the largest value after 3 settling periods, 7e-5
    after 20, 2e-7 after 40; the schedule, whose steps sit at other phases of each planet's
    mesh, adds nothing measurable), so 1e-6 after 40.  A set whose sun bearing is not isotropic
    is not cyclically symmetric."""
    from taichi_wear.dynamics.simulate import DynamicsProblem, mesh_tables

    gs = load_gearset("chen2023")
    stage = Stage.build(gs)
    rng = np.random.default_rng(3)
    dev = np.zeros((1, 4, 161))
    dev[0] = 2e-6 * rng.random((4, 161)) * np.linspace(1.0, 0.0, 161)  # a worn, uneven profile
    inputs = SampleInputs.from_gearset(gs, 1, friction_coefficient=0.12)
    force = stage.planet_load_N_per_Nm * inputs.input_torque_Nm
    runs = []
    for one in (False, True):
        p = DynamicsProblem(stage, mesh_tables(stage, dev, contact_load_N=force), inputs)
        p.run(40, 0, 512)
        runs.append(p.run(1, 1, 512, deviation_m=dev, wear_model=None, one_planet=one).extras["wear_integrals"])
    every, one = runs
    for col in (WearIntegral.P_DT, WearIntegral.DT, WearIntegral.SLIDE_DT):
        a, b = every[..., col], gs.n_planets * one[..., col]
        assert a.max() > 0
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-6 * a.max(), err_msg=col.name)
    assert not np.array_equal(every, gs.n_planets * one)  # they are computed apart
    from dataclasses import replace

    from taichi_wear.dynamics.model import build_model

    m = build_model(stage)
    k = m.bearing_k.copy()
    k[0, 1] *= 2.0  # a sun bearing stiffer in y than in x
    assert m.cyclically_symmetric and not replace(m, bearing_k=k).cyclically_symmetric


def test_settling_at_half_the_steps_is_converged():
    """The settling periods after each profile update take their own, coarser RK4 step
    (``settle_steps_per_period`` 256 against the recorded periods' 512): their state only starts
    the recorded period.  At the convergence study's five samples (mu 0.05-0.30, to 8 um) settling
    at 512 instead moves life by 0.007 % at most (docs/model.md section 10); 0.02 % is three times
    that and a fifth of the study's 0.1 % criterion.  Settling at the recorded step runs the one
    launch of before."""
    from dataclasses import replace

    from taichi_wear.coupled.convergence import STUDY_FRICTION, study_inputs

    gs = load_gearset("chen2023")
    stage = Stage.build(gs)
    base = WearSettings(wear_limit_m=8e-6, cycle_limit=1e9)
    assert base.settle_steps_per_period == 256 and base.steps_per_period == 512
    coarse = run_coupled(stage, study_inputs(gs), base)
    fine = run_coupled(stage, study_inputs(gs), replace(base, settle_steps_per_period=512))
    rel = np.abs(coarse.life_cycles / fine.life_cycles - 1)
    assert len(rel) == len(STUDY_FRICTION) and np.all(np.isfinite(rel))
    assert np.all(rel < 2e-4), rel
    assert np.any(rel > 0)  # the coarse settling is really on
