"""Profile modifications: the relief shapes, their effect at the design load (a smaller
stiffness jump at pair entry and a smaller DTE fluctuation, the classic result of tip
relief), wear that starts from the relief and only deepens it, and sampled scatter."""

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from taichi_wear.stage import Stage
from taichi_wear.cli import app
from taichi_wear.coupled.history import profiles_frame, stages_frame
from taichi_wear.coupled.loop import run_coupled
from taichi_wear.coupled.settings import WearSettings
from taichi_wear.stage import SampleInputs
from taichi_wear.errors import SpecError
from taichi_wear.gearset import load_gearset
from taichi_wear.deviation import relief_deviation_m

runner = CliRunner()


def design_relief(geo, amount_m=4e-6):
    """Long tip relief of sun and planet over the double-contact zone next to the tip,
    (eps - 1) base pitches, amount ~ the single-pair deflection at the nominal load
    (1064 N / ~2.6e8 N/m = 4 um for chen2023)."""
    L = (geo.sp.contact_ratio - 1) * geo.sp.base_pitch_m
    return [f"modifications.{g}.{k}={v}" for g in ("sun", "planet")
            for k, v in (("tip_relief_m", amount_m), ("tip_relief_length_m", L))]


def test_relief_shapes(geo):
    sun, ring = geo.sun, geo.ring
    tip = sun.tip_roll_m()
    roll = np.array([tip - 1e-3, tip - 0.5e-3, tip])
    lin = relief_deviation_m(sun, geo.flanks[0], roll, tip_m=10e-6, tip_length_m=1e-3)
    par = relief_deviation_m(sun, geo.flanks[0], roll, tip_m=10e-6, tip_length_m=1e-3, shape="parabolic")
    np.testing.assert_allclose(lin, [0, 5e-6, 10e-6], atol=1e-18)
    np.testing.assert_allclose(par, [0, 2.5e-6, 10e-6], atol=1e-18)
    # root relief from the start of the active profile; the ring's tip is its smallest roll
    f = geo.flanks[0]
    np.testing.assert_allclose(relief_deviation_m(sun, f, [f.roll_min_m, f.roll_min_m + 1e-3], root_m=3e-6,
                                                  root_length_m=1e-3), [3e-6, 0], atol=1e-18)
    rt = ring.tip_roll_m()
    np.testing.assert_allclose(relief_deviation_m(ring, geo.flanks[3], [rt, rt + 1e-3], tip_m=2e-6,
                                                  tip_length_m=1e-3), [2e-6, 0], atol=1e-18)


def test_tip_relief_smooths_pair_entry_and_lowers_the_dte_at_its_design_load(chen, geo):
    st = WearSettings(cycle_limit=1.0, max_stages=0, n_profile=161, steps_per_period=512, first_settle_periods=10,
                      record_periods=2)
    plain = stages_frame(run_coupled(Stage.build(chen), settings=st)).iloc[0]
    relieved_gs = load_gearset("chen2023", design_relief(geo))
    relieved = stages_frame(run_coupled(Stage.build(relieved_gs), settings=st)).iloc[0]
    # measured: DTE std 9.6e-7 -> 2.7e-7 m, s-p force std 129 -> 75 N; a factor 2 is far outside
    # the time-step and grid error (< 1 %, docs/model.md section 10)
    assert relieved["dte_sp_m_std"] < 0.5 * plain["dte_sp_m_std"]
    assert relieved["mesh_force_sp_N_std"] < 0.8 * plain["mesh_force_sp_N_std"]
    r = runner.invoke(app, ["stiffness", "--json"])
    import json

    k0 = json.loads(r.stdout)
    r = runner.invoke(app, ["stiffness", "--json", *sum((["--set", o] for o in design_relief(geo)), [])])
    k1 = json.loads(r.stdout)
    # the jump of the loaded stiffness at pair entry (1.57e8 N/m unmodified; measured 1.4e7 with
    # the relief, tenfold) falls at least fivefold
    assert k1["stiffness_jump_sp_N_per_m"] < 0.2 * k0["stiffness_jump_sp_N_per_m"]
    # and the dynamics command (tables of the unworn set) sees the relief too
    r0 = json.loads(runner.invoke(app, ["dynamics", "--json", "--steps", "512"]).stdout)
    r1 = json.loads(runner.invoke(app, ["dynamics", "--json", "--steps", "512",
                                        *sum((["--set", o] for o in design_relief(geo)), [])]).stdout)
    assert r1["dte_sp_m"]["std"] < 0.5 * r0["dte_sp_m"]["std"]


