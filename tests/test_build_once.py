"""The fixed part of a run is built once and specs are checked in two steps: the schema
(cheap, pure, no Taichi) wherever a spec is read, the physics once where a campaign opens.
And the bad inputs that used to get through are refused with one line naming the key the
user wrote, exit code 2 and nothing written."""

import json
import subprocess
import sys
import warnings

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from taichi_wear.cli import app
from taichi_wear.errors import SpecError
from taichi_wear.gearset import load_gearset
from taichi_wear.geometry import PlanetaryGeometry
from taichi_wear.stage import PIN_FIELDS, PIN_INPUT, SAMPLED_INPUTS, SampleInputs, Stage

from .test_updating import OBS, prior_run, refused_observation_file  # noqa: F401  (prior_run: the prior result set)

runner = CliRunner()

NO_TAICHI = "import sys; sys.modules['taichi'] = None\n"  # any `import taichi` now raises ImportError


def one_error_line(output: str) -> str:
    lines = [ln for ln in output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), output
    return lines[0]


# --- build once --------------------------------------------------------------------------

@pytest.mark.slow  # > 4 s: a whole coupled run or a subprocess
def test_the_geometry_is_built_once_per_run(monkeypatch, tmp_path):
    """A coupled run (simulate) and a campaign shard each derive the geometry from the gear
    set once: every layer below takes the stage."""
    calls = []
    real = PlanetaryGeometry.from_gearset.__func__
    monkeypatch.setattr(PlanetaryGeometry, "from_gearset",
                        classmethod(lambda cls, gs: calls.append(1) or real(cls, gs)))
    r = runner.invoke(app, ["simulate", "--cycles", "2000", "--n-profile", "21", "--steps", "256",
                            "--first-settle", "2", "--json"])
    assert r.exit_code == 0, r.output
    assert len(calls) == 1
    from taichi_wear.campaign.plan import resolved
    from taichi_wear.campaign.shard import run_shard
    from taichi_wear.campaign.spec import parse_spec

    calls.clear()
    spec = parse_spec({"name": "once", "samples": 2, "seed": 1, "life": {"wear_limit_m": 8e-6, "cycle_limit": 2e3},
                       "simulation": {"n_profile": 21, "steps_per_period": 256, "first_settle_periods": 2},
                       "inputs": {"friction_coefficient": {"distribution": "uniform", "low": 0.1, "high": 0.2}}})
    samples, *_ = run_shard(resolved(spec), 0)
    assert len(samples) == 2 and len(calls) == 1


@pytest.mark.slow  # > 4 s: a whole campaign of three shards
def test_the_geometry_and_the_dynamic_model_are_built_once_per_campaign(monkeypatch, tmp_path):
    """A campaign checks its stage once when it opens (check_campaign) and every shard it runs
    in this process reuses that stage: the geometry and the lumped dynamic model are each built
    once per run, however many shards and stages of wear (the RK4 stability check, every
    shard's dynamics problem and the loop's symmetry test all read the stage's one model)."""
    import taichi_wear.dynamics.model as model
    from taichi_wear.campaign.run import run_campaign
    from taichi_wear.campaign.spec import parse_spec

    geometry, models = [], []
    real_geo, real_model = PlanetaryGeometry.from_gearset.__func__, model._assemble
    monkeypatch.setattr(PlanetaryGeometry, "from_gearset",
                        classmethod(lambda cls, gs: geometry.append(1) or real_geo(cls, gs)))
    monkeypatch.setattr(model, "_assemble", lambda stage: models.append(1) or real_model(stage))
    spec = parse_spec({"name": "once", "samples": 3, "seed": 1, "life": {"wear_limit_m": 8e-6, "cycle_limit": 2e3},
                       "simulation": {"n_profile": 21, "steps_per_period": 256, "first_settle_periods": 2},
                       "execution": {"histories_per_shard": 1},
                       "inputs": {"friction_coefficient": {"distribution": "uniform", "low": 0.1, "high": 0.2}}})
    manifest = run_campaign(spec, "", out_root=tmp_path)
    assert len(manifest["shards"]) == 3  # three shards, one history each
    assert len(geometry) == 1 and len(models) == 1, (len(geometry), len(models))


