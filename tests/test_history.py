"""One reading rule for "the state at N cycles" (taichi_wear/coupled/history.py): a campaign's
milestone columns, ``update``'s predictions and its k-integrated likelihood read a sample's
stage rows alike, so a milestone column at N and an observation of the same quantity at N are
the same number, with and without manufacturing errors (planets that wear apart)."""

import numpy as np
import pandas as pd
import pytest

from taichi_wear.coupled.history import CYCLES, K_CYCLES, StageHistory, stage_histories
from taichi_wear.layouts import RowAxis
from taichi_wear.updating.likelihood import predict
from taichi_wear.updating.observations import Observations

MILESTONES = (600.0, 1300.0)
# 1e-12 relative: the milestone and the prediction read the same rows by the same rule in cycles
# (bitwise equal today); the read in lambda = k N differs by the rounding of k N and of the
# lambda / k that made each row's cycles, a few ulps.  A different rule (the maximum of the
# interpolated profile, the rule before) differs by up to ~1e-2 (measured on the default campaign).
RTOL = 1e-12


def _shard(pins: bool):
    from taichi_wear.campaign.plan import resolved
    from taichi_wear.campaign.shard import run_shard
    from taichi_wear.campaign.spec import parse_spec

    inputs = {"wear_coefficient_m2_per_N": {"distribution": "lognormal", "median": 2e-15, "sigma": 0.3},
              "friction_coefficient": {"distribution": "uniform", "low": 0.1, "high": 0.2}}
    if pins:  # planet 2 behind or ahead of its position: each planet wears on its own
        inputs["pin_tangential_p2_m"] = {"distribution": "uniform", "low": -20e-6, "high": 20e-6}
    spec = parse_spec({"name": "rule", "samples": 4, "seed": 3, "life": {"wear_limit_m": 8e-6, "cycle_limit": 2e3},
                       "simulation": {"n_profile": 21, "steps_per_period": 256, "first_settle_periods": 2},
                       "outputs": {"milestones": list(MILESTONES)}, "inputs": inputs})
    samples, stages, _, _ = run_shard(resolved(spec), 0)
    return samples, stages


@pytest.mark.slow  # > 4 s: two campaign shards
@pytest.mark.parametrize("pins", [False, True], ids=["no_errors", "pin_errors"])
def test_a_milestone_is_what_update_predicts_at_its_cycles(pins):
    samples, stages = _shard(pins)
    ids = samples["sample_id"].to_numpy()
    wear_cols = [c for c in stages.columns if c.startswith("wear_max_")]
    if pins:  # the pin-error branch: each planet's own flanks are milestone columns too
        assert any("_p2_" in c for c in wear_cols)
    quantities = wear_cols + ["dte_sp_m_std", "load_sharing_factor_sp"]
    for m in MILESTONES:
        tag = f"{int(m)}"
        obs = Observations(cycles=np.full(len(quantities), m), quantity=tuple(quantities),
                           value_si=np.zeros(len(quantities)), std_si=np.ones(len(quantities)), alive_at_cycles=m)
        pred = predict(stages, ids, obs)  # [samples, quantities]
        assert np.isfinite(pred).all()  # every sample lives past both milestones at this wear limit
        for j, q in enumerate(quantities):
            np.testing.assert_allclose(samples[f"{q}_at_{tag}"].to_numpy(), pred[:, j], rtol=RTOL, atol=0, err_msg=q)
    # the k-integrated likelihood reads in lambda = k N: its prediction on a grid of the sample's
    # own k alone (the posterior of k a point mass there) is the milestone
    from taichi_wear.updating.kintegral import KGrid, marginal_likelihood

    k = samples["wear_coefficient_m2_per_N"].to_numpy()
    m = MILESTONES[-1]
    obs = Observations(cycles=np.full(len(quantities), m), quantity=tuple(quantities),
                       value_si=np.zeros(len(quantities)), std_si=np.ones(len(quantities)), alive_at_cycles=0.0)
    for i in range(len(samples)):
        got = marginal_likelihood(stages, samples.iloc[[i]], obs, KGrid(np.array([k[i]]), np.array([1.0]))).predicted[0]
        want = samples[[f"{q}_at_{int(m)}" for q in quantities]].iloc[i].to_numpy(float)
        np.testing.assert_allclose(got, want, rtol=RTOL, atol=0)


def test_the_reading_rule_interpolates_between_stage_starts_and_ends_at_the_last():
    """Linear between the own stage starts in the axis asked for, the value itself at a stage
    start (a NaN after it, a diverged stage, does not leak in), NaN past the last start beyond
    rounding."""
    h = StageHistory({CYCLES: np.array([0.0, 10.0, 30.0]), K_CYCLES: np.array([0.0, 1e-14, 3e-14])},
                     {"w": np.array([0.0, 1.0, 2.0]), "d": np.array([5.0, 7.0, np.nan])})
    np.testing.assert_array_equal(h.at("w", [0.0, 5.0, 10.0, 20.0, 30.0]), [0.0, 0.5, 1.0, 1.5, 2.0])
    np.testing.assert_allclose(h.at("w", [0.5e-14, 2e-14], K_CYCLES), [0.5, 1.5], rtol=1e-15)
    assert h.at("d", 10.0) == 7.0
    assert h.at("w", 30.0 * (1 + 1e-13)) == 2.0 and np.isnan(h.at("w", 30.0 * (1 + 1e-9)))


def test_stage_histories_groups_rows_by_sample_and_duty_bin():
    rows = pd.DataFrame({"sample_id": [7, 7, 3, 3, 7, 7], "duty_bin": [0, 1, 0, 0, 0, 1],
                         CYCLES: [0.0, 0.0, 5.0, 0.0, 9.0, 9.0], "w": [0.0, 10.0, 2.0, 1.0, 3.0, 30.0]})
    got = {i: h for i, h in stage_histories(rows, [3, 7], ["w"], duty_bin=1)}
    assert list(got) == [1]  # sample 3 has no rows of bin 1
    np.testing.assert_array_equal(got[1].values["w"], [10.0, 30.0])
    got = dict(stage_histories(rows, [3, 7], ["w"], duty_bin=0))
    np.testing.assert_array_equal(got[0].times[CYCLES], [0.0, 5.0])  # sorted in time
    np.testing.assert_array_equal(got[0].values["w"], [1.0, 2.0])


def test_a_row_axis_is_sample_major():
    ax = RowAxis(3)
    per_sample = np.array([10, 20])
    rows = ax.of_samples(per_sample)
    np.testing.assert_array_equal(rows, [10, 10, 10, 20, 20, 20])
    a = np.arange(12).reshape(6, 2)
    np.testing.assert_array_equal(ax.split(a)[1, 2], a[1 * 3 + 2])
    np.testing.assert_array_equal(RowAxis.join(ax.split(a)), a)
