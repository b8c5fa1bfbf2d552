"""Geometry against the derived figures of docs/model.md section 9 (exact to the digits shown)."""

import math

import numpy as np
import pytest


def rel(a, b):
    return abs(a - b) / abs(b)


def test_base_radii_and_centre_distance(geo):
    # docs/model.md section 9: 23.4923, 29.1305, 81.7533 mm given to 4 decimals -> 1e-5 relative is the
    # rounding of the reference, well inside the 1e-4 asked for.
    assert rel(geo.sun.base_radius_m, 23.4923e-3) < 1e-5
    assert rel(geo.planet.base_radius_m, 29.1305e-3) < 1e-5
    assert rel(geo.ring.base_radius_m, 81.7533e-3) < 1e-5
    assert geo.centre_distance_m == pytest.approx(0.056, rel=1e-12)
    assert geo.ring.tip_radius_m == pytest.approx(0.085, rel=1e-12)


def test_contact_ratios(geo):
    assert rel(geo.sp.contact_ratio, 1.6362) < 1e-4
    assert rel(geo.rp.contact_ratio, 1.9292) < 1e-4


def test_ratio_frequency_and_load(geo):
    assert geo.gear_ratio == pytest.approx(4.48, rel=1e-12)
    assert rel(geo.mesh_frequency_Hz(1500.0), 485.49) < 1e-5
    assert rel(geo.nominal_planet_load_N(100.0), 1064.2) < 1e-4


def test_zones_and_pairs(geo):
    for mesh in (geo.sp, geo.rp):
        xi, roll1, contact = mesh.pair_rolls(400)
        n_in = contact.sum(axis=1)
        # fraction of the mesh period with two pairs = contact ratio - 1 (1 < eps < 2)
        assert abs(np.mean(n_in == 2) - (mesh.contact_ratio - 1)) < 2.0 / 400
        lo, hi = mesh.single_tooth_zone_m()
        single = (roll1[:, 0] > lo) & (roll1[:, 0] < hi)
        assert np.all(n_in[single] == 1)
        # pairs one base pitch apart along the line of action
        assert np.allclose(np.diff(roll1, axis=1), mesh.base_pitch_m)


def test_flanks_follow_the_contact(geo):
    sp, rp = geo.sp, geo.rp
    sun, p_s, p_r, ring = geo.flanks
    # each flank's active roll range is the image of the contact path
    assert sun.roll_max_m - sun.roll_min_m == pytest.approx(sp.contact_length_m, rel=1e-12)
    assert p_s.roll_max_m - p_s.roll_min_m == pytest.approx(sp.contact_length_m, rel=1e-12)
    assert p_r.roll_max_m - p_r.roll_min_m == pytest.approx(rp.contact_length_m, rel=1e-12)
    # both planet flanks end at the planet tip
    assert p_s.roll_max_m == pytest.approx(geo.planet.tip_roll_m(), rel=1e-12)
    assert p_r.roll_max_m == pytest.approx(geo.planet.tip_roll_m(), rel=1e-12)
    # active profile stays above the base circle and inside the tip circle
    for f, t in ((sun, geo.sun), (p_s, geo.planet), (p_r, geo.planet), (ring, geo.ring)):
        r = f.radius_m(f.grid(11), t.base_radius_m)
        assert np.all(f.roll_min_m >= 0)
        if t.internal:
            assert np.all(r >= t.tip_radius_m * (1 - 1e-12))
        else:
            assert np.all(r <= t.tip_radius_m * (1 + 1e-12))


def test_tooth_thickness_at_pitch_is_half_pitch(geo):
    # s = pi m / 2 at the pitch circle for unshifted teeth, external and internal
    for t in (geo.sun, geo.planet, geo.ring):
        alpha = t.pressure_angle_rad
        s = 2 * t.pitch_radius_m * t.half_angle_rad(alpha)
        assert s == pytest.approx(math.pi * t.module_m / 2, rel=1e-12)
