"""Campaigns: strict specs, sharded runs that survive kill -9, batch-size invariance,
divergence flagging, and the censored Weibull life analysis."""

import json
import os
import signal
import subprocess
import sys
import time
import tomllib

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from taichi_wear.stage import Stage
from taichi_wear.cli import app

runner = CliRunner()

# the coarse resolution of the test campaigns: one compiled kernel variant that every test spec
# shares (each new variant costs about a minute of compile in a cold CI run)
COARSE_SIMULATION = """[simulation]
steps_per_period = 128
first_settle_periods = 10
settle_periods = 2
record_periods = 2
max_increment_m = 1e-6
"""

SMALL = """
name = "small"
samples = 6
seed = 5
sampling = "{sampling}"
[gearset]
name = "chen2023"
[inputs.wear_coefficient_m2_per_N]
distribution = "empirical"
values = [2.74e-15, 1.67e-15, 1.19e-15]
[inputs.friction_coefficient]
distribution = "uniform"
low = 0.1
high = 0.2
[life]
wear_limit_m = 2e-6
cycle_limit = 3e4
""" + COARSE_SIMULATION + """[outputs]
milestones = [1e4]
[execution]
histories_per_shard = {batch}
"""


def write_spec(tmp_path, batch=2, sampling="lhs", text=None, name="spec.toml"):
    p = tmp_path / name
    p.write_text(text if text is not None else SMALL.format(batch=batch, sampling=sampling))
    return p


BAD_SPECS = [
    ("samples = 6", "samples = 0", "samples"),
    ('name = "small"', 'name = "../escape"', "name"),
    ('name = "small"', 'name = ".hidden"', "name"),
    ('sampling = "lhs"', 'sampling = "halton"', "sampling"),
    ("seed = 5", "seed = -1", "seed"),
    ('distribution = "uniform"', 'distribution = "beta"', "inputs.friction_coefficient"),
    ("low = 0.1\nhigh = 0.2", "low = 0.2\nhigh = 0.1", "inputs.friction_coefficient"),
    ("low = 0.1\nhigh = 0.2", "low = 0.1\nhigh = 2.0", "inputs.friction_coefficient"),
    ("[inputs.friction_coefficient]", "[inputs.module_m]", "inputs.module_m"),
    ("wear_limit_m = 2e-6", "wear_limit_m = -2e-6", "life.wear_limit_m"),
    ("wear_limit_m = 2e-6\n", "", "life"),
    ('name = "chen2023"', 'name = "nosuchset"', "gearset.name"),
    ("[execution]", "[execution]\ncolour = 1", "execution.colour"),
    ("steps_per_period = 128", 'steps_per_period = "64"', "simulation.steps_per_period"),
    ("[gearset]\n", '[gearset]\noverrides = {"sun.teeth" = -3}\n', "gearset.overrides.sun.teeth"),
]


@pytest.mark.parametrize("old,new,key", BAD_SPECS)
def test_malformed_specs_refused(tmp_path, old, new, key):
    text = SMALL.format(batch=2, sampling="lhs")
    assert old in text
    spec = write_spec(tmp_path, text=text.replace(old, new, 1))
    out = tmp_path / "out"
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(out)])
    assert r.exit_code == 2, r.output
    err = [ln for ln in r.output.strip().splitlines() if ln.startswith("error:")]
    assert len(err) == 1 and err[0].startswith(f"error: {key}"), r.output
    assert not out.exists()


def test_bad_toml_and_missing_file(tmp_path):
    r = runner.invoke(app, ["campaign", str(tmp_path / "none.toml")])
    assert r.exit_code == 2 and "no such file" in r.output
    bad = write_spec(tmp_path, text="name = [")
    r = runner.invoke(app, ["campaign", str(bad), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "invalid TOML" in r.output and not (tmp_path / "o").exists()


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    spec = write_spec(d, batch=2)
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(d / "out"), "--json"])
    assert r.exit_code == 0, r.output
    return d / "out" / "small", json.loads(r.stdout)


