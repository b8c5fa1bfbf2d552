"""Lubricated wear (docs/model.md section 14): the oil at its temperature, the film thickness of a
line contact, the share of the load the asperities carry, and the coupled loop with them.

The film is held to an independent calculation written out here, its exponents by finite ratios,
the kernel's film to the host's; the coupled loop to its limits: lambda -> 0 is the dry law, a
film far thicker than the roughness wears nothing, k stays an exact scale, and life rises with
the viscosity and falls with the oil temperature."""

import math
from dataclasses import replace

import numpy as np
import pytest

from taichi_wear.coupled.loop import run_coupled
from taichi_wear.coupled.settings import WearSettings
from taichi_wear.deviation import flank_grid
from taichi_wear.gearset import load_gearset
from taichi_wear.layouts import FilmContact, FilmStat, PairContact, WearIntegral
from taichi_wear.stage import SampleInputs, Stage

from .test_campaign import COARSE_SIMULATION
from taichi_wear.wear import archard
from taichi_wear.wear import lubrication as lub
from taichi_wear.wear.kernels import pair_integrals

OIL = lub.VG220_MINERAL_OVERRIDES
# a coarse but complete coupled run (as tests/test_k_scaling.py): the limits below are identities
# of the loop, not of its resolution
FAST = WearSettings(cycle_limit=1e7, wear_limit_m=3e-6, n_profile=41, steps_per_period=256,
                    first_settle_periods=3, settle_periods=1, max_increment_m=1e-6)


@pytest.fixture(scope="module")
def oiled():
    return Stage.build(load_gearset("chen2023", OIL))


# --- the oil ------------------------------------------------------------------------------

def test_walther_passes_through_both_viscosities_and_matches_astm_d341_by_hand():
    nu = lub.kinematic_viscosity_mm2_per_s(220.0, 19.0, np.array([40.0, 100.0]))
    assert nu == pytest.approx([220.0, 19.0], rel=1e-12)
    # ASTM D341 written out: log log (nu + 0.7) linear in log T, here interpolated at 70 C
    z = lambda v: math.log10(math.log10(v + 0.7))  # noqa: E731
    t40, t100, t70 = (math.log10(t + 273.15) for t in (40.0, 100.0, 70.0))
    z70 = z(220.0) + (z(19.0) - z(220.0)) * (t70 - t40) / (t100 - t40)
    assert lub.kinematic_viscosity_mm2_per_s(220.0, 19.0, 70.0) == pytest.approx(10 ** 10 ** z70 - 0.7, rel=1e-12)
    assert 45 < 10 ** 10 ** z70 - 0.7 < 60  # an ISO VG 220 gear oil at 70 C: ~50 mm^2/s
    T = np.linspace(0.0, 150.0, 31)
    assert np.all(np.diff(lub.kinematic_viscosity_mm2_per_s(220.0, 19.0, T)) < 0)


def test_gold_pressure_viscosity_of_a_mineral_oil_is_not_the_transposed_one():
    # Gold et al. (2001): alpha = 9.904 nu^0.139 GPa^-1; 18.8 GPa^-1 at 100 mm^2/s
    assert lub.pressure_viscosity_Pa_inv(100.0) == pytest.approx(9.904e-9 * 100.0**0.139, rel=1e-14)
    assert lub.pressure_viscosity_Pa_inv(100.0) == pytest.approx(18.8e-9, rel=2e-3)
    # mineral oils lie at ~15-25 GPa^-1 over gear-oil viscosities (Stachowiak & Batchelor, Table 2.3:
    # a heavy machine oil 17.6-25 GPa^-1); the transposed constants (s = 1.390, t = 0.9904) give
    # 4x that at 50 mm^2/s
    nu = np.array([20.0, 50.0, 220.0])
    alpha = lub.pressure_viscosity_Pa_inv(nu)
    assert np.all((alpha > 12e-9) & (alpha < 25e-9))
    assert 1.390e-9 * 50.0**0.9904 / lub.pressure_viscosity_Pa_inv(50.0) > 3.5


