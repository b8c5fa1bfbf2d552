"""Success paths of the commands through typer's CliRunner at tiny resolution settings: what
simulate, bench, converge and reproduce print and write (physically sensible values, files
that pandas reads back, --json that parses), the campaign's summary line, and usage errors
of typer's own parser as one line."""

import json
import math
import re

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from taichi_wear.cli import app
from taichi_wear.geometry import FLANK_NAMES

from .test_campaign import SMALL, one_error_line

runner = CliRunner()

# coarse but stable (RK4 needs 91 steps per mesh period on chen2023; simulate checks it)
TINY = ["--n-profile", "21", "--steps", "128", "--first-settle", "4", "--settle", "1", "--record", "1"]
RPM = 1500.0  # chen2023's input speed


@pytest.mark.slow  # > 4 s: a whole coupled run or a subprocess
def test_simulate_json_and_result_files(tmp_path):
    out = tmp_path / "sim"
    r = runner.invoke(app, ["simulate", "--cycles", "2e4", "--max-increment", "2e-6", *TINY, "--out", str(out),
                            "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert {"gearset", "wear_model", "sun_only", "friction", "stages", "cycles", "life_cycles", "hours_per_cycle",
            "duty", "wear_max_m", "dte_sp_std_m", "dte_rp_std_m", "settings", "timings_s"} <= set(s)
    assert s["gearset"] == "chen2023" and s["wear_model"] == "improved" and s["friction"] and not s["sun_only"]
    assert s["cycles"] == pytest.approx(2e4, rel=1e-12) and s["life_cycles"] is None  # no wear limit: ran to the end
    assert s["duty"] is None and s["hours_per_cycle"] == pytest.approx(1 / (60 * RPM), rel=1e-12)
    assert s["settings"]["n_profile"] == 21 and s["settings"]["steps_per_period"] == 128
    wear = s["wear_max_m"]
    assert set(wear) == set(FLANK_NAMES)
    # every flank wears, the sun most (it meets four planets per revolution), and by 2e4
    # revolutions a fraction of a micrometre to a few micrometres, not more than the 2 um
    # stage increment allows per stage
    assert all(w > 0 for w in wear.values()) and wear["sun"] == max(wear.values())
    assert 1e-7 < wear["sun"] < s["stages"] * 2e-6
    for key in ("dte_sp_std_m", "dte_rp_std_m"):  # DTE fluctuation of the order of a micrometre
        assert all(1e-8 < v < 1e-5 for v in s[key].values()), (key, s[key])
    # the files: summary.json is what --json printed; the Parquet tables read back with pandas
    assert json.loads((out / "summary.json").read_text()) == s
    stages = pd.read_parquet(out / "stages.parquet")
    assert len(stages) == s["stages"] and stages["cycles"].is_monotonic_increasing
    assert stages["cycles"].iloc[0] == 0 and stages["cycles"].iloc[-1] == pytest.approx(2e4, rel=1e-12)
    assert (np.diff(stages["wear_max_sun_m"]) >= 0).all()  # wear never decreases
    assert stages["wear_max_sun_m"].iloc[-1] == wear["sun"]
    assert stages["dte_sp_m_std"].iloc[0] == s["dte_sp_std_m"]["start"]
    prof = pd.read_parquet(out / "profiles.parquet")
    assert set(prof["flank"]) == set(FLANK_NAMES) and (prof["wear_m"] >= 0).all()
    assert prof.groupby(["stage", "flank"]).size().eq(21).all()  # 21 points per flank and stage
    for png in ("fig15_wear_profiles.png", "fig17_tvms.png", "fig18_23_dynamics_vs_wear.png"):
        assert (out / png).stat().st_size > 1000


def test_simulate_prints_a_summary_sun_only_without_friction():
    r = runner.invoke(app, ["simulate", "--cycles", "5e3", "--max-increment", "2e-6", "--sun-only", "--no-friction",
                            *TINY])
    assert r.exit_code == 0, r.output
    lines = r.stdout.strip().splitlines()
    m = re.fullmatch(r"chen2023: (\d+) stages to 5000 cycles \(improved model, sun only, friction off\)", lines[0])
    assert m and int(m.group(1)) >= 2, lines[0]
    wear = {ln.split()[2]: float(ln.split()[3]) for ln in lines[1:5]}  # "  max wear FLANK  X um"
    assert set(wear) == set(FLANK_NAMES) and all(ln.endswith(" um") for ln in lines[1:5])
    # only the sun wears
    assert wear["sun"] > 0 and all(wear[f] == 0 for f in FLANK_NAMES if f != "sun")
    assert lines[5].startswith("  DTE std s-p ") and lines[5].endswith(" m") and len(lines) == 8
    # equal planets: K_gamma 1 at the start and the end (docs/model.md section 13)
    kg = re.fullmatch(r"  K_gamma s-p (\S+) -> (\S+)", lines[6])
    assert kg and all(abs(float(x) - 1.0) < 1e-3 for x in kg.groups()), lines[6]
    # the mass lost (docs/model.md section 15): the sun's alone, and it is the total
    ml = re.fullmatch(r"  mass loss: sun (\S+) mg, planets (\S+) mg, ring (\S+) mg, total (\S+) mg", lines[7])
    assert ml and float(ml[1]) > 0 and float(ml[2]) == float(ml[3]) == 0 and ml[4] == ml[1], lines[7]


@pytest.mark.slow  # times the kernel for seconds by design
def test_bench_json_and_text():
    r = runner.invoke(app, ["bench", "--samples", "4", "--no-compile-times", "--coupled", "2", "--json"])
    assert r.exit_code == 0, r.output
    b = json.loads(r.stdout)
    c = b["coupled"]  # the coupled loop at the default resolution: two samples to 8 um or 8e4 revolutions
    assert c["batch"] == 2 and c["stages"] >= 2 and c["s_per_sample"] == pytest.approx(c["wall_s"] / 2)
    assert c["samples_per_min"] == pytest.approx(120 / c["wall_s"]) and c["dynamics_s"] > 0
    assert b["arch"] == "cpu" and b["precision"] == "f64" and "compile" not in b
    assert b["flops_per_step"] > 0 and b["threads"] >= 1
    (row,) = b["results"]
    assert row["batch"] == 4
    assert row["taichi_sample_steps_per_s"] > 0 and row["numpy_sample_steps_per_s"] > 0
    assert row["speedup"] == pytest.approx(row["taichi_sample_steps_per_s"] / row["numpy_sample_steps_per_s"])
    assert row["taichi_GFLOP_per_s"] == pytest.approx(row["taichi_sample_steps_per_s"] * b["flops_per_step"] / 1e9)


CONVERGE = ["--n-profile", "11", "--steps", "128", "--max-increment", "4e-6", "--first-settle", "2", "--settle", "0",
            "--record", "1"]


@pytest.mark.slow  # > 2 s: keeps the fast lane under 90 s
def test_converge_json_at_tiny_settings():
    from taichi_wear.coupled.convergence import format_table

    r = runner.invoke(app, ["converge", *CONVERGE, "--json"])
    assert r.exit_code == 0, r.output
    c = json.loads(r.stdout)
    assert c["samples"] == 5 and c["wear_limit_m"] == 8e-6  # the default campaign's (--wear-limit)
    assert c["base"]["n_profile"] == 11 and c["base"]["steps_per_period"] == 128
    assert c["base"]["max_increment_m"] == 4e-6
    life = np.array(c["life_base"], dtype=float)
    assert len(life) == 5 and np.isfinite(life).all() and (life > 0).all() and (life < c["cycle_limit"]).all()
    # one wear coefficient, friction 0.05 ... 0.30: life within a few per cent across them (Lambda
    # = k life spans 1.6 % over mu in [0.1, 0.2], engineering notes; 10 % bounds the coarse grid)
    assert life.max() / life.min() < 1.1
    rows = {row["setting"]: row for row in c["rows"]}
    assert list(rows) == ["base", "flank points x2", "time step / 2", "settle step / 2", "stage / 2", "periods x2",
                          "all refined"]
    assert rows["base"]["cost_vs_base"] == 1.0
    for name, row in rows.items():
        assert row["censored"] == 0 and row["stages"] >= 2 and row["wall_s"] > 0
        assert len(row["life"]) == 5 and np.allclose(row["life"], life, rtol=0.5), name  # each run's own lives
        if name != "base":
            for key in ("life_max", "profile_max", "dte_sp_std_max"):
                assert math.isfinite(row[key]) and row[key] >= 0, (name, key)
            # refining a coarse setting moves the life by per cent, not by factors
            assert row["life_max"] < 0.5, (name, row["life_max"])
    text = format_table(c).splitlines()  # the command's text output (without --json)
    # the settling step is at most the recorded one: 128 here, so its refinement changes nothing
    assert text[0].startswith("base: 11 flank points, 128 steps per mesh period (128 settling), 4 um stages")
    assert rows["settle step / 2"]["life_max"] == 0.0
    assert len(text) == 2 + len(rows) and text[2].split()[0] == "base"


@pytest.mark.slow  # > 4 s: a whole coupled run or a subprocess
def test_reproduce_writes_its_report_at_a_tiny_resolution(tmp_path):
    from taichi_wear.coupled.reproduce import DIRECTION_ONLY, NOT_REPRODUCED, REPRODUCED

    out = tmp_path / "chen2023"
    r = runner.invoke(app, ["reproduce", "--out", str(out), "--n-profile", "21", "--steps", "128",
                            "--max-increment", "4e-6", "--first-settle", "4", "--settle", "1", "--record", "1"])
    assert r.exit_code == 0, r.output
    assert r.stdout.strip() == f"wrote {out / 'README.md'}"
    md = (out / "README.md").read_text()
    assert md.startswith("# Reproduction of Chen, Dong & Min (2023)")
    assert "Not the reproduction: a quick check at a coarse resolution** (21 flank points, 128 steps" in md
    findings = md.split("| paper | ours | criterion | verdict |\n|---|---|---|---|\n")[1].split("\n\n")[0].splitlines()
    assert len(findings) == 15
    assert all(f.rstrip(" |").rsplit("| ", 1)[1] in (REPRODUCED, DIRECTION_ONLY, NOT_REPRODUCED) for f in findings)
    # the sun wears most even at this resolution (engagement counts, not resolution)
    assert next(f for f in findings if f.startswith("| sun wears most |")).endswith(f"| {REPRODUCED} |")
    # Tables 4 and 5 at N = 0, 1e4, 3e4, 5e4: the stages landed on the milestones
    for table in ("## Table 4", "## Table 5"):
        rows = md.split(table)[1].split("\n\n")[1].splitlines()[2:]
        assert [row.split(" | ")[0] for row in rows] == ["| 0e+00", "| 1e+04", "| 3e+04", "| 5e+04"]
    for png in ("fig15_wear_profiles.png", "fig17_tvms.png", "fig18_23_dynamics_vs_wear.png"):
        assert (out / png).stat().st_size > 1000


def test_reproduce_refuses_an_unstable_time_step(tmp_path):
    r = runner.invoke(app, ["reproduce", "--out", str(tmp_path / "o"), "--steps", "64"])
    assert r.exit_code == 2 and "--steps" in one_error_line(r.output) and "unstable" in r.output
    assert not (tmp_path / "o").exists()


def test_reproduce_defaults_are_the_study():
    """The resolution options are hidden and default to the study's settings: the report
    without them is the reproduction, and says nothing of a quick check."""
    from taichi_wear.coupled.settings import WearSettings
    from taichi_wear.coupled.reproduce import MILESTONES, default_settings

    assert default_settings() == WearSettings(cycle_limit=8e4, milestones=MILESTONES)
    r = runner.invoke(app, ["reproduce", "--help"])
    assert r.exit_code == 0 and "--n-profile" not in r.output and "--out" in r.output


def test_campaign_prints_its_summary_line(tmp_path):
    """N samples in X s: F reached end of life, D diverged -> DIR, with F and D those of the
    result set (two samples of the campaign tests' set, one wearing out, one not)."""
    text = (SMALL.format(batch=2, sampling="lhs").replace("samples = 6", "samples = 2")
            .replace("values = [2.74e-15, 1.67e-15, 1.19e-15]", "values = [2.74e-15, 1.19e-15]")
            .replace("cycle_limit = 3e4", "cycle_limit = 1e4").replace("milestones = [1e4]", "milestones = [5e3]")
            .replace("[simulation]", "[simulation]\nn_profile = 21"))
    spec = tmp_path / "two.toml"
    spec.write_text(text)
    out = tmp_path / "out"
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(out)])
    assert r.exit_code == 0, r.output
    m = re.fullmatch(r"2 samples in (\d+\.\d) s: (\d+) reached end of life, (\d+) diverged -> (.+)", r.stdout.strip())
    assert m, r.stdout
    samples = pd.read_parquet(out / "small" / "samples.parquet")
    manifest = json.loads((out / "small" / "manifest.json").read_text())
    assert float(m.group(1)) == pytest.approx(manifest["wall_s"], abs=0.051)
    assert int(m.group(2)) == (~samples["censored"]).sum() == manifest["failed"]
    assert int(m.group(3)) == (samples["status"] == "diverged").sum() == manifest["diverged"] == 0
    assert m.group(4) == str(out / "small")
    # life ~ 1 / k: the sample of the larger wear coefficient reaches the 2 um limit (after
    # about 6e3 revolutions), the other, 2.3 times slower, is censored at the 1e4 cycle limit
    s = samples.sort_values("wear_coefficient_m2_per_N")
    assert s["censored"].tolist() == [True, False] and int(m.group(2)) == 1
    assert 1e4 / 2.3 < s["life_cycles"].iloc[1] < 1e4 == s["life_cycles"].iloc[0]