def test_wear_starts_from_the_relief_and_only_deepens_it(geo):
    gs = load_gearset("chen2023", design_relief(geo, 6e-6))
    st = WearSettings(cycle_limit=3e4, wear_limit_m=3e-6, n_profile=81, steps_per_period=256,
                      first_settle_periods=6, milestones=(1e4,))
    h = run_coupled(Stage.build(gs), SampleInputs.from_gearset(gs, 1), st)
    prof = profiles_frame(h)
    first = prof[prof["stage"] == 0]
    assert (first["wear_m"] == 0).all() and first["relief_m"].max() == pytest.approx(6e-6)
    wide = prof.pivot_table(index=["flank", "roll_m"], columns="stage", values="wear_m")
    assert (np.diff(wide.to_numpy(), axis=1) >= 0).all()  # wear never removes depth
    dev = prof["relief_m"] + prof["wear_m"]
    assert (dev >= prof["relief_m"]).all()
    # the wear limit is on wear alone: the sun reaches 3 um of wear, not of wear + relief
    assert h.failure_mode[0] == "wear_sun"
    last = prof[(prof["stage"] == prof["stage"].max()) & (prof["flank"] == "sun")]
    assert last["wear_m"].max() == pytest.approx(3e-6, rel=1e-9)


def test_sampled_relief_scale_zero_is_the_unmodified_gear_bit_for_bit(chen, geo):
    gs = load_gearset("chen2023", design_relief(geo))
    st = WearSettings(cycle_limit=1e4, wear_limit_m=2e-6, n_profile=41, steps_per_period=256, first_settle_periods=6)
    h = run_coupled(Stage.build(gs), SampleInputs.from_gearset(gs, 2, relief_scale=np.array([0.0, 1.0])), st)
    plain = run_coupled(Stage.build(chen), SampleInputs.from_gearset(chen, 1), st)
    a = stages_frame(h)
    pd.testing.assert_frame_equal(a[a["sample"] == 0].reset_index(drop=True), stages_frame(plain), check_exact=True)
    assert not a[a["sample"] == 1]["dte_sp_m_std"].equals(stages_frame(plain)["dte_sp_m_std"])


@pytest.mark.parametrize("override,key", [
    ("modifications.sun.tip_relief_m=5e-6", "modifications.sun"),          # no length
    ("modifications.planet.root_relief_m=1e-3", "modifications.planet.root_relief_m"),  # 1 mm: outside range
    ("modifications.ring.shape=\"cubic\"", "modifications.ring.shape"),
    ("modifications.sun.lead_crowning_m=1e-6", "modifications.sun.lead_crowning_m"),
])
def test_bad_modifications_refused(override, key):
    with pytest.raises(SpecError) as e:
        load_gearset("chen2023", [override])
    assert e.value.key.startswith(key)


def test_campaign_samples_the_relief_scatter(tmp_path, geo):
    from .test_campaign import SMALL

    text = SMALL.format(batch=6, sampling="lhs").replace('name = "small"', 'name = "relief"')
    scatter = '[inputs.relief_scale]\ndistribution = "uniform"\nlow = 0.5\nhigh = 1.5\n[life]'
    spec = tmp_path / "r.toml"
    spec.write_text(text.replace("[life]", scatter))
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "inputs.relief_scale" in r.output  # nothing to scale on chen2023
    overrides = ", ".join(f'"{o.split("=")[0]}" = {o.split("=")[1]}' for o in design_relief(geo))
    spec.write_text(text.replace("[life]", scatter).replace('name = "chen2023"',
                                                            f'name = "chen2023"\noverrides = {{{overrides}}}'))
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(tmp_path / "o")])
    assert r.exit_code == 0, r.output
    s = pd.read_parquet(tmp_path / "o" / "relief" / "samples.parquet")
    assert s["relief_scale"].between(0.5, 1.5).all() and s["relief_scale"].nunique() == 6