def test_a_thicker_or_other_oil_needs_its_alpha():
    from taichi_wear.errors import SpecError

    with pytest.raises(SpecError, match="pressure_viscosity_Pa_inv"):
        load_gearset("chen2023", list(OIL) + ["lubricant.oil_type='pao'"])
    with pytest.raises(SpecError, match="kinematic_viscosity_100C"):
        load_gearset("chen2023", list(OIL) + ["lubricant.kinematic_viscosity_100C_mm2_per_s=300.0"])
    assert load_gearset("chen2023", list(OIL) + ["lubricant.oil_type='pao'",
                                                 "lubricant.pressure_viscosity_Pa_inv=1.4e-8"]).lubricant.oil_type == "pao"


# --- the film -----------------------------------------------------------------------------

ETA, ALPHA, E1, NU1 = 0.05, 1.7e-8, 207e9, 0.29   # Pa s, 1/Pa, Pa, -
R, U, W = 4.7e-3, 1.0, 5.3e4                       # m, m/s, N/m: the pitch point of chen2023's sun-planet mesh


def test_central_film_thickness_against_pan_and_hamrock_written_out():
    e_prime = 2.0 / ((1 - NU1**2) / E1 + (1 - NU1**2) / E1)  # E' with the factor 2
    assert lub.reduced_modulus_Pa(archard.effective_modulus_Pa(E1, NU1)) == pytest.approx(e_prime, rel=1e-15)
    Ud, G, Wd = ETA * U / (e_prime * R), ALPHA * e_prime, W / (e_prime * R)
    h_ref = R * 2.922 * Wd**-0.166 * Ud**0.692 * G**0.470  # Pan & Hamrock (1989) central film
    h = lub.central_film_thickness_m(ETA, ALPHA, e_prime, R, U, W)
    assert h == pytest.approx(h_ref, rel=1e-13)
    assert 0.1e-6 < h < 1e-6  # a gear contact's film: tenths of a micrometre
    # the exponents, by finite ratios
    for arg, exp in ((0, 0.692), (1, 0.470), (3, 0.474), (4, 0.692), (5, -0.166)):
        args = [ETA, ALPHA, e_prime, R, U, W]
        args[arg] *= 2.0
        assert lub.central_film_thickness_m(*args) / h == pytest.approx(2.0**exp, rel=1e-12)
    # the kernel's form: lambda = c u^0.692 R^0.474 F^-0.166 with the load F = w' b
    b, sigma = 0.02, 0.5e-6
    c = lub.film_coefficient(ETA, ALPHA, e_prime, b, sigma)
    assert c * U**lub.PH_U * R**lub.PH_R * (W * b) ** lub.PH_W == pytest.approx(h / sigma, rel=1e-13)
    # Pan & Hamrock's minimum film lies below the central one (by ~25 % at gear loads)
    assert 0.6 < lub.min_film_thickness_m(ETA, ALPHA, e_prime, R, U, W) / h < 0.9


def test_asperity_share_limits_and_the_iso_lambda():
    assert lub.asperity_load_share(0.0) == 1.0
    assert lub.asperity_load_share(1.0) == pytest.approx(math.exp(-2.32), rel=1e-14)
    assert 1.0 - lub.asperity_load_share(1e-12) < 1e-10  # the dry law at lambda -> 0
    lam = np.linspace(0.0, 6.0, 61)
    assert np.all(np.diff(lub.asperity_load_share(lam)) < 0)
    # equal Gaussian surfaces: ISO/TS 6336-22's lambda_GF = h / Ra_mean is sqrt(pi) x this lambda
    ra = 0.4e-6
    rq = lub.RQ_PER_RA_GAUSSIAN * ra
    assert lub.iso_lambda_per_lambda(rq, rq, ra, ra) == pytest.approx(math.sqrt(math.pi), rel=1e-14)


