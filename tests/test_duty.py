"""Load spectra: a duty cycle of one bin is today's run bit for bit, a stage of a two-bin
cycle advances wear by the cycle-weighted rates of its bins, life in hours follows the
spectrum, and campaigns with a [duty] table are batch-independent, resumable and refuse
bad tables."""

import dataclasses

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from taichi_wear.stage import Stage
from taichi_wear.cli import app
from taichi_wear.coupled.duty import DutyCycle, DutyTable
from taichi_wear.coupled.history import stages_frame
from taichi_wear.coupled.loop import run_coupled
from taichi_wear.coupled.settings import WearSettings
from taichi_wear.stage import SampleInputs

from .test_campaign import SMALL

runner = CliRunner()
FAST = WearSettings(cycle_limit=2e4, wear_limit_m=3e-6, n_profile=41, steps_per_period=256, first_settle_periods=6,
                    settle_periods=2, record_periods=1, milestones=(1e4,))


def _inputs(gs, n=2):
    return SampleInputs.from_gearset(gs, n, friction_coefficient=np.array([0.12, 0.18])[:n],
                                     wear_coefficient_m2_per_N=np.array([1.6e-15, 2.2e-15])[:n])


def test_one_bin_is_the_constant_load_run_bit_for_bit(chen):
    base = stages_frame(run_coupled(Stage.build(chen), _inputs(chen), FAST))
    one = DutyCycle((chen.operating.input_torque_Nm,), (chen.operating.input_speed_rpm,), (1.0,))
    h = run_coupled(Stage.build(chen), _inputs(chen), FAST, duty=one)
    duty = stages_frame(h)
    assert (duty["duty_bin"] == 0).all()
    pd.testing.assert_frame_equal(base, duty.drop(columns="duty_bin"), check_exact=True)


def test_a_stage_of_three_bins_adds_their_cycle_weighted_rates(chen):
    """Over the first stage (Euler) the wear rate of the spectrum is sum_b c_b r_b exactly,
    each bin's rate that of its constant-load run (the bins are batched, and batch results
    are bitwise those of single runs).  Two bins share 1500 rpm and one runs at 1000, so
    one dynamic batch holds two bins beside another batch: the stage rows must come back
    in bin order."""
    bins = DutyTable.model_validate({"basis": "time", "bin": [
        {"torque_Nm": 60.0, "speed_rpm": 1500.0, "fraction": 0.5},
        {"torque_Nm": 140.0, "speed_rpm": 1000.0, "fraction": 0.3},
        {"torque_Nm": 100.0, "speed_rpm": 1500.0, "fraction": 0.2}]}).cycle()
    one_stage = dataclasses.replace(FAST, max_stages=1)

    def first_rate(h):
        return (h.profiles_m[1] - h.profiles_m[0]) / h.cycles[1][:, None, None]

    singles = [run_coupled(Stage.build(chen), _inputs(chen), one_stage,
                           duty=DutyCycle((bins.torque_Nm[j],), (bins.speed_rpm[j],), (1.0,))) for j in range(3)]
    r = [first_rate(h) for h in singles]
    h = run_coupled(Stage.build(chen), _inputs(chen), one_stage, duty=bins)
    mixed = first_rate(h)
    want = sum(c * rj for c, rj in zip(bins.cycle_fraction, r))
    # rounding of (rate x dN) / dN only
    np.testing.assert_allclose(mixed, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
    # the heaviest bin wears fastest; the mixture lies between the lightest and the heaviest
    assert np.all(r[1].max((1, 2)) > mixed.max((1, 2))) and np.all(mixed.max((1, 2)) > r[0].max((1, 2)))
    # the stage-0 rows of bin j are the constant-load run of bin j
    rows = stages_frame(h)
    for j in range(3):
        got = rows[(rows["stage"] == 0) & (rows["duty_bin"] == j)]["mesh_force_sp_N_mean"].to_numpy()
        np.testing.assert_array_equal(got, stages_frame(singles[j])[lambda d: d["stage"] == 0]["mesh_force_sp_N_mean"])


def test_time_and_cycle_fractions():
    t = DutyTable.model_validate({"basis": "time", "bin": [
        {"torque_Nm": 50.0, "speed_rpm": 1000.0, "fraction": 0.5},
        {"torque_Nm": 100.0, "speed_rpm": 3000.0, "fraction": 0.5}]}).cycle()
    # equal time at 1000 and 3000 rpm: a quarter of the revolutions at 1000
    assert t.cycle_fraction == pytest.approx((0.25, 0.75))
    # one hour: 0.5 h x 60 x 1000 + 0.5 h x 60 x 3000 = 120 000 revolutions
    assert t.hours_per_cycle == pytest.approx(1 / 120000)
    c = DutyTable.model_validate({"basis": "cycles", "bin": [
        {"torque_Nm": 50.0, "speed_rpm": 1000.0, "fraction": 0.25},
        {"torque_Nm": 100.0, "speed_rpm": 3000.0, "fraction": 0.75}]}).cycle()
    assert c.cycle_fraction == pytest.approx(t.cycle_fraction) and c.hours_per_cycle == pytest.approx(t.hours_per_cycle)


DUTY = """
[duty]
basis = "time"
[[duty.bin]]
torque_Nm = 60.0
speed_rpm = 1500.0
fraction = 0.8
[[duty.bin]]
torque_Nm = 150.0
speed_rpm = 3000.0
fraction = 0.2
"""


def _spec(tmp_path, batch, duty=DUTY, name="duty.toml"):
    p = tmp_path / name
    p.write_text(SMALL.format(batch=batch, sampling="lhs").replace('name = "small"', 'name = "duty"') + duty)
    return p


@pytest.mark.slow  # three duty-cycle campaigns
def test_campaign_with_a_duty_table_is_batch_independent_and_resumes(tmp_path):
    out = tmp_path / "out"
    r = runner.invoke(app, ["campaign", str(_spec(tmp_path, 6)), "--out", str(out / "a")])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["campaign", str(_spec(tmp_path, 2)), "--out", str(out / "b")])
    assert r.exit_code == 0, r.output
    a = pd.read_parquet(out / "a" / "duty" / "samples.parquet")
    b = pd.read_parquet(out / "b" / "duty" / "samples.parquet")
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    sa = pd.read_parquet(out / "a" / "duty" / "stages").sort_values(["sample_id", "stage", "duty_bin"])
    sb = pd.read_parquet(out / "b" / "duty" / "stages").sort_values(["sample_id", "stage", "duty_bin"])
    pd.testing.assert_frame_equal(sa.reset_index(drop=True), sb.reset_index(drop=True), check_exact=True)
    # life in hours from the spectrum: 1 / (60 (0.8 x 1500 + 0.2 x 3000)) h per revolution
    np.testing.assert_allclose(a["life_hours"], a["life_cycles"] / (60 * 1800), rtol=1e-12)
    # a damaged shard is recomputed on --resume, to the same result set
    (out / "b" / "duty" / "shards" / "samples-00001.parquet").unlink()
    (out / "b" / "duty" / "samples.parquet").unlink()
    r = runner.invoke(app, ["campaign", str(_spec(tmp_path, 2)), "--out", str(out / "b"), "--resume"])
    assert r.exit_code == 0, r.output
    pd.testing.assert_frame_equal(a, pd.read_parquet(out / "b" / "duty" / "samples.parquet"), check_exact=True)