def test_result_set_readable_everywhere(reference_run):
    rs, manifest = reference_run
    import pyarrow.dataset as ds
    import pyarrow.parquet as pq

    samples = pd.read_parquet(rs / "samples.parquet")
    assert len(samples) == 6 and samples["sample_id"].tolist() == list(range(6))
    assert set(samples["status"]) == {"ok"}
    assert {"life_cycles", "life_hours", "censored", "failure_mode", "wear_max_sun_m_at_10000"} <= set(samples.columns)
    failed = ~samples["censored"]
    assert np.all(samples.loc[failed, "life_cycles"] < 3e4)
    assert np.all(samples.loc[~failed, "life_cycles"] == 3e4)
    stages = ds.dataset(rs / "stages", format="parquet").to_table().to_pandas()
    assert set(stages["sample_id"]) == set(range(6))
    meta = pq.read_schema(rs / "samples.parquet").metadata
    assert b"taichi_wear_spec" in meta and b"taichi_wear_versions" in meta
    assert manifest["status"] == "complete" and len(manifest["shards"]) == 3
    m = json.loads((rs / "manifest.json").read_text())
    assert m["spec_resolved"]["samples"] == 6 and "taichi" in m["versions"]
    # other readers (the test extra installs them, so a missing one fails here)
    import duckdb
    import polars

    assert duckdb.sql(f"select count(*) from '{rs / 'samples.parquet'}'").fetchall()[0][0] == 6
    assert polars.read_parquet(rs / "samples.parquet").height == 6


def test_same_results_whatever_the_batch_size(tmp_path, reference_run):
    """Shards of 2 histories against growing shards of 1, 2 and 3 (execution.first_shard_histories
    = 1, doubling up to 4): the same samples bit for bit."""
    rs, _ = reference_run
    spec = write_spec(tmp_path, text=SMALL.format(batch=4, sampling="lhs").replace(
        "[execution]", "[execution]\nfirst_shard_histories = 1"))
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(tmp_path / "out"), "--json"])
    assert r.exit_code == 0, r.output
    assert [s["n_samples"] for s in json.loads(r.stdout)["shards"]] == [1, 2, 3]
    a = pd.read_parquet(rs / "samples.parquet")
    b = pd.read_parquet(tmp_path / "out" / "small" / "samples.parquet")
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_a_stored_spec_of_an_older_release_keeps_its_meaning(tmp_path):
    """A result set's record written before 0.8.0 has no simulation.settle_steps_per_period and no
    execution.first_shard_histories: read as a stored spec (an update's prior), it settled at its
    recorded step and ran equal shards, so those are the values it gets, not the new defaults."""
    from taichi_wear.campaign.plan import resolved
    from taichi_wear.campaign.spec import load_spec, parse_spec

    spec, _ = load_spec(write_spec(tmp_path, batch=3))
    old = resolved(spec)
    del old["simulation"]["settle_steps_per_period"], old["execution"]["first_shard_histories"]
    back = parse_spec(old, stored=True)
    assert back.simulation.settle_steps_per_period == old["simulation"]["steps_per_period"]
    assert back.execution.first_shard_histories == 3 == back.execution.histories_per_shard
    fresh = parse_spec({k: v for k, v in old.items()})  # a spec as written today takes the defaults
    assert fresh.simulation.settle_steps_per_period == 256 and fresh.execution.first_shard_histories == 16


@pytest.mark.parametrize("n_histories,per_shard,first", [(512, 128, 16), (5, 128, 16), (100, 8, 16), (300, 64, 1),
                                                        (7, 1, 1)])