@pytest.mark.parametrize("mesh_name", ["sp", "rp"])
def test_the_kernel_film_is_the_host_film(geo, chen, mesh_name):
    """func_film at every step of a loaded pair (through kernel_pair_history) against the host's
    h_c / sigma from the nominal radii, the entrainment speed and the load, on the external and
    the internal (concave ring) mesh; the wear integrals carry the asperity share of the pressure
    and the film statistics sum the load on both flanks of the mesh."""
    n_prof, V, dt = 41, 2.0, 2.5e-6
    mesh = geo.sp if mesh_name == "sp" else geo.rp
    ring = mesh.internal
    grid = flank_grid(geo, n_prof)
    rho1 = np.arange(mesh.roll_start_m + 1e-4, mesh.roll_end_m - 1e-4, V * dt)
    force = 1200.0 + 300.0 * np.sin(np.linspace(0, 6, len(rho1)))
    pairs = PairContact.pack(roll=rho1, force=force, slide=0.8 * (rho1 - rho1.mean()) / (rho1[-1] - rho1[0]))
    e_star = archard.effective_modulus_Pa(chen.material.youngs_modulus_Pa, chen.material.poisson_ratio)
    hertz = archard.hertz_constants(e_star, geo.face_width_m, geo.sp.line_of_action_m, geo.rp.line_of_action_m)
    radii = (geo.sun.base_radius_m, geo.ring.base_radius_m, geo.planet.base_radius_m)
    e_prime = lub.reduced_modulus_Pa(e_star)
    sigma = 0.7e-6
    c = lub.film_coefficient(ETA, ALPHA, e_prime, geo.face_width_m, sigma)
    zero = np.zeros((4, n_prof))
    dry, wdry = pair_integrals(pairs, ring, zero, grid, hertz, radii, V, dt)
    wet, wwet, film, stat = pair_integrals(pairs, ring, zero, grid, hertz, radii, V, dt, film=c, with_film=True)
    if ring:  # the ring's concave flank: rho2 = rho1 - L, 1/R = 1/rho2 - 1/rho1
        rho2 = rho1 - mesh.line_of_action_m
        R_ = rho1 * rho2 / (rho1 - rho2)
        r_b1, flanks = geo.ring.base_radius_m, (3, 2)
    else:
        rho2 = mesh.line_of_action_m - rho1
        R_ = rho1 * rho2 / (rho1 + rho2)
        r_b1, flanks = geo.sun.base_radius_m, (0, 1)
    u = lub.entrainment_speed_m_per_s(V, rho1, r_b1, rho2, geo.planet.base_radius_m)
    h = lub.central_film_thickness_m(ETA, ALPHA, e_prime, R_, u, force / geo.face_width_m)
    # 1e-12: the same formula, three logarithms and an exponential against powers
    assert film[:, FilmContact.LAMBDA] == pytest.approx(h / sigma, rel=1e-12)
    phi = lub.asperity_load_share(h / sigma)
    assert film[:, FilmContact.ASPERITY_SHARE] == pytest.approx(phi, rel=1e-12)
    # the Hertz contact itself is the dry one (to rounding: fast math compiles the two kernels apart)
    np.testing.assert_allclose(wet, dry, rtol=1e-14, atol=0)
    # the integral law on the asperities' pressure: int phi p v dt (phi nearly constant over a step)
    ratio = (wwet[0, flanks[0], :, WearIntegral.P_SLIDE_DT].sum()
             / wdry[0, flanks[0], :, WearIntegral.P_SLIDE_DT].sum())
    assert phi.min() < ratio < phi.max()
    np.testing.assert_allclose(wwet[..., WearIntegral.DT], wdry[..., WearIntegral.DT], rtol=1e-12, atol=0)
    # every step's load counted once on each of the two flanks, at its centre's grid point
    for f in flanks:
        assert stat[0, f, :, FilmStat.LOAD_DT].sum() == pytest.approx(force.sum() * dt, rel=1e-12)
        assert np.nanmin(stat[0, f, :, FilmStat.LAMBDA_MIN]) == pytest.approx((h / sigma).min(), rel=1e-12)


# --- the coupled loop -----------------------------------------------------------------------