def test_every_sampled_input_is_a_field_of_the_one_record():
    """A campaign may sample exactly the fields of SampleInputs but the speed, the per-planet
    pin errors by one input per planet and direction; the coupled loop reads sun_only and
    relief_scale from the same record."""
    gs = load_gearset("chen2023")
    x = SampleInputs.from_gearset(gs, 3, sun_only=np.array([0.0, 1.0, 0.0]), relief_scale=2.0)
    assert len(x) == 3 and x.relief_scale.tolist() == [2.0] * 3 and x.sun_only[1] == 1.0
    scalar = {k for k in SAMPLED_INPUTS if not PIN_INPUT.match(k)}
    assert scalar | {"input_speed_rpm"} | set(PIN_FIELDS) == set(vars(x))
    assert x.pin_radial_m is None  # no errors: every planet alike
    pins = SampleInputs.from_gearset(gs, 3, pin_tangential_p3_m=np.array([1e-6, 2e-6, 3e-6]))
    assert pins.pin_tangential_m[:, 3].tolist() == [1e-6, 2e-6, 3e-6] and not pins.pin_radial_m.any()
    with pytest.raises(TypeError, match="no input"):
        SampleInputs.from_gearset(gs, 1, pin_tangential_p4_m=1e-6)  # chen2023 has planets 0 ... 3
    with pytest.raises(TypeError, match="no input"):
        SampleInputs.from_gearset(gs, 1, sun_ony=1.0)
    rep = x.repeat(2)
    assert rep.sun_only.tolist() == [0.0, 0.0, 1.0, 1.0, 0.0, 0.0]


def test_the_layers_take_the_stage_not_the_gear_set():
    from taichi_wear.coupled.loop import run_coupled
    from taichi_wear.dynamics.simulate import DynamicsProblem

    gs = load_gearset("chen2023")
    with pytest.raises(TypeError, match="Stage.build"):
        run_coupled(gs)
    with pytest.raises(TypeError, match="Stage.build"):
        DynamicsProblem(gs)


def test_the_stage_holds_what_the_layers_used_to_derive():
    """The stage's constants equal what the geometry and the contact laws give directly."""
    from taichi_wear.wear.archard import engagements_per_sun_revolution

    gs = load_gearset("chen2023")
    st = Stage.build(gs)
    geo = PlanetaryGeometry.from_gearset(gs)
    assert st.planet_load_N_per_Nm == geo.nominal_planet_load_N(1.0)
    assert np.array_equal(st.engagements_per_rev, engagements_per_sun_revolution(25, 31, 87, 4))
    assert st.flank_grid(41) is st.flank_grid(41)  # built once per resolution
    assert st.relief_m(41) is None and not st.has_relief
    lumped = Stage.build(load_gearset("linparker1999"))
    assert not lumped.involute and lumped.geometry is None


# --- schema apart from physics -------------------------------------------------------------

def test_parse_spec_imports_no_taichi():
    code = NO_TAICHI + (
        "from taichi_wear.campaign.spec import load_spec\n"
        "spec, _ = load_spec('campaigns/table3.toml')\n"
        "assert spec.samples == 1024\n"
        "assert not any(m == 'taichi' or m.startswith('taichi.') for m in sys.modules if sys.modules[m])\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


@pytest.mark.slow  # > 4 s: a whole coupled run or a subprocess
def test_analyze_passes_with_taichi_unimportable(prior_run, tmp_path):  # noqa: F811
    """analyze is statistics: it reads a result set and its spec's schema, never the engine."""
    root, _ = prior_run
    import shutil

    d = tmp_path / "prior"
    shutil.copytree(root / "out" / "prior", d)
    code = NO_TAICHI + ("import sys\nfrom taichi_wear.cli import app\n"
                        f"sys.argv = ['taichi-wear', 'analyze', {str(d)!r}, '--json', '--no-plots']\napp()\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["samples"] == 8 and (d / "analysis.md").is_file()


def test_the_physics_is_checked_when_the_campaign_opens(tmp_path):
    """parse_spec admits a spec whose gear set cannot be built (it does not build it); the
    campaign refuses it before writing anything, naming the override."""
    from taichi_wear.campaign.spec import parse_spec

    data = {"name": "bad", "samples": 2, "seed": 1, "life": {"wear_limit_m": 8e-6},
            "gearset": {"overrides": {"n_planets": 5}}}
    parse_spec(data)
    spec = tmp_path / "bad.toml"
    spec.write_text('name = "bad"\nsamples = 2\nseed = 1\n[gearset.overrides]\nn_planets = 5\n'
                    "[life]\nwear_limit_m = 8e-6\n")
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(tmp_path / "out")])
    assert r.exit_code == 2 and "gearset.overrides.n_planets" in one_error_line(r.output)
    assert not (tmp_path / "out").exists()