BAD_DUTY = [
    ("fraction = 0.2", "fraction = 0.3", "duty"),
    ("torque_Nm = 60.0", "torque_Nm = -60.0", "duty.bin.0.torque_Nm"),
    ("speed_rpm = 1500.0\nfraction = 0.8", "speed_rpm = 0.0\nfraction = 0.8", "duty.bin.0.speed_rpm"),
    ("fraction = 0.8", "fraction = 0.8\nhours = 3", "duty.bin.0.hours"),
    ('basis = "time"', 'basis = "minutes"', "duty.basis"),
    # 300 rpm: the longer mesh period needs 452 RK4 steps, the spec has 128
    ("speed_rpm = 1500.0\nfraction = 0.8", "speed_rpm = 300.0\nfraction = 0.8", "simulation.steps_per_period"),
    ("[duty]", '[inputs.input_torque_Nm]\ndistribution = "uniform"\nlow = 50.0\nhigh = 100.0\n[duty]',
     "inputs.input_torque_Nm"),
]


@pytest.mark.parametrize("old,new,key", BAD_DUTY)
def test_bad_duty_tables_refused(tmp_path, old, new, key):
    assert old in DUTY
    spec = _spec(tmp_path, 2, DUTY.replace(old, new, 1))
    out = tmp_path / "out"
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(out)])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and key in lines[0], r.output
    assert not out.exists() or not any(out.iterdir())
    duty_file = tmp_path / "d.toml"
    duty_file.write_text(DUTY.replace(old, new, 1))
    if key.startswith(("duty", "simulation")):  # simulate --duty reads the same table
        r = runner.invoke(app, ["simulate", "--duty", str(duty_file), "--cycles", "1e3", "--steps", "128"])
        assert r.exit_code == 2 and (key if key.startswith("duty") else "--steps") in r.output, r.output