def test_lambda_to_zero_is_the_dry_law():
    dry = Stage.build(load_gearset("chen2023"))
    wet = Stage.build(load_gearset("chen2023", OIL))
    kw = dict(wear_coefficient_m2_per_N=1.7e-15, friction_coefficient=0.14)
    hd = run_coupled(dry, SampleInputs.from_gearset(dry.gearset, 1, **kw), FAST)
    # a viscosity 1e-30 of the oil's: lambda ~ 1e-21, the asperities carry 1 - 1e-20 of the load
    same_stages = replace(FAST, lubricated_max_increment_m=FAST.max_increment_m)  # the dry law's stage rule
    hw = run_coupled(wet, SampleInputs.from_gearset(wet.gearset, 1, viscosity_factor=1e-30, **kw), same_stages)
    assert hw.rows[0]["lambda_min"][0] < 1e-18
    assert hw.rows[0]["asperity_load_share_sun"][0] == 1.0
    # 1e-9: the lubricated kernel computes the same integrals by a differently compiled expression
    # (fast math reassociates the extra factor 1.0), ~1e-13 per stage over ~10 stages
    assert hw.life_cycles[0] == pytest.approx(hd.life_cycles[0], rel=1e-9)
    for a, b in zip(hd.profiles_m, hw.profiles_m):
        np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9 * a.max())


def test_a_thick_film_wears_nothing_and_the_samples_are_censored(oiled):
    # viscosity x 100 on flanks 10x smoother: lambda ~ 100, phi = exp(-2.32 x 87) ~ 1e-88
    inputs = SampleInputs.from_gearset(oiled.gearset, 2, viscosity_factor=100.0, roughness_scale=0.1)
    h = run_coupled(oiled, inputs, FAST)
    assert np.isnan(h.life_cycles).all() and not h.diverged.any()
    assert h.end_cycles == pytest.approx(FAST.cycle_limit, rel=1e-12)  # k N_limit / k: one rounding
    assert h.rows[0]["lambda_min"].min() > 50
    assert h.profiles_m[-1].max() < 1e-15


def test_k_is_still_a_scale_with_lubrication(oiled):
    k = np.array([1.7e-15, 3.4e-15])
    h = run_coupled(oiled, SampleInputs.from_gearset(oiled.gearset, 2, wear_coefficient_m2_per_N=k,
                                                     oil_temperature_C=90.0), FAST)
    assert not np.isnan(h.life_cycles).any()
    # 1e-12: the history in k N is the same, cycles = k N / k rounds once (tests/test_k_scaling.py)
    assert h.life_cycles[0] / h.life_cycles[1] == pytest.approx(2.0, rel=1e-12)


def test_life_rises_with_viscosity_and_falls_with_oil_temperature(oiled):
    gs = oiled.gearset
    hot = run_coupled(oiled, SampleInputs.from_gearset(gs, 3, oil_temperature_C=[60.0, 80.0, 100.0]), FAST)
    assert np.all(np.diff(hot.life_cycles) < 0), hot.life_cycles
    lam = hot.rows[0]["lambda_min"]
    assert np.all(np.diff(lam) < 0)
    thick = run_coupled(oiled, SampleInputs.from_gearset(gs, 3, oil_temperature_C=100.0,
                                                         viscosity_factor=[0.5, 1.0, 2.0]), FAST)
    assert np.all(np.diff(thick.life_cycles) > 0), thick.life_cycles
    # the dry paper model is the shortest life of all
    dry = Stage.build(load_gearset("chen2023"))
    hd = run_coupled(dry, SampleInputs.from_gearset(dry.gearset, 1), FAST)
    assert hd.life_cycles[0] < hot.life_cycles.min()


