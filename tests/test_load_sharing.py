"""Planet load sharing under manufacturing errors (docs/model.md section 13).

The static checks hold the package's error excitation (``PlanetaryModel.mesh_excitation``, a
pin error as a constant displacement of each of the planet's meshes) to a closed-form spring
model derived here on its own terms, in which the pin error displaces the planet's *bearing
seat* instead; the two formulations are equivalent by a change of the planet's coordinates,
so agreement checks that change of variables, the projections and the signs.
"""

import math

import numpy as np
import pytest

from taichi_wear.coupled.history import stages_frame
from taichi_wear.coupled.loop import run_coupled
from taichi_wear.coupled.settings import WearSettings
from taichi_wear.coupled.planet_sharing import planets_overrides, static_load_factor
from taichi_wear.dynamics.simulate import DynamicsProblem, mesh_tables
from taichi_wear.gearset import load_gearset
from taichi_wear.stage import SampleInputs, Stage

# sun, ring and carrier centres held: 1e13 N/m, "rigid for any gear set" (taichi_wear.limits),
# five decades stiffer than the meshes (~3e8 N/m), so they move the shares by ~1e-5
RIGID = ["bearings.sun_N_per_m=1e13", "bearings.ring_N_per_m=1e13", "bearings.carrier_N_per_m=1e13",
         "bearings.ring_torsional_N_per_m=1e13"]
PIN_M = 10e-6  # a tangential pin-position error of 10 um, mid-range of carrier tolerances


def _gearset(N, extra=()):
    """chen2023's stage with N equally spaced planets (teeth: planet_sharing.TEETH)."""
    return load_gearset("chen2023", planets_overrides(N) + list(extra))


def _problem(gs, tangential, radial=None):
    st = Stage.build(gs)
    N = gs.n_planets
    t = np.atleast_2d(tangential)
    r = np.zeros_like(t) if radial is None else np.atleast_2d(radial)
    inputs = SampleInputs.from_gearset(gs, len(t), pin_tangential_m=t, pin_radial_m=r)
    return DynamicsProblem(st, mesh_tables(st, batch=len(t)), inputs), N


def _run(prob, n_periods, record, **kw):
    """``prob.run`` through the kernel variant with wear integrals (on unworn flanks; they do not
    feed back into a dynamic run): the variant the coupled runs with errors compile anyway, so
    the tests compile one kernel with the errors' excitation instead of two."""
    rows = prob.batch * prob.tables.planets
    return prob.run(n_periods, record, deviation_m=np.zeros((rows, 4, 21)), **kw)


def _static_forces(prob):
    """[B, 2N] static mesh forces of the package: k_m (J_m q + eps_m - e_m)."""
    from taichi_wear.layouts import Excitation

    q = prob.static_state()
    J = prob.model.full_rows(prob.model.mesh_rows()[0])
    return prob.k_mesh * (q @ J.T + prob.excitation_m[:, :, Excitation.CONST] - prob.e_mesh)


def _closed_form_shares(k_sp, k_rp, k_b, alpha_s, alpha_r, r_bs, torque, e_t, e_r):
    """Sun-planet mesh forces [N] of N planets with pin errors e_t, e_r [N] (m): sun, ring and
    carrier centres fixed, mean mesh stiffnesses.

    Planet n, in its radial (zeta) and tangential (eta) directions, with its rotation u [m of
    base-circle arc, counterclockwise]: the sun's tooth force on it acts along
    (sin a_s, cos a_s) (separating outward, driving forward), the ring's along (-sin a_r, cos a_r)
    (separating inward); a planet displacement d shortens a mesh's compression by n . d, and u
    compresses the sun mesh and opens the ring mesh.  So with the sun turned by u_s (arc on its
    base circle) and the ring held,

        delta_sp = u_s + a . p,  a = (-sin a_s, -cos a_s, 1),
        delta_rp =       b . p,  b = ( sin a_r, -cos a_r, -1),   p = (zeta, eta, u).

    The pin error moves the bearing seat: the bearing stretches by (e_r - zeta, u_c + e_t - eta),
    u_c the carrier's turn at the pin circle.  The planet's equilibrium (dV/dp = 0 of
    V = k_sp delta_sp^2 / 2 + k_rp delta_rp^2 / 2 + k_b |seat - (zeta, eta)|^2 / 2) is

        (k_sp a a^T + k_rp b b^T + k_b diag(1, 1, 0)) p = -k_sp a u_s + k_b (e_r, u_c + e_t, 0),

    linear, so F_sp,n = k_sp (u_s + a . p) = F_0(u_s, u_c) + h(e_n): every planet shares the
    same F_0, and the sun's torque balance sum_n F_sp,n = T / r_bs fixes it, so
    F_sp,n = T / (N r_bs) + h(e_n) - mean_m h(e_m), h the force of the error alone (u_s = u_c = 0).
    """
    a = np.array([-math.sin(alpha_s), -math.cos(alpha_s), 1.0])
    b = np.array([math.sin(alpha_r), -math.cos(alpha_r), -1.0])
    A = k_sp * np.outer(a, a) + k_rp * np.outer(b, b) + k_b * np.diag([1.0, 1.0, 0.0])
    h = np.array([k_sp * a @ np.linalg.solve(A, k_b * np.array([er, et, 0.0])) for et, er in zip(e_t, e_r)])
    return torque / (len(e_t) * r_bs) + h - h.mean()