def test_shards_grow_from_the_first_to_histories_per_shard(n_histories, per_shard, first):
    """The shard layout (campaign.sharing.shard_members): every row in one shard, with the rows
    that read its history; the first shard min(first, per_shard) histories, each next one twice
    the one before up to per_shard, only the last one short."""
    from taichi_wear.campaign.sharing import shard_members, shard_sizes

    rng = np.random.default_rng(n_histories)
    heads = np.arange(n_histories)
    history = np.concatenate([heads, rng.choice(heads, size=n_histories // 2)])  # rows that share a history
    shards = shard_members(history, per_shard, first)
    sizes = shard_sizes(n_histories, per_shard, first)
    rows = np.concatenate(shards)
    assert sorted(rows.tolist()) == list(range(len(history)))  # a partition of the design's rows
    assert [len(np.unique(history[s])) for s in shards] == sizes and sum(sizes) == n_histories
    for s in shards:  # a history and every row that reads it lie in one shard
        assert set(np.flatnonzero(np.isin(history, history[s]))) == set(s.tolist())
    assert sizes[0] == min(first, per_shard, n_histories)
    for a, b in zip(sizes[:-2], sizes[1:-1]):
        assert b == min(2 * a, per_shard)
    assert max(sizes) <= per_shard
    # without a first size: shards of per_shard histories each, the old layout
    assert shard_sizes(n_histories, per_shard, per_shard) == [per_shard] * (n_histories // per_shard) + (
        [n_histories % per_shard] if n_histories % per_shard else [])


def test_existing_result_set_kept_without_overwrite(tmp_path, reference_run):
    rs, _ = reference_run
    spec = write_spec(tmp_path, batch=2)
    before = (rs / "samples.parquet").read_bytes()
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(rs.parent)])
    assert r.exit_code == 2 and "--overwrite" in r.output
    assert (rs / "samples.parquet").read_bytes() == before


@pytest.mark.slow  # a subprocess campaign killed with -9
def test_kill_9_then_resume_equals_uninterrupted(tmp_path, reference_run):
    rs, _ = reference_run
    spec = write_spec(tmp_path, batch=2)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "taichi_wear.cli", "campaign", str(spec), "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    shard0 = out / "small" / "shards" / "samples-00000.parquet"
    deadline = time.time() + 240
    while not shard0.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert shard0.exists(), "first shard never completed"
    os.killpg(proc.pid, signal.SIGKILL)  # in the middle of shard 1
    proc.wait()
    assert not (out / "small" / "manifest.json").exists()
    # what the killed writer left under data names is complete: a partial file only ever
    # exists as a hidden temporary (.<name>.<random>.tmp)
    import pyarrow.parquet as pq

    visible = [p for p in (out / "small").rglob("*.parquet") if not p.name.startswith(".")]
    assert shard0 in visible
    for p in visible:
        pq.read_table(p)  # raises on a truncated or partial file
    assert all(p.name.startswith(".") for p in (out / "small").rglob("*.tmp"))
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(out), "--resume"])
    assert r.exit_code == 0, r.output
    m = json.loads((out / "small" / "manifest.json").read_text())
    assert any(s.get("skipped") for s in m["shards"])
    a = pd.read_parquet(rs / "samples.parquet")
    b = pd.read_parquet(out / "small" / "samples.parquet")
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    # no temporary file of the killed writer is left behind
    assert not list((out / "small").rglob("*.tmp"))


def test_resume_refuses_a_different_spec(tmp_path, reference_run):
    rs, _ = reference_run
    text = SMALL.format(batch=2, sampling="lhs").replace("seed = 5", "seed = 6")
    spec = write_spec(tmp_path, text=text)
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(rs.parent), "--resume"])
    assert r.exit_code == 2 and "differs" in r.output