def test_stage_rows_carry_the_film(oiled):
    from taichi_wear.coupled.history import profiles_frame, stages_frame

    h = run_coupled(oiled, SampleInputs.from_gearset(oiled.gearset, 1), FAST)
    st = stages_frame(h)
    for f in ("sun", "planet_sun_side", "planet_ring_side", "ring"):
        share = st[f"asperity_load_share_{f}"]
        assert ((share > 0) & (share < 1)).all()
    assert (st["lambda_min"] == st[[c for c in st if c.startswith("lambda_min_")]].min(axis=1)).all()
    prof = profiles_frame(h)
    # lambda along the path: every point of every flank that a contact centre crossed
    assert prof["lambda_min"].notna().mean() > 0.9
    for f in ("sun", "planet_sun_side", "planet_ring_side", "ring"):
        per_stage = prof[prof["flank"] == f].groupby("stage")["lambda_min"].min()
        assert per_stage.to_numpy() == pytest.approx(st[f"lambda_min_{f}"].to_numpy(), rel=1e-15)


# --- campaigns ------------------------------------------------------------------------------

LUBRICATED_SPEC = """
name = "oiled"
samples = 4
seed = 7
sampling = "lhs"
[gearset]
name = "chen2023"
[gearset.overrides]
"lubricant.kinematic_viscosity_40C_mm2_per_s" = 220.0
"lubricant.kinematic_viscosity_100C_mm2_per_s" = 19.0
"lubricant.temperature_C" = 70.0
[inputs.oil_temperature_C]
distribution = "uniform"
low = 60.0
high = 100.0
[inputs.roughness_scale]
distribution = "lognormal"
median = 1.0
sigma = 0.2
[life]
wear_limit_m = 2e-6
cycle_limit = 1e6
""" + COARSE_SIMULATION + """[outputs]
milestones = [1e4]
[execution]
histories_per_shard = 4
"""