def _k_gamma(F):
    return len(F) * F.max() / F.sum()


@pytest.mark.parametrize("N", [3, 4, 5])
def test_static_load_sharing_matches_a_closed_form_spring_model(N):
    gs = _gearset(N, RIGID)
    e_t = np.zeros(N)
    e_t[0] = -PIN_M  # planet 0 behind: it takes more
    e_r = np.zeros(N)
    e_r[1] = PIN_M  # and planet 1 out of position radially
    prob, _ = _problem(gs, e_t, e_r)
    F = _static_forces(prob)[0, :N]
    geo = prob.stage.geometry
    ref = _closed_form_shares(prob.k_mesh[0, 0], prob.k_mesh[0, N], gs.bearings.planet_N_per_m,
                              geo.sp.pressure_angle_rad, geo.rp.pressure_angle_rad, geo.sun.base_radius_m,
                              gs.operating.input_torque_Nm, e_t, e_r)
    assert _k_gamma(ref) > 1.05  # the error matters: the check below is not one of equal shares
    # 1 %: the acceptance's tolerance; the two differ by the compliance of the 1e13 N/m supports
    # (~1e-5) and by rounding
    assert _k_gamma(F) == pytest.approx(_k_gamma(ref), rel=1e-2)
    np.testing.assert_allclose(F, ref, rtol=1e-3)  # and every share, not only the largest


def test_the_reported_static_load_factor_is_the_static_state_s():
    e = np.zeros(4)
    e[0] = -PIN_M
    prob, _ = _problem(_gearset(4), e)
    assert static_load_factor(prob.stage, e) == pytest.approx(_k_gamma(_static_forces(prob)[0, :4]), rel=1e-12)


def test_without_errors_the_planets_share_equally():
    prob, N = _problem(_gearset(4), np.zeros(4))
    F = _static_forces(prob)[0]
    np.testing.assert_allclose(F[:N], F[0], rtol=1e-9)
    np.testing.assert_allclose(F[N:], F[N], rtol=1e-9)


@pytest.mark.parametrize("planet", [0, 1])
def test_a_floating_sun_with_three_planets_shares_equally(planet):
    """Kahraman, Mech. Mach. Theory 29 (1994) 1151: a floating sun with three planets is
    statically determinate (its force balance over three lines of action 120 deg apart leaves
    only equal forces), so any single pin error leaves the shares equal; with four it does not."""
    e = np.zeros(3)
    e[planet] = 3 * PIN_M
    gs = _gearset(3, ["bearings.sun_N_per_m=0.0"])
    prob, _ = _problem(gs, e)
    F = _static_forces(prob)[0, :3]
    assert _k_gamma(F) == pytest.approx(1.0, abs=1e-6)
    # (in the dynamics, through a whole wear life: tests/test_cli.py's planet-sharing run)
    # a fixed sun does not float: the same error loads the planets unequally
    fixed, _ = _problem(_gearset(3), e)
    assert _k_gamma(_static_forces(fixed)[0, :3]) > 1.1


def test_a_radial_pin_error_is_taken_up_by_the_planets_turn():
    """A radial seat error e moves the sun mesh's compression by -sin(a_sp) e and the ring mesh's
    by +sin(a_rp) e; a planet turn u moves them by +u and -u.  The ring's shift makes the two
    operating pressure angles equal whenever z_r = z_s + 2 z_p (section 1), so u = sin(a) e closes
    both and the shares stay equal even with a fixed sun; a wrong sign of either projection
    would load the planet (the tangential error, by contrast, does: the tests above)."""
    e = np.zeros((1, 4))
    e[0, 1] = 3 * PIN_M
    for shift in ([], ["sun.profile_shift_coefficient=0.3", "planet.profile_shift_coefficient=0.2"]):
        prob, _ = _problem(_gearset(4, shift), np.zeros((1, 4)), e)
        assert _k_gamma(_static_forces(prob)[0, :4]) == pytest.approx(1.0, abs=1e-9)


def test_a_floating_sun_with_four_planets_does_not_share_equally():
    e = np.zeros(4)
    e[0] = -3 * PIN_M
    prob, _ = _problem(_gearset(4, ["bearings.sun_N_per_m=0.0"]), e)
    assert _k_gamma(_static_forces(prob)[0, :4]) > 1.05