@pytest.mark.slow  # > 2 s: keeps the fast lane under 90 s
def test_analyze(reference_run):
    rs, _ = reference_run
    r = runner.invoke(app, ["analyze", str(rs), "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["samples"] == 6 and (rs / "analysis.md").exists()
    assert {"reliability.png", "probability.png", "wear.png"} <= set(s["figures"])
    assert all((rs / f).stat().st_size > 1000 for f in s["figures"])
    assert "wear_coefficient_m2_per_N" in s["sensitivity"]["spearman"]
    assert "note" in s["sensitivity"]["sobol"]  # not a Saltelli design
    md = (rs / "analysis.md").read_text()
    assert "Kaplan-Meier" in md and "B10" in md
    # every sample its own history (friction differs in every row); all six used
    assert (s["histories"], s["ok"], s["diverged"], s["life"]["n"]) == (6, 6, 0, 6)
    assert md.splitlines()[2].startswith("6 samples (6 coupled histories), 6 ok, 0 diverged, "
                                         f"{s['censored']} censored at the cycle limit of 3e+04 sun revolutions. "
                                         "The life statistics use the 6 ok samples: ")


SALTELLI = (SMALL.replace('sampling = "{sampling}"', 'sampling = "saltelli"').replace("samples = 6", "samples = 8")
            .replace("milestones = [1e4]", "milestones = [4e3]"))


def test_saltelli_campaign_gives_sobol_indices(tmp_path):
    """A Saltelli campaign (n = 2 over 2 inputs: 8 samples) runs and its analysis reports
    first- and total-order indices of an uncensored output for both inputs."""
    spec = write_spec(tmp_path, text=SALTELLI.format(batch=8))
    out = tmp_path / "out"
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(out)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["analyze", str(out / "small"), "--json", "--no-plots"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    sob = s["sensitivity"]["sobol"]
    assert sob["inputs"] == ["wear_coefficient_m2_per_N", "friction_coefficient"]
    # the header counts what it names: 8 samples, all ok, integrated as 4 coupled histories (the
    # AB_k rows share A's, the AB_friction rows B's: k is an exact scale), and the life
    # statistics over the 2 n = 4 independent draws (the A and B rows)
    manifest = json.loads((out / "small" / "manifest.json").read_text())
    assert s["histories"] == sum(sh["histories"] for sh in manifest["shards"]) == 4
    assert (s["samples"], s["ok"], s["diverged"], s["life"]["n"]) == (8, 8, 0, 4)
    header = (out / "small" / "analysis.md").read_text().splitlines()[2]
    assert header == (f"8 samples (4 coupled histories), 8 ok, 0 diverged, {s['censored']} censored at the cycle "
                      "limit of 3e+04 sun revolutions. The life statistics use the 4 independent draws (the ok rows "
                      "of the Saltelli design's A and B blocks; its AB_i rows repeat all but one input of A): "
                      f"{s['life']['failures']} failures, {s['life']['censored']} censored."), header
    assert len(sob["wear"]["first_order"]) == 2 and "4000 cycles" in sob["wear"]["output"]
    assert len(sob["life"]["total_order"]) == 2  # nothing censored: ln(life) too
    # a sample count that is no Saltelli design is refused, naming the valid ones
    bad = write_spec(tmp_path, text=SALTELLI.format(batch=8).replace("samples = 8", "samples = 10"), name="b.toml")
    r = runner.invoke(app, ["campaign", str(bad), "--out", str(tmp_path / "o2")])
    assert r.exit_code == 2 and "samples" in r.output and "power of two" in r.output


def test_fit_distribution_reproduces_the_default_campaign():
    """distribution = "fit" on the paper's Table 3 gives the lognormal written in the default
    campaign (maximum likelihood, scipy.stats.lognorm.fit)."""
    from pathlib import Path

    from taichi_wear.campaign.spec import load_spec, parse_spec
    from taichi_wear.wear.archard import TABLE3_WEAR_COEFFICIENT_M2_PER_N as T3

    default, _ = load_spec(Path(__file__).parent.parent / "campaigns" / "table3.toml")
    d = default.inputs["wear_coefficient_m2_per_N"]
    spec = parse_spec({"name": "f", "samples": 4, "seed": 1, "life": {"wear_limit_m": 8e-6},
                       "inputs": {"wear_coefficient_m2_per_N": {"distribution": "fit", "data": list(T3.values())}}})
    fitted = spec.inputs["wear_coefficient_m2_per_N"].fitted()
    assert fitted.median == pytest.approx(d.median, rel=1e-12) and fitted.sigma == pytest.approx(d.sigma, rel=1e-12)
    logk = np.log(list(T3.values()))
    assert fitted.median == pytest.approx(np.exp(logk.mean()), rel=1e-9)  # the closed-form MLE
    assert fitted.sigma == pytest.approx(logk.std(), rel=1e-6)


def test_diverging_sample_is_flagged_and_the_others_go_on():
    from taichi_wear.stage import SampleInputs
    from taichi_wear.gearset import load_gearset
    from taichi_wear.coupled.loop import run_coupled
    from taichi_wear.coupled.settings import WearSettings

    gs = load_gearset("chen2023")
    fast = WearSettings(cycle_limit=2e4, steps_per_period=128, first_settle_periods=10, settle_periods=2,
                        record_periods=2, max_increment_m=2e-6)
    # negative mesh damping (impossible physically) makes sample 1 blow up
    inputs = SampleInputs.from_gearset(gs, 3, mesh_damping_ratio=np.array([0.05, -2.0, 0.05]),
                                       friction_coefficient=np.array([0.1, 0.16, 0.2]))
    h = run_coupled(Stage.build(gs), inputs, fast)
    assert h.diverged.tolist() == [False, True, False]
    alone = run_coupled(Stage.build(gs), SampleInputs.from_gearset(gs, 1, friction_coefficient=0.2), fast)
    assert np.array_equal(alone.profiles_m[-1][0], h.profiles_m[-1][2])
    assert np.all(np.isfinite(h.profiles_m[-1]))


def test_unstable_time_step_refused(tmp_path):
    spec = write_spec(tmp_path, text=SMALL.format(batch=2, sampling="lhs").replace(
        "steps_per_period = 128", "steps_per_period = 32"))
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "simulation.steps_per_period" in r.output and "unstable" in r.output


def test_shipped_campaigns_are_valid():
    from pathlib import Path

    from taichi_wear.campaign.design import build_design
    from taichi_wear.campaign.spec import load_spec

    files = sorted((Path(__file__).parent.parent / "campaigns").glob("*.toml"))
    assert {f.name for f in files} >= {"table3.toml", "table3_empirical.toml", "chen2023_study.toml"}
    for f in files:
        spec, _ = load_spec(f)
        d = build_design(spec)
        assert len(d) == spec.samples
    study, _ = load_spec(files[[f.name for f in files].index("chen2023_study.toml")])
    d = build_design(study)
    # the full factorial: all flanks / sun only x friction on / off
    assert set(zip(d["sun_only"], d["friction_coefficient"])) == {(0, 0.16), (0, 0.0), (1, 0.16), (1, 0.0)}


@pytest.mark.parametrize("sampling", ["random", "lhs", "sobol"])
def test_design_distributions(sampling):
    from taichi_wear.campaign.design import build_design
    from taichi_wear.campaign.spec import parse_spec

    spec = parse_spec({
        "name": "d", "samples": 1024, "seed": 3, "sampling": sampling, "life": {"wear_limit_m": 1e-5},
        "inputs": {
            "friction_coefficient": {"distribution": "truncated_normal", "mean": 0.15, "std": 0.05,
                                     "low": 0.1, "high": 0.2},
            "input_torque_Nm": {"distribution": "normal", "mean": 100.0, "std": 5.0},
            "wear_coefficient_m2_per_N": {"distribution": "lognormal", "median": 1.8e-15, "sigma": 0.2},
            "mesh_damping_ratio": {"distribution": "uniform", "low": 0.03, "high": 0.1},
            "friction_velocity_scale_m_per_s": {"distribution": "fixed", "value": 0.005},
            "sun_only": {"distribution": "grid", "values": [0, 1]},
        }})
    d = build_design(spec)
    assert d.equals(build_design(spec))  # a pure function of the spec
    assert d["friction_coefficient"].between(0.1, 0.2).all()
    assert d["mesh_damping_ratio"].between(0.03, 0.1).all()
    # sample statistics of 1024 draws: 4 standard errors
    assert abs(d["input_torque_Nm"].mean() - 100) < 4 * 5 / 32
    assert abs(np.log(d["wear_coefficient_m2_per_N"]).median() - np.log(1.8e-15)) < 4 * 0.2 * 1.25 / 32
    assert (d["friction_velocity_scale_m_per_s"] == 0.005).all()
    assert d["sun_only"].tolist()[:4] == [0, 1, 0, 1]


# the note of a life reached in few stages (campaign.plan.check_campaign), which the coarse test specs
# (2 um limits in 1 um stages) all get: the tests that count a command's lines leave it out
FEW_STAGES_NOTE = "stage increments of"


def one_error_line(output: str) -> str:
    lines = [ln for ln in output.strip().splitlines() if ln.strip() and FEW_STAGES_NOTE not in ln]
    assert len(lines) == 1 and lines[0].startswith("error: "), output
    assert "Traceback" not in output
    return lines[0]


@pytest.mark.slow  # a second campaign process
def test_second_writer_refused_and_the_result_set_intact(tmp_path, reference_run):
    """A result set has one writer at a time: a second campaign on the same directory (even
    with --overwrite) is refused with one line while the first runs, which then completes
    the same result set as an undisturbed run."""
    rs, _ = reference_run
    spec = write_spec(tmp_path, batch=2)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "taichi_wear.cli", "campaign", str(spec), "--out", str(out), "--overwrite"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.time() + 240
    while not (out / "small" / "campaign.json").exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.02)
    assert (out / "small" / "campaign.json").exists()
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(out), "--overwrite", "--samples", "4"])
    assert proc.poll() is None, "the first writer finished before the second tried: no overlap tested"
    assert r.exit_code == 2 and "another taichi-wear campaign" in one_error_line(r.output)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    a = pd.read_parquet(rs / "samples.parquet")
    b = pd.read_parquet(out / "small" / "samples.parquet")
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    stages = pd.read_parquet(out / "small" / "stages")
    assert set(stages["sample_id"]) == set(range(6))