def test_a_campaign_over_oil_temperature_and_roughness(tmp_path):
    import pandas as pd
    from typer.testing import CliRunner

    from taichi_wear.cli import app

    spec = tmp_path / "oiled.toml"
    spec.write_text(LUBRICATED_SPEC)
    r = CliRunner().invoke(app, ["campaign", str(spec), "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    samples = pd.read_parquet(tmp_path / "oiled" / "samples.parquet")
    stages = pd.read_parquet(tmp_path / "oiled" / "stages")
    assert samples["oil_temperature_C"].between(60, 100).all()
    assert (samples["status"] == "ok").all()
    # every sample its own history (no k scale to share), the film read at the milestone by the one rule
    assert samples["lambda_min_at_10000"].notna().all()
    first = stages[stages["stage"] == 0].set_index("sample_id")
    assert (samples.set_index("sample_id")["lambda_min_at_10000"] > 0).all()
    # a hotter oil carries a thinner film: the rank order of lambda at the start follows -T/roughness
    t = samples.set_index("sample_id")
    lam0 = first["lambda_min"].loc[t.index].to_numpy()
    stage = Stage.build(load_gearset("chen2023", OIL))
    c = stage.film_coefficients(SampleInputs.from_gearset(stage.gearset, len(t), oil_temperature_C=t["oil_temperature_C"],
                                                          roughness_scale=t["roughness_scale"]))[:, 1]
    # lambda_min = c x (u^0.692 R^0.474 F^-0.166 at the point of least film): the same point and
    # nearly the same load in every sample, so lambda_min / c agrees to the dynamic load's share (~3 %)
    q = lam0 / c
    assert q.max() / q.min() < 1.05, q


def test_film_inputs_on_a_dry_gear_set_are_refused_in_one_line(tmp_path):
    from typer.testing import CliRunner

    from taichi_wear.cli import app

    text = LUBRICATED_SPEC.split("[gearset.overrides]")[0] + "[inputs.oil_temperature_C]" + \
        LUBRICATED_SPEC.split("[inputs.oil_temperature_C]")[1]
    spec = tmp_path / "dry.toml"
    spec.write_text(text)
    r = CliRunner().invoke(app, ["campaign", str(spec), "--out", str(tmp_path / "out")])
    assert r.exit_code == 2
    assert "inputs.oil_temperature_C" in r.output and "[lubricant]" in r.output
    assert len(r.output.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("override, key", [
    ("lubricant.temperature_C=400.0", "lubricant.temperature_C"),
    ("lubricant.kinematic_viscosity_40C_mm2_per_s=-5.0", "lubricant.kinematic_viscosity_40C_mm2_per_s"),
    ("surface.sun_roughness_m=0.4", "surface.sun_roughness_m"),
    ("lubricant.pressure_viscosity_Pa_inv=2.1e-5", "lubricant.pressure_viscosity_Pa_inv"),
])
def test_an_oil_or_a_surface_out_of_its_physical_range_is_refused(tmp_path, override, key):
    from typer.testing import CliRunner

    from taichi_wear.cli import app

    r = CliRunner().invoke(app, ["simulate", *sum((["--set", o] for o in OIL), []), "--set", override,
                                 "--out", str(tmp_path / "out")])
    assert r.exit_code == 2, r.output
    assert key in r.output and len(r.output.strip().splitlines()) == 1, r.output
    assert not (tmp_path / "out").exists()


def test_simulate_in_oil_reports_the_film(tmp_path):
    import json

    from typer.testing import CliRunner

    from taichi_wear.cli import app

    out = tmp_path / "sim"
    r = CliRunner().invoke(app, ["simulate", *sum((["--set", o] for o in OIL), []), "--cycles", "2e4", "--n-profile", "41",
                                 "--steps", "256", "--out", str(out)])
    assert r.exit_code == 0, r.output
    summ = json.loads((out / "summary.json").read_text())["lubrication"]
    assert summ["nu_mm2_per_s"] == pytest.approx(lub.kinematic_viscosity_mm2_per_s(220.0, 19.0, 70.0), rel=1e-12)
    assert 0 < summ["lambda_min"]["start"] < 1 and 0 < summ["asperity_load_share"]["sun"]["start"] < 1
    assert (out / "film_and_wear.png").stat().st_size > 10_000
    import pandas as pd

    assert pd.read_parquet(out / "profiles.parquet")["lambda_min"].notna().any()


def test_planets_wearing_apart_each_have_their_film():
    """The film reductions of the loop with a row per planet (P = 4, pin errors; a synthetic
    FilmStat array, so no new kernel variant compiles): each planet flank's own lambda_min and
    asperity share, the flank's least film the least of its planets', the shares load-weighted."""
    from taichi_wear.coupled.loop import _film_row, _lambda_profile

    rng = np.random.default_rng(3)
    B, P, n = 2, 4, 7
    film = np.zeros((B * P, 4, n, FilmStat.size()))
    film[..., FilmStat.LAMBDA_MIN] = rng.uniform(0.2, 2.0, film.shape[:-1])
    film[..., FilmStat.LOAD_DT] = rng.uniform(1.0, 2.0, film.shape[:-1])
    film[..., FilmStat.ASPERITY_LOAD_DT] = film[..., FilmStat.LOAD_DT] * rng.uniform(0.1, 0.9, film.shape[:-1])
    film[1, 2, 3, FilmStat.LOAD_DT] = 0.0  # a point no contact centre came to: not a film
    film[1, 2, 3, FilmStat.LAMBDA_MIN] = np.inf
    row = _film_row(film, P)
    f = film.reshape(B, P, 4, n, -1)
    for b in range(B):
        for p in range(P):
            for i, name in ((1, "planet_sun_side"), (2, "planet_ring_side")):
                seen = f[b, p, i, :, FilmStat.LOAD_DT] > 0
                assert row[f"lambda_min_{name}_p{p}"][b] == f[b, p, i, seen, FilmStat.LAMBDA_MIN].min()
                assert row[f"asperity_load_share_{name}_p{p}"][b] == pytest.approx(
                    f[b, p, i, :, FilmStat.ASPERITY_LOAD_DT].sum() / f[b, p, i, :, FilmStat.LOAD_DT].sum(), rel=1e-14)
        for name in ("planet_sun_side", "planet_ring_side"):
            assert row[f"lambda_min_{name}"][b] == min(row[f"lambda_min_{name}_p{p}"][b] for p in range(P))
    assert row["lambda_min"] == pytest.approx([min(row[f"lambda_min_{x}"][b] for x in
                                                   ("sun", "planet_sun_side", "planet_ring_side", "ring"))
                                               for b in range(B)], rel=0)
    lam = _lambda_profile(film, B, 1, P)
    assert lam.shape == (B, P, 4, n) and np.isnan(lam[0, 1, 2, 3]) and np.isfinite(lam).sum() == lam.size - 1


def test_a_roughness_on_a_dry_gear_set_warns_that_it_is_unused():
    from taichi_wear.errors import InputWarning

    with pytest.warns(InputWarning, match="runs dry"):
        Stage.build(load_gearset("chen2023", ["surface.sun_roughness_m=0.2e-6"]))


def test_a_saltelli_campaign_in_oil_integrates_k_out_and_ranks_the_oil_temperature(tmp_path):
    """k and the oil temperature through a Saltelli design (n = 2 over 2 inputs, 8 samples): the
    AB_k rows share A's histories (k is a scale in oil too), the life analysis integrates k out
    exactly and gives Sobol indices of both inputs."""
    import json

    from typer.testing import CliRunner

    from taichi_wear.cli import app

    text = (LUBRICATED_SPEC.replace('sampling = "lhs"', 'sampling = "saltelli"').replace("samples = 4", "samples = 8")
            .replace("[inputs.roughness_scale]\ndistribution = \"lognormal\"\nmedian = 1.0\nsigma = 0.2\n",
                     "[inputs.wear_coefficient_m2_per_N]\ndistribution = \"lognormal\"\nmedian = 1.7e-15\nsigma = 0.2\n")
            .replace("histories_per_shard = 4", "histories_per_shard = 8"))
    spec = tmp_path / "oiled.toml"
    spec.write_text(text)
    runner = CliRunner()
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["analyze", str(tmp_path / "oiled"), "--json", "--no-plots"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["histories"] == 4 and s["ok"] == 8
    assert s["sensitivity"]["sobol"]["inputs"] == ["oil_temperature_C", "wear_coefficient_m2_per_N"]
    ki = s["life"]["k_integrated"]
    assert ki["applied"], ki
    lo, hi = ki["B10"]["ci"]
    assert 0 < lo <= ki["B10"]["estimate"] <= hi


def test_update_infers_the_oil_temperature_like_any_input(tmp_path):
    """A lubricated prior over k and the oil temperature, updated from one wear reading: the
    posterior has both inputs, each particle its own history (the temperature is no scale)."""
    import json

    import pandas as pd
    from typer.testing import CliRunner

    from taichi_wear.cli import app

    from .test_updating import OBS, PRIOR, UPDATE_OPTS

    text = PRIOR.replace('[gearset]\nname = "chen2023"\n', '[gearset]\nname = "chen2023"\n[gearset.overrides]\n'
                         '"lubricant.kinematic_viscosity_40C_mm2_per_s" = 220.0\n'
                         '"lubricant.kinematic_viscosity_100C_mm2_per_s" = 19.0\n'
                         '"lubricant.temperature_C" = 70.0\n'
                         '[inputs.oil_temperature_C]\ndistribution = "uniform"\nlow = 60.0\nhigh = 100.0\n')
    assert "oil_temperature_C" in text
    spec = tmp_path / "prior.toml"
    spec.write_text(text)
    runner = CliRunner()
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(tmp_path / "out")])
    assert r.exit_code == 0, r.output
    prior = tmp_path / "out" / "prior"
    truth = pd.read_parquet(prior / "samples.parquet")["wear_max_sun_m_at_10000"].dropna().median() * 1e6
    obs = tmp_path / "obs.toml"
    obs.write_text(OBS.format(value=float(truth)))
    r = runner.invoke(app, ["update", str(prior), str(obs), *UPDATE_OPTS, "--json"])
    assert r.exit_code == 0, r.output
    m = json.loads(r.stdout)
    t = m["inputs"]["oil_temperature_C"]
    assert 60.0 <= t["posterior"]["interval"][0] <= t["posterior"]["interval"][1] <= 100.0
    post = pd.read_parquet(tmp_path / "out" / "prior.obs" / "posterior.parquet")
    assert post["oil_temperature_C"].between(60.0, 100.0).all()
