"""Profile-shifted gears: ISO 21771 relations against a published example, backlash-free
meshes at one operating centre distance, x = 0 exactly the standard set, a TVMS that
follows ISO 6336-1 with its shift factors and is continuous in x, and refusals of teeth
that undercut or point."""

import math

import pytest

from taichi_wear.stage import Stage
from taichi_wear.errors import SpecError
from taichi_wear.gearset import load_gearset
from taichi_wear.geometry import (Mesh, PlanetaryGeometry, Tooth, involute, operating_pressure_angle,
                                  tip_alteration)
from taichi_wear.stiffness.report import stiffness_report


def test_published_external_pair():
    """KHK / SDP-SI, Elements of Metric Gear Technology, Table 4-4 (the relations of
    ISO 21771): m = 3 mm, alpha = 20 deg, z = 12 / 24, x = +0.6 / +0.36, printed to the
    digits below; contact ratio 1.202 as tabulated for the same pair by Bolsover's
    calculator (profile-shifted external spur gears)."""
    m, a = 0.003, math.radians(20)
    aw = operating_pressure_angle(0.96, 36, a)
    k = tip_alteration(36, 0.96, a)
    t1 = Tooth(12, False, m, a, 1.0, 0.25, profile_shift_coefficient=0.6, tip_alteration_coefficient=k)
    t2 = Tooth(24, False, m, a, 1.0, 0.25, profile_shift_coefficient=0.36, tip_alteration_coefficient=k)
    centre = 0.054 * math.cos(a) / math.cos(aw)
    assert float(involute(aw)) == pytest.approx(0.034316, abs=5e-7)
    assert math.degrees(aw) == pytest.approx(26.0886, abs=5e-5)
    assert k + 0.96 == pytest.approx(0.83329, abs=5e-6)           # y
    assert centre * 1e3 == pytest.approx(56.4999, abs=5e-5)       # a [mm]
    assert 2e3 * t1.tip_radius_m == pytest.approx(44.840, abs=5e-4)
    assert 2e3 * t2.tip_radius_m == pytest.approx(79.400, abs=5e-4)
    assert 2e3 * t1.root_radius_m == pytest.approx(32.100, abs=5e-4)
    assert 2e3 * t2.root_radius_m == pytest.approx(66.660, abs=5e-4)
    assert Mesh("x", t2, t1, centre, aw, 0, 1, 2).contact_ratio == pytest.approx(1.202, abs=5e-4)


def _thickness_at(tooth: Tooth, r: float) -> float:
    """Arc tooth thickness on radius r: 2 r beta(alpha_r)."""
    return 2 * r * float(tooth.half_angle_rad(math.acos(tooth.base_radius_m / r)))


@pytest.mark.parametrize("x_s,x_p", [(0.3, 0.1), (-0.2, 0.25), (0.5, -0.1)])
def test_both_meshes_are_backlash_free_at_one_centre_distance(x_s, x_p):
    """On the operating pitch circles r_w = r_b / cos(alpha_w) the teeth of each mesh fill
    the operating circular pitch (external: s1 + s2 = p_w; internal: the planet's tooth
    fills the ring's space, s_p + s_r = p_w), an independent check of alpha_w, a_w and the
    computed ring shift."""
    gs = load_gearset("chen2023", [f"sun.profile_shift_coefficient={x_s}", f"planet.profile_shift_coefficient={x_p}"])
    geo = PlanetaryGeometry.from_gearset(gs)
    for mesh in (geo.sp, geo.rp):
        r1 = mesh.tooth1.base_radius_m / math.cos(mesh.pressure_angle_rad)
        r2 = mesh.tooth2.base_radius_m / math.cos(mesh.pressure_angle_rad)
        p_w = 2 * math.pi * r1 / mesh.tooth1.teeth
        s = _thickness_at(mesh.tooth1, r1) + _thickness_at(mesh.tooth2, r2)
        assert s == pytest.approx(p_w, rel=1e-12)
        # the pitch circles roll on each other at the shared centre distance
        assert (abs(r1 - r2) if mesh.internal else r1 + r2) == pytest.approx(geo.centre_distance_m, rel=1e-12)
    assert geo.ring.profile_shift_coefficient == pytest.approx(x_s + 2 * x_p, abs=1e-15)


def test_zero_shift_is_the_standard_set_exactly(chen):
    geo = PlanetaryGeometry.from_gearset(chen)
    m = chen.module_m
    assert geo.centre_distance_m == m * 25 / 2 + m * 31 / 2  # the standard a, not a cos(alpha)/cos(alpha_w)
    assert geo.sp.pressure_angle_rad == geo.rp.pressure_angle_rad == math.radians(20.0)
    assert geo.sun.tip_radius_m == m * 25 / 2 + 1.0 * m
    zero = load_gearset("chen2023", ["sun.profile_shift_coefficient=0.0", "planet.profile_shift_coefficient=0.0",
                                     "ring.profile_shift_coefficient=0.0"])
    a, _ = stiffness_report(Stage.build(chen))
    b, _ = stiffness_report(Stage.build(zero))
    assert a == b