def test_resume_recomputes_a_truncated_shard(tmp_path, reference_run):
    """A shard damaged after it was written (a crash or a full disk) is detected by --resume,
    computed again, and the result set equals an uninterrupted run; analyze refuses the
    damaged set with one line instead of a traceback."""
    import shutil

    rs, _ = reference_run
    out = tmp_path / "out"
    shutil.copytree(rs, out / "small")
    shard = out / "small" / "shards" / "samples-00001.parquet"
    shard.write_bytes(shard.read_bytes()[: shard.stat().st_size // 2])
    top = out / "small" / "samples.parquet"
    top.write_bytes(top.read_bytes()[:100])
    r = runner.invoke(app, ["analyze", str(out / "small")])
    assert r.exit_code == 2 and "unreadable" in one_error_line(r.output)
    spec = write_spec(tmp_path, batch=2)
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(out), "--resume"])
    assert r.exit_code == 0, r.output
    m = json.loads((out / "small" / "manifest.json").read_text())
    redone = [s for s in m["shards"] if "recomputed_because" in s]
    assert [s["shard"] for s in redone] == [1]
    a = pd.read_parquet(rs / "samples.parquet")
    b = pd.read_parquet(top)
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_bad_paths_get_one_line(tmp_path):
    spec = write_spec(tmp_path, batch=2)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(blocker / "sub")])
    assert r.exit_code == 2 and "--out" in one_error_line(r.output)
    r = runner.invoke(app, ["simulate", "--out", str(blocker / "sub")])
    assert r.exit_code == 2 and "--out" in one_error_line(r.output)
    r = runner.invoke(app, ["analyze", str(tmp_path / "nothing")])
    assert r.exit_code == 2 and "DIR" in one_error_line(r.output)
    assert blocker.read_text() == "x"