# --- the bad inputs that got through -------------------------------------------------------

@pytest.mark.filterwarnings("error")  # refused before any arithmetic: no overflow warning either
@pytest.mark.parametrize("old,new,key,reason", [
    ("value = 1.0", "value = -3.4", "observation.0.value", "negative"),           # a negative wear depth
    ("value = 1.0", "value = 5e15", "observation.0.value", "outside"),            # 5e9 m, in um
    ("value = 1.0", "value = 1e300", "observation.0.value", "outside"),
    ("std = 0.05", "std = 1e300", "observation.0.std", "no information"),
    ("std = 0.05", "std = inf", "observation.0.std", "finite"),
])
def test_observations_out_of_their_physical_range_refused(prior_run, tmp_path, old, new, key, reason):  # noqa: F811
    line = refused_observation_file(prior_run, tmp_path, old, new)
    assert key in line and reason in line, line


def test_ten_thousand_observations_are_read_at_once_without_warnings():
    """10 000 observations (the most one file may hold) are weighed in one pass over each
    sample's history, with no pandas fragmentation; one more is refused."""
    from taichi_wear.updating.observations import MAX_OBSERVATIONS, parse_observations
    from taichi_wear.updating.run import particles_from

    n = MAX_OBSERVATIONS
    cyc = np.linspace(1.0, 1e4, n)
    data = {"observation": [{"cycles": float(c), "quantity": "wear_max_sun_m", "value": 1e-4 * float(c), "unit": "um",
                             "std": 0.1} for c in cyc]}
    obs = parse_observations(data, ["wear_max_sun_m"], 2e4)
    stages = pd.DataFrame({"sample_id": np.repeat(np.arange(3), 2), "cycles": np.tile([0.0, 2e4], 3),
                           "wear_max_sun_m": np.tile([0.0, 2e-6], 3)})
    samples = pd.DataFrame({"sample_id": np.arange(3), "k": [1.0, 2.0, 3.0], "life_cycles": np.full(3, 2e4),
                            "life_hours": np.ones(3), "censored": np.ones(3, bool), "status": ["ok"] * 3,
                            "failure_mode": [""] * 3})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        p = particles_from(samples, stages, obs, ["k"], "prior")
    np.testing.assert_allclose(p[[f"predicted_{j}" for j in range(n)]].to_numpy()[0], 1e-10 * cyc, rtol=1e-12)
    with pytest.raises(SpecError) as exc:
        parse_observations({"observation": data["observation"] * 2}, ["wear_max_sun_m"], 2e4)
    assert exc.value.key == "observation" and len(str(exc.value)) < 200