def test_dynamic_mean_forces_follow_the_static_shares():
    """Over whole mesh periods the mean mesh force is the static one plus what the varying
    stiffness adds to each planet alike; the shares follow the static model to 2 % (measured:
    see the assertion's message)."""
    e = np.zeros(4)
    e[0] = -PIN_M
    prob, N = _problem(_gearset(4), e)
    Fs = _static_forces(prob)[0, :N]
    res = _run(prob, 40, 10, steps_per_period=256)
    Fd = np.array([res.column(f"force_sp_{n}_N", "mean")[0] for n in range(N)])
    assert _k_gamma(Fs) > 1.1
    assert _k_gamma(Fd) == pytest.approx(_k_gamma(Fs), rel=2e-2), (_k_gamma(Fd), _k_gamma(Fs))


# a coarse coupled run: the checks compare runs with each other at one resolution
COARSE = WearSettings(cycle_limit=1e6, wear_limit_m=3e-6, n_profile=41, steps_per_period=256,
                      first_settle_periods=3, settle_periods=1, max_increment_m=1e-6)


def test_each_planet_wears_on_its_own():
    """Zero errors with planets of their own (P = N) against the shared path (P = 1): the same
    life and profiles to the planets' transient differences; a pin error that loads one planet
    more wears that planet's flanks more than the others', and K_gamma is reported at every stage."""
    gs = load_gearset("chen2023")
    st = Stage.build(gs)
    base = dict(wear_coefficient_m2_per_N=2e-15, friction_coefficient=0.15)
    shared = run_coupled(st, SampleInputs.from_gearset(gs, 1, **base), COARSE)
    e = np.zeros((2, 4))
    e[1, 2] = -20e-6  # planet 2 behind its position: the most loaded
    own = run_coupled(st, SampleInputs.from_gearset(gs, 2, **base, pin_tangential_m=e, pin_radial_m=np.zeros((2, 4))),
                      COARSE)
    assert not shared.planet_profiles_m and own.planet_profiles_m
    # 1e-3: each planet's own mesh over one recorded period against the average over four, the
    # periods differing by what is left of the start-up transient after the settling periods
    assert own.life_cycles[0] == pytest.approx(shared.life_cycles[0], rel=1e-3)
    last = own.planet_profiles_m[-1]  # [B, N, 2, n]
    spread = np.abs(last[0] - last[0].mean(0)).max() / last[0].max()
    assert spread < 1e-2
    worn = last[1].max(-1)  # [N, 2]
    assert worn[2, 0] > 1.1 * np.delete(worn[:, 0], 2).max()  # its sun-side flank
    st_rows = stages_frame(own)
    first = st_rows[st_rows["stage"] == 0].set_index("sample")
    assert first.loc[0, "load_sharing_factor_sp"] == pytest.approx(1.0, abs=1e-3)
    assert first.loc[1, "load_sharing_factor_sp"] > 1.1
    assert "wear_max_planet_sun_side_p2_m" in st_rows


def _period_means(res, channel, periods):
    """[periods] mean of a recorded channel over each mesh period (steps weighted by length)."""
    x = res.series[0][:, res.channels.index(channel)]
    t = res.series_time_s
    T = 1.0 / res.mesh_frequency_Hz[0]
    dt = np.diff(np.r_[t, t[0] + periods * T])
    p = np.floor((t - t[0]) / T + 1e-9).astype(int)
    return np.bincount(p, weights=x * dt, minlength=periods) / T


def test_a_floating_sun_follows_its_own_run_out():
    """A sun whose base circle runs out by E about its axis, with no bearing to hold it, moves
    its centre by -E (cos, sin)(phi + th_s) so that every mesh keeps its nominal compression:
    over one revolution of the sun relative to the carrier (z_s mesh periods) the mesh-period
    means of its x velocity trace that circle, std E w_s / sqrt(2) (w_s = roll speed / r_bs),
    and the planets share as without the run-out.  The phase and sign conventions
    (model.mesh_excitation) and the kernel's angles all enter; a sun held by its 1e8 N/m
    bearing cannot follow, and its centre barely moves."""
    E = 20e-6
    zs = 25  # chen2023's sun

    def run(extra):
        gs = load_gearset("chen2023", [f"errors.sun_runout_m={E}", "errors.sun_runout_phase_deg=30.0", *extra])
        prob, _ = _problem(gs, np.zeros(4))
        res = _run(prob, 30 + zs, zs, steps_per_period=256, series=True)
        return prob, res, _period_means(res, "sun_velocity_x_m_per_s", zs)

    prob, res, v = run(["bearings.sun_N_per_m=0.0"])
    roll = prob.model.radius_sun_m * prob.inputs.input_speed_rpm[0] * 2 * np.pi / 60 * (1 - 1 / prob.model.gear_ratio)
    w_s = roll / prob.model.radius_sun_m
    # 2 %: the period means leave of the mesh-frequency vibration (std 0.04 m/s) a part of ~1e-9
    # m/s (measured without the run-out), and the step-weighted mean is first order in the step
    assert v.std() == pytest.approx(E * w_s / math.sqrt(2), rel=2e-2)
    # and in phase: the centre at -E cos(phi + w_s t) moves at +E w_s sin(phi + w_s t)
    T = 1.0 / res.mesh_frequency_Hz[0]
    t_mid = res.series_time_s[0] + (np.arange(zs) + 0.5) * T
    assert np.corrcoef(v, np.sin(math.radians(30.0) + w_s * t_mid))[0, 1] > 0.99
    F = np.array([res.column(f"force_sp_{n}_N", "mean")[0] for n in range(4)])
    assert _k_gamma(F) == pytest.approx(1.0, abs=1e-3)
    _, _, v_fixed = run([])
    assert v_fixed.std() < 0.3 * v.std()