@pytest.mark.parametrize("args,flag", [
    (["simulate", "--max-increment", "1e300"], "--max-increment"),
    (["simulate", "--cycles", "0"], "--cycles"),
    (["simulate", "--n-profile", "3"], "--n-profile"),
    (["dynamics", "--steps", "8"], "--steps"),
    (["campaign", "x.toml", "--samples", "0"], "--samples"),
    (["dynamics", "--arch", "gpu"], "--arch"),
    (["stiffness", "--quadrature", "1"], "--quadrature"),
])
def test_out_of_range_options_refused(tmp_path, args, flag):
    r = runner.invoke(app, args + (["--out", str(tmp_path / "o")] if args[0] in ("simulate", "dynamics") else []))
    assert r.exit_code == 2
    line = one_error_line(r.output)
    value = args[-1]
    shown = [value] + ([repr(float(value))] if value[0].isdigit() else [])
    assert flag in line and any(v in line for v in shown), line
    assert not (tmp_path / "o").exists()


@pytest.mark.slow  # two fresh taichi-wear processes
def test_version_and_quiet_taichi(tmp_path):
    from taichi_wear import __version__

    r = runner.invoke(app, ["--version"])
    assert r.exit_code == 0 and r.output.strip() == f"taichi-wear {__version__}"
    env = dict(os.environ)
    env.pop("TAICHI_WEAR_VERBOSE", None)
    cmd = [sys.executable, "-m", "taichi_wear.cli"]
    quiet = subprocess.run(cmd + ["stiffness", "--json", "--positions", "16"], capture_output=True, text=True, env=env)
    assert quiet.returncode == 0, quiet.stderr
    assert "[Taichi]" not in quiet.stdout + quiet.stderr and "Graphical" not in quiet.stderr
    json.loads(quiet.stdout)
    loud = subprocess.run(cmd + ["--verbose", "stiffness", "--json", "--positions", "16"], capture_output=True,
                          text=True, env=env)
    assert loud.returncode == 0 and "[Taichi]" in loud.stderr and "[Taichi]" not in loud.stdout
    json.loads(loud.stdout)


def test_help_lists_each_command_on_one_line():
    r = runner.invoke(app, ["--help"])
    assert r.exit_code == 0
    listing = r.output.split("Commands:")[1].strip().splitlines()
    names = [c.name or c.callback.__name__ for c in app.registered_commands]
    assert len(listing) == len(names)
    for line in listing:
        # a whole sentence, not cut short by the terminal listing
        assert line.split()[0] in names and line.rstrip().endswith(".") and not line.rstrip().endswith(".."), line


@pytest.mark.slow  # > 4 s: two coupled histories with planets of their own
def test_the_pins_campaign_spec_checks_draws_and_wears_each_planet_on_its_own(tmp_path):
    """campaigns/table3_pins.toml itself: it passes the schema and the physics check, its design
    draws every planet's pin error inside the +-25 um tolerance it states, every sample is a
    history of its own (pin errors are no exact scale), and two of its samples, run at a coarse
    resolution, wear planet by planet with a mesh load factor K_gamma > 1."""
    import tomllib
    from pathlib import Path

    from taichi_wear.campaign.design import build_design
    from taichi_wear.campaign.plan import check_campaign, history_heads, resolved
    from taichi_wear.campaign.shard import run_shard
    from taichi_wear.campaign.spec import load_spec, parse_spec

    path = Path(__file__).parent.parent / "campaigns" / "table3_pins.toml"
    spec, _ = load_spec(path)
    check_campaign(spec)
    design = build_design(spec)
    pins = [f"pin_tangential_p{n}_m" for n in range(4)]
    assert set(pins) <= set(design.columns)
    assert (design[pins].abs() <= 25e-6).all().all() and (design[pins].std() > 10e-6).all()  # U(-25, 25) um: std 14.4
    np.testing.assert_array_equal(history_heads(spec, design), np.arange(spec.samples))
    data = tomllib.loads(path.read_text())
    data["samples"] = 2
    data["simulation"] = {"n_profile": 21, "steps_per_period": 256, "first_settle_periods": 2,
                          "max_increment_m": 2e-6}
    data["life"]["cycle_limit"] = 2e3
    data["outputs"]["milestones"] = [1e3]
    samples, stages, _, _ = run_shard(resolved(parse_spec(data)), 0)
    assert (samples["status"] == "ok").all()
    assert {f"wear_max_planet_sun_side_p{n}_m" for n in range(4)} <= set(stages.columns)
    assert (samples["load_sharing_factor_sp_initial"] > 1.0 + 1e-3).all()  # unequal pins: unequal shares
    own = samples[[f"wear_max_planet_sun_side_p{n}_m_at_1000" for n in range(4)]].to_numpy()
    assert (own.max(1) > own.min(1) * (1 + 1e-3)).all()  # the planets wear apart