def test_tvms_follows_iso6336_with_shift_and_is_continuous_in_x():
    """Our mean s-p mesh stiffness over ISO 6336-1 Method B's c_gamma_alpha b (with its
    shift factors C4-C7, and the contact ratio of the shifted pair) stays at the unshifted
    0.904 within 3 % over x_s = -0.2 ... 0.4 (measured 0.885-0.915): the potential-energy
    TVMS and the standard's fit follow the same trend.  Continuity: at 2000 positions per
    base pitch (sampling noise jump / 2000 ~ 0.02 %), steps of 0.005 across x = 0 move the
    mean by < 0.2 % with no kink (the left and right slopes agree within a factor 2)."""
    ratios = []
    for x in (-0.2, 0.0, 0.2, 0.4):
        s, _ = stiffness_report(Stage.build(load_gearset("chen2023", [f"sun.profile_shift_coefficient={x}"])))
        ratios.append(s["ratio_to_iso6336_sp"])
    assert max(abs(r - ratios[1]) for r in ratios) < 0.03 * ratios[1]
    k = []
    for x in (-0.005, 0.0, 0.005):
        s, _ = stiffness_report(Stage.build(load_gearset("chen2023", [f"sun.profile_shift_coefficient={x}"])), n_positions=2000)
        k.append(s["mesh_stiffness_sp_N_per_m"]["mean"])
    left, right = k[1] - k[0], k[2] - k[1]
    assert abs(left) < 2e-3 * k[1] and abs(right) < 2e-3 * k[1]
    assert 0.5 < right / left < 2.0


@pytest.mark.parametrize("overrides,key", [
    (["sun.profile_shift_coefficient=-0.6"], "sun.profile_shift_coefficient"),        # undercut (x_min -0.462)
    (["sun.profile_shift_coefficient=1.5", "keep_tip_clearance=false"], "sun.profile_shift_coefficient"),  # pointed
    (["sun.profile_shift_coefficient=-0.45", "planet.profile_shift_coefficient=-0.8"],
     "planet.profile_shift_coefficient"),  # each above its undercut limit, but inv(alpha_w) <= 0
    (["planet.profile_shift_coefficient=1.6"], "planet.profile_shift_coefficient"),   # outside the range
    (["planet.profile_shift_coefficient=0.2", "ring.profile_shift_coefficient=0.3"], "ring.profile_shift_coefficient"),
    (["sun.profile_shift_coefficient=0.2", "centre_distance_m=0.0565"], "centre_distance_m"),
])
def test_bad_shifts_refused(overrides, key):
    with pytest.raises(SpecError) as e:
        Stage.build(load_gearset("chen2023", overrides))
    assert e.value.key == key


def test_a_positive_sun_shift_lengthens_the_sun_wear_life(chen):
    """Shifting the sun (the pinion) positive moves its contact away from the root, where
    its specific sliding is highest (e.g. Niemann & Winter: balance specific sliding with
    x_1 > 0), so the sun wears slower; a negative shift does the opposite.  Measured at 81
    points, 256 steps: 13 666 -> 23 191 (x_s = 0.3, x_p = 0.1) and 11 502 (x_s = -0.2,
    x_p = 0.2) revolutions to 3 um."""
    from taichi_wear.coupled.loop import run_coupled
    from taichi_wear.coupled.settings import WearSettings

    st = WearSettings(cycle_limit=6e4, wear_limit_m=3e-6, n_profile=41, steps_per_period=256, first_settle_periods=6)
    life = {}
    for name, ov in (("base", []), ("plus", ["sun.profile_shift_coefficient=0.3", "planet.profile_shift_coefficient=0.1"]),
                     ("minus", ["sun.profile_shift_coefficient=-0.2", "planet.profile_shift_coefficient=0.2"])):
        h = run_coupled(Stage.build(load_gearset("chen2023", ov)), settings=st)
        assert not h.diverged.any() and h.failure_mode[0] == "wear_sun"
        life[name] = h.life_cycles[0]
    # the effects (+70 %, -16 %) are far beyond the coarse grid's error (~5 %, docs/model.md section 10)
    assert life["plus"] > 1.3 * life["base"] and life["minus"] < 0.95 * life["base"]


def test_bad_shift_on_the_command_line_is_one_line_and_writes_nothing(tmp_path):
    from typer.testing import CliRunner

    from taichi_wear.cli import app

    out = tmp_path / "curves.parquet"
    r = CliRunner().invoke(app, ["stiffness", "--set", "sun.profile_shift_coefficient=-0.6", "--out", str(out)])
    assert r.exit_code == 2 and "undercut" in r.output
    assert len([ln for ln in r.output.splitlines() if ln.strip()]) == 1 and not out.exists()