@pytest.mark.parametrize("args,words", [
    (["stiffness", "--colour", "1"], ["No such option", "--colour"]),
    (["campaign"], ["Missing argument", "SPEC.toml"]),
    (["no-such-command"], ["No such command"]),
])
def test_usage_errors_of_the_parser_are_one_line(args, words):
    r = runner.invoke(app, args)
    assert r.exit_code == 2
    line = one_error_line(r.output)
    assert all(w in line for w in words), line


def test_planet_sharing_writes_its_report_at_a_tiny_resolution(tmp_path):
    """The study's 4-planet runs (``--quick``) and its static table: a floating sun lowers
    K_gamma, and with 3 planets (the static table) removes it (docs/model.md section 13)."""
    import json

    out = tmp_path / "ps"
    r = runner.invoke(app, ["planet-sharing", "--out", str(out), "--quick"])
    assert r.exit_code == 0, r.output
    assert {p.name for p in out.iterdir()} >= {"planet_sharing.json", "planet_sharing.md", "planet_sharing.png"}
    rep = json.loads((out / "planet_sharing.json").read_text())
    cases = rep["cases"]
    assert set(cases) == {"4 planets, fixed sun", "4 planets, floating sun"}
    assert cases["4 planets, fixed sun"]["k_gamma_start"] > cases["4 planets, floating sun"]["k_gamma_start"] > 1.05
    assert len(rep["static"]) == 18 and all(row["k_gamma"] >= 1.0 for row in rep["static"])
    three_floating = [r["k_gamma"] for r in rep["static"] if r["planets"] == 3 and r["floating_sun"]]
    assert np.allclose(three_floating, 1.0, atol=1e-6)