def test_the_old_name_of_histories_per_shard_still_works_with_a_warning(tmp_path):
    """execution.batch_size (and --batch-size) counted samples once and counts coupled histories
    now: the old names are read as execution.histories_per_shard (--histories-per-shard) with a
    one-line warning; both names at once are refused, one line, exit 2, nothing written."""
    import warnings

    from taichi_wear.campaign.spec import load_spec, parse_spec
    from taichi_wear.errors import InputWarning

    old = SMALL.format(sampling="lhs", batch=2).replace("histories_per_shard = 2", "batch_size = 3")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = parse_spec(__import__("tomllib").loads(old))
    assert spec.execution.histories_per_shard == 3
    assert [w.category for w in caught] == [InputWarning] and "histories_per_shard" in str(caught[0].message)
    path = tmp_path / "old.toml"
    path.write_text(old)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        assert load_spec(path, histories_per_shard=5)[0].execution.histories_per_shard == 5  # the option wins
    both = tmp_path / "both.toml"
    both.write_text(old.replace("batch_size = 3", "batch_size = 3\nhistories_per_shard = 3"))
    r = runner.invoke(app, ["campaign", str(both), "--out", str(tmp_path / "out")])
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert r.exit_code == 2 and len(lines) == 1 and "execution.batch_size" in lines[0], r.output
    assert not (tmp_path / "out" / "small").exists()
    r = runner.invoke(app, ["campaign", str(path), "--out", str(tmp_path / "out"), "--batch-size", "2",
                            "--histories-per-shard", "2"])
    assert r.exit_code == 2 and "--batch-size" in r.output


def _precision_spec(tmp_path):
    """SMALL with 32 samples of a lognormal k (the k-integrated B10 applies), 4 histories per shard."""
    text = SMALL.format(batch=4, sampling="lhs").replace("samples = 6", "samples = 32").replace(
        'distribution = "empirical"\nvalues = [2.74e-15, 1.67e-15, 1.19e-15]',
        'distribution = "lognormal"\nmedian = 1.7e-15\nsigma = 0.2')
    return write_spec(tmp_path, text=text, name="precision.toml")


def test_precision_stop_then_resume(tmp_path):
    """--precision (issue 31): the campaign stops at the first shard after which the k-integrated
    B10's 90 % interval is within the target (checked from MIN_DRAWS = 16 independent draws on),
    the stopped result set is a valid one (analyze reports the interval the stop was decided on),
    and --resume without the option runs the rest, keeping the stopped shards bit for bit."""
    from taichi_wear.campaign.precision import MIN_DRAWS

    spec = _precision_spec(tmp_path)
    out = tmp_path / "out"
    # +-2 %: the 16 k-integrated draws of this spec give about +-0.5 % (k's sigma 0.2 carries most of
    # the spread and is integrated exactly), so the first check, after 4 shards, stops it
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(out), "--precision", "2", "--json"])
    assert r.exit_code == 0, r.output
    m = json.loads(r.stdout)
    p = m["precision"]
    assert m["status"] == "precision_reached" and p["reached"] and p["method"] == "k_integrated"
    assert p["draws"] == MIN_DRAWS and m["samples_run"] == MIN_DRAWS < m["samples"] == 32
    lo, hi = p["ci"]
    assert lo < p["estimate"] < hi and 100 * (hi - lo) / (2 * p["estimate"]) == pytest.approx(p["half_width_percent"])
    assert p["half_width_percent"] <= 2.0
    stopped = pd.read_parquet(out / "small" / "samples.parquet")
    assert len(stopped) == MIN_DRAWS and stopped["sample_id"].tolist() == list(range(MIN_DRAWS))
    a = runner.invoke(app, ["analyze", str(out / "small"), "--json", "--no-plots"])
    assert a.exit_code == 0, a.output
    summary = json.loads(a.stdout)
    b10 = summary["life"]["k_integrated"]["B10"]
    assert b10["estimate"] == p["estimate"] and b10["ci"] == p["ci"]  # the same estimator, seed and draws
    assert summary["status"] == "precision_reached" and summary["design_samples"] == 32
    assert "stopped at its precision" in (out / "small" / "analysis.md").read_text()
    # a tighter target than the samples can give: the rest runs, and the manifest says it was not reached
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(out), "--resume", "--precision", "0.001", "--json"])
    assert r.exit_code == 0, r.output
    m = json.loads(r.stdout)
    assert m["status"] == "complete" and m["samples_run"] == 32 and not m["precision"]["reached"]
    assert sum(bool(s.get("skipped")) for s in m["shards"]) == 4  # the stopped shards were kept, not rerun
    full = pd.read_parquet(out / "small" / "samples.parquet")
    pd.testing.assert_frame_equal(full.iloc[:MIN_DRAWS], stopped, check_exact=True)
    # a precision stop that the finished shards already meet runs nothing
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(out), "--resume", "--precision", "50", "--json"])
    assert r.exit_code == 0 and json.loads(r.stdout)["precision"]["reached"]