def test_a_huge_duty_table_is_refused_in_one_short_line(tmp_path):
    duty = tmp_path / "duty.toml"
    duty.write_text("[duty]\n" + "".join("[[duty.bin]]\ntorque_Nm = 50.0\nspeed_rpm = 1500.0\nfraction = 1e-4\n"
                                         for _ in range(10_000)))
    r = runner.invoke(app, ["simulate", "--duty", str(duty), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2
    line = one_error_line(r.output)
    assert "--duty.bin" not in line and "duty.bin" in line and "at most 64" in line and len(line) < 300, line
    assert not (tmp_path / "o").exists()


def test_an_infinite_sigma_is_refused_by_its_own_key(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('name = "s"\nsamples = 4\nseed = 1\n[inputs.wear_coefficient_m2_per_N]\n'
                    'distribution = "lognormal"\nmedian = 1.7e-15\nsigma = inf\n[life]\nwear_limit_m = 8e-6\n')
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(tmp_path / "out")])
    assert r.exit_code == 2
    assert "inputs.wear_coefficient_m2_per_N.sigma = inf" in one_error_line(r.output)
    assert not (tmp_path / "out").exists()


def test_a_shift_that_makes_the_ring_shift_impossible_names_the_key_set(tmp_path):
    r = runner.invoke(app, ["stiffness", "--set", "planet.profile_shift_coefficient=1.2", "--out",
                            str(tmp_path / "c.parquet")])
    assert r.exit_code == 2
    line = one_error_line(r.output)
    assert line.startswith("error: planet.profile_shift_coefficient = 1.2") and "ring shift" in line, line
    assert not any(tmp_path.iterdir())


def test_overlapping_tip_and_root_relief_refused():
    """6 mm of tip and 6 mm of root relief on the ~9.7 mm sun flank overlap."""
    with pytest.raises(SpecError) as exc:
        Stage.build(load_gearset("chen2023", ["modifications.sun.tip_relief_m=5e-6",
                                              "modifications.sun.tip_relief_length_m=6e-3",
                                              "modifications.sun.root_relief_m=5e-6",
                                              "modifications.sun.root_relief_length_m=6e-3"]))
    assert exc.value.key == "modifications.sun.root_relief_length_m" and "overlap" in exc.value.reason


def test_the_second_writer_of_an_update_is_told_it_is_an_update(prior_run, tmp_path):  # noqa: F811
    from taichi_wear.campaign.resultset import ResultSet, ResultSetLock

    root, _ = prior_run
    obs = tmp_path / "obs.toml"
    obs.write_text(OBS.format(value=1.0))
    out = tmp_path / "out"
    with ResultSetLock(ResultSet(out, "prior.obs"), "update"):
        r = runner.invoke(app, ["update", str(root / "out" / "prior"), str(obs), "--out", str(out)])
    assert r.exit_code == 2
    line = one_error_line(r.output)
    assert "another taichi-wear update" in line and "campaign" not in line, line
    assert not (out / "prior.obs").exists()


def test_tables_of_a_subset_equal_the_batch_rows_bit_for_bit():
    """The coupled loop recomputes the tables of the samples that moved only: each sample's
    table depends on its own deviation and load, not on the rest of the batch."""
    from taichi_wear.dynamics.simulate import mesh_tables

    stage = Stage.build(load_gearset("chen2023"))
    rng = np.random.default_rng(4)
    dev = rng.uniform(0, 4e-6, (5, 4, 41)).cumsum(-1) / 10
    load = np.array([900.0, 1400.0, 1100.0, 2000.0, 700.0])  # different Hertz widths across the batch
    full = mesh_tables(stage, dev, contact_load_N=load)
    rows = np.array([False, True, False, True, True])
    sub = mesh_tables(stage, dev[rows], contact_load_N=load[rows])
    assert np.array_equal(full.k_N_per_m[rows], sub.k_N_per_m) and np.array_equal(full.e_m[rows], sub.e_m)
    merged = mesh_tables(stage, dev, contact_load_N=load * 1.1).with_rows(rows, sub)
    assert np.array_equal(merged.k_N_per_m[rows], full.k_N_per_m[rows])


def test_the_unworn_tables_are_computed_once_per_stage():
    """The RK4 stability check, a dynamics problem and the stiffness report read the stage's one
    table of the unworn set; a batch of them repeats it, bit for bit what the stiffness kernel
    gives for the batch (each sample's table depends on its own deviation alone)."""
    import taichi_wear.dynamics.simulate as sim
    from taichi_wear.dynamics.simulate import DynamicsProblem, min_stable_steps, mesh_tables, unworn_tables

    stage = Stage.build(load_gearset("chen2023"))
    calls = []
    real = sim.mesh_tables
    sim.mesh_tables = lambda *a, **kw: calls.append(1) or real(*a, **kw)
    try:  # the stability check and a dynamics problem of the unworn set: one table computed
        min_stable_steps(stage)
        DynamicsProblem(stage)
    finally:
        sim.mesh_tables = real
    assert len(calls) == 1
    assert unworn_tables(stage) is unworn_tables(stage)
    batch = mesh_tables(stage, batch=3)
    again = unworn_tables(stage, 3)
    np.testing.assert_array_equal(again.k_N_per_m, batch.k_N_per_m)
    np.testing.assert_array_equal(again.e_m, batch.e_m)