def test_kernel_equals_numpy_reference_with_errors_and_planets_of_their_own():
    """The kernel's excitation path (pin errors, run-out of sun, ring and every planet, their
    rates in the damping) and its tables per planet against the NumPy reference, whose angles
    come from the nominal rotation (model.nominal_velocity) rather than the kernel's roll speed,
    and which reads each mesh's table by its own index; planet n's flanks are worn differently
    from the others', so a table fed to the wrong planet's mesh would show."""
    from taichi_wear.dynamics.reference import NumpyDynamics
    from taichi_wear.layouts import Node

    gs = load_gearset("chen2023", ["errors.sun_runout_m=1.5e-5", "errors.sun_runout_phase_deg=40.0",
                                   "errors.ring_runout_m=2.5e-5", "errors.ring_runout_phase_deg=-70.0",
                                   "errors.planet_runout_m=[1e-5, 0.0, 2e-5, 5e-6]",
                                   "errors.planet_runout_phase_deg=[0.0, 10.0, 200.0, 90.0]"])
    st = Stage.build(gs)
    N, B, n = 4, 2, 81
    rng = np.random.default_rng(5)
    dev = np.zeros((B, N, 4, n))
    dev[:, :, 1:3] = 1e-6 * rng.uniform(0, 1, (B, N, 2, 1)) * np.linspace(1, 0, n)  # each planet's own
    dev[:, :, 0] = 2e-6 * np.linspace(0, 1, n)  # the sun's, the same in every row
    tables = mesh_tables(st, dev.reshape(B * N, 4, n), planets=N)
    e_t = rng.uniform(-2e-5, 2e-5, (B, N))
    e_r = rng.uniform(-2e-5, 2e-5, (B, N))
    p = DynamicsProblem(st, tables, SampleInputs.from_gearset(gs, B, pin_tangential_m=e_t, pin_radial_m=e_r,
                                                             friction_coefficient=np.array([0.1, 0.18])))
    assert p.excite and p.tables.planets == N
    km = tables.per_mesh(tables.k_N_per_m, N)  # mesh n (sp) and N + n (rp) read row b N + n: planet n's
    for b in range(B):
        for pl in range(N):
            assert np.array_equal(km[b, pl], tables.k_N_per_m[b * N + pl, 0])
            assert np.array_equal(km[b, N + pl], tables.k_N_per_m[b * N + pl, 1])
    assert not np.array_equal(km[0, 0], km[0, 1])  # the planets' tables differ
    ref = NumpyDynamics(p)
    q, v = p.q.copy(), p.v.copy()
    period = 1 / p.mesh_frequency_Hz[0]
    phase = p.schedule(128)[:, Node.PHASE]
    for k in range(2):
        for a, b in zip(phase[:-1], phase[1:]):
            q, v = ref.step(q, v, (k + a) * period, (k + b) * period)
    _run(p, 2, 1, steps_per_period=128)
    # the same float64 arithmetic in another order (test_dynamics.test_kernel_equals_numpy_reference)
    assert np.allclose(p.q, q, rtol=1e-9, atol=1e-9 * np.abs(q).max())
    assert np.allclose(p.v, v, rtol=1e-9, atol=1e-9 * np.abs(v).max())
    # and the errors matter at this scale: without them the state is elsewhere
    plain = DynamicsProblem(st, tables, SampleInputs.from_gearset(load_gearset("chen2023"), B, pin_tangential_m=0 * e_t,
                                                                 friction_coefficient=np.array([0.1, 0.18])))
    _run(plain, 2, 1, steps_per_period=128)
    J = p.model.full_rows(p.model.mesh_rows()[0])
    assert np.abs((plain.q - q) @ J.T).max() > 1e-6  # the mesh compressions differ by microns