@pytest.mark.parametrize("args,key", [(["--precision", "0"], "--precision"), (["--precision", "-1"], "--precision"),
                                      (["--precision", "1", "--workers", "2"], "--precision")])
def test_precision_refusals(tmp_path, args, key):
    spec = _precision_spec(tmp_path)
    out = tmp_path / "out"
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(out), *args])
    assert r.exit_code == 2, r.output
    assert one_error_line(r.output).startswith(f"error: {key}") and not out.exists()


def test_precision_refuses_a_grid(tmp_path):
    text = SMALL.format(batch=2, sampling="lhs").replace(
        'distribution = "uniform"\nlow = 0.1\nhigh = 0.2', 'distribution = "grid"\nvalues = [0.1, 0.2]')
    spec = write_spec(tmp_path, text=text)
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(tmp_path / "out"), "--precision", "1"])
    assert r.exit_code == 2 and "grid" in one_error_line(r.output) and not (tmp_path / "out").exists()


def test_precision_check_uses_the_independent_draws_and_shrinks_as_one_over_root_n():
    """b10_precision on synthetic lives (no simulation): Kaplan-Meier where k is not integrable;
    None below MIN_DRAWS; the Saltelli AB rows are not counted; the half-width falls about as
    1/sqrt(n) (4x the draws: 0.5x, within 0.3-0.7 for a bootstrap / Greenwood interval)."""
    from taichi_wear.campaign.precision import MIN_DRAWS, b10_precision
    from taichi_wear.campaign.spec import parse_spec

    rng = np.random.default_rng(7)

    def frame(n):
        life = np.exp(rng.normal(np.log(5e4), 0.3, n))
        return pd.DataFrame({"sample_id": np.arange(n), "life_cycles": life, "censored": np.zeros(n, bool),
                             "status": pd.array(["ok"] * n, dtype="string")})

    text = SMALL.format(batch=2, sampling="lhs").replace(  # k not sampled: no k to integrate
        '[inputs.wear_coefficient_m2_per_N]\ndistribution = "empirical"\nvalues = [2.74e-15, 1.67e-15, 1.19e-15]\n', '')
    spec = parse_spec(tomllib.loads(text.replace("samples = 6", "samples = 4000")))
    assert b10_precision(frame(MIN_DRAWS - 1), spec) is None
    small, large = b10_precision(frame(1000), spec), b10_precision(frame(4000), spec)
    assert small["method"] == "kaplan_meier" and small["draws"] == 1000
    assert 0.3 < large["half_width_percent"] / small["half_width_percent"] < 0.7
    # Saltelli over one input: 3072 = 1024 x (2 + 1) rows, of which A and B (the first 2048) are draws
    salt = parse_spec(tomllib.loads(text.replace("samples = 6", "samples = 3072").replace('"lhs"', '"saltelli"')))
    assert b10_precision(frame(3072), salt)["draws"] == 2048


def test_precision_line_of_an_open_interval():
    """The campaign's closing line when the B10 interval stays open (a Kaplan-Meier B10 without a
    lower bound, the manifest's half-width null) says so instead of failing."""
    from taichi_wear.cli import _precision_line

    p = {"target_percent": 1.0, "reached": False, "method": "kaplan_meier", "estimate": 4.1e4, "ci": [None, 5e4],
         "half_width_percent": None, "draws": 20, "shards_used": 10, "shards": 10}
    line = _precision_line(p, 20)
    assert "open interval" in line and "[open, 50000]" in line and "not reached" in line
