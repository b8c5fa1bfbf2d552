"""Hostile inputs: each is refused with one line on stderr that names the offending key and
its value, exit code 2 and nothing written (or, for valid input, accepted), and the answers
that small or odd inputs give are the honest ones.  One test (or parametrized family) per
finding of the hostile-input corpus; most are refused by validation before any kernel
runs, and those that need a campaign run the small prior of tests/test_updating.py (the
kernels it compiles, nothing new)."""

import json
import shutil
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from taichi_wear.cli import app

from .test_campaign import FEW_STAGES_NOTE, SALTELLI, SMALL
from .test_updating import OBS, PRIOR, small_prior

runner = CliRunner()

BASE = SMALL.format(batch=2, sampling="lhs")
GEARSETS = Path(__file__).parent.parent / "taichi_wear" / "gearsets"
# what pydantic says in its own words; none of it may reach a user
PYDANTIC_PHRASES = ("Input should", "Input tag", "discriminator", "after validation", "instance of", "Value error",
                    "Field required", "Extra inputs")


def one_line(r) -> str:
    """The one ``error:`` line of a refused command (exit code 2), with no traceback."""
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.strip().splitlines() if ln.strip() and FEW_STAGES_NOTE not in ln]
    assert len(lines) == 1 and lines[0].startswith("error: "), r.output
    assert "Traceback" not in r.output
    return lines[0]


def refused_campaign(tmp_path, text: str, *words) -> str:
    """The campaign of spec ``text`` is refused in one line holding every one of ``words``
    (the key, the value, the reason), and nothing is written under its --out."""
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    out = tmp_path / "out"
    line = one_line(runner.invoke(app, ["campaign", str(spec), "--out", str(out)]))
    for w in words:
        assert w in line, (w, line)
    assert not any(p in line for p in PYDANTIC_PHRASES), line
    assert not out.exists()
    return line


def with_gearset(text: str, table: str) -> str:
    """The base spec with its ``[gearset]`` table replaced by ``table``."""
    assert '[gearset]\nname = "chen2023"\n' in text
    return text.replace('[gearset]\nname = "chen2023"\n', table)


# --- valid input refused: a list where the gear-set key is a list ---------------------------

def test_a_list_override_of_a_per_planet_key_is_accepted():
    """``overrides = {"errors.pin_tangential_m" = [...]}`` takes the list (one value per planet,
    ints and floats alike, as TOML writes them) through the whole check a campaign runs
    before any work (schema, gear set, stage build, drawn values)."""
    import tomllib

    from taichi_wear.campaign.plan import check_campaign
    from taichi_wear.campaign.spec import parse_spec

    for listed in ("[25e-6, 0.0, 0.0, 0.0]", "[25e-6, 0, 0, -1e-5]"):
        text = with_gearset(BASE, f'[gearset]\nname = "chen2023"\noverrides = {{"errors.pin_tangential_m" = {listed}}}\n')
        stage = check_campaign(parse_spec(tomllib.loads(text)))
        assert stage.gearset.errors.pin_tangential_m == [float(v) for v in tomllib.loads(f"v = {listed}")["v"]]


def test_a_list_override_of_the_wrong_length_says_the_length(tmp_path):
    text = with_gearset(BASE, '[gearset]\nname = "chen2023"\noverrides = {"errors.pin_tangential_m" = [25e-6, 0.0]}\n')
    refused_campaign(tmp_path, text, "error: gearset.overrides.errors.pin_tangential_m = [2.5e-05, 0.0]",
                     "has 2 values", "one per planet, 4")


# --- accepted although impossible: every observable has its physical range --------------------

@pytest.fixture(scope="module")
def prior(tmp_path_factory):
    """The small prior campaign of tests/test_updating.py (8 samples, lognormal k), no update."""
    return small_prior(tmp_path_factory.mktemp("bad"))


def observation(quantity: str, value: float, unit: str, std: float, cycles: float = 1e4, extra: str = "") -> str:
    return (f"{extra}[[observation]]\ncycles = {cycles!r}\nquantity = \"{quantity}\"\nvalue = {value!r}\n"
            f"unit = \"{unit}\"\nstd = {std!r}\n")


# the smallest refinement: were an input not refused, the update would end in seconds, not run 1000-sample rounds
SMALL_UPDATE = ["--min-ess", "10", "--particles", "16", "--max-rounds", "1"]


def refused_update(prior: Path, tmp_path, text: str, *words) -> str:
    """``update`` of the prior with observation file ``text`` is refused in one line holding
    ``words``; nothing is written (no --out, no posterior beside the prior)."""
    obs = tmp_path / "obs.toml"
    obs.write_text(text)
    out = tmp_path / "out"
    before = sorted(p.name for p in prior.parent.iterdir())
    line = one_line(runner.invoke(app, ["update", str(prior), str(obs), "--out", str(out), *SMALL_UPDATE]))
    for w in words:
        assert w in line, (w, line)
    assert not any(p in line for p in PYDANTIC_PHRASES), line
    assert not out.exists() and sorted(p.name for p in prior.parent.iterdir()) == before
    return line


IMPOSSIBLE = [  # (quantity, value, unit, why impossible)
    ("load_sharing_factor_sp", 0.5, "1", "K_gamma >= 1 by definition"),
    ("load_sharing_factor_rp", 4.5, "1", "K_gamma <= N = 4 (one planet carrying everything)"),
    ("wear_max_sun_m", -0.3, "um", "wear only removes material"),
    ("wear_max_planet_sun_side_m", 2.0, "mm", "a 2 mm wear depth destroys any tooth"),
    ("dte_sp_m_std", -1e-7, "m", "a standard deviation is >= 0"),
    ("dte_rp_h2_m", -1e-8, "m", "an amplitude is >= 0"),
    ("mesh_stiffness_sp_mean_N_per_m", 0.0, "N/m", "a pair in contact resists"),
    ("loaded_stiffness_rp_min_N_per_m", -5e8, "N/m", "a stiffness is > 0"),
    ("contact_loss_sp_fraction", 120.0, "%", "a share of the positions"),
    ("mesh_force_sp_N_mean", -100.0, "N", "a tooth pushes, never pulls"),
    ("load_sharing_dynamic_mean", 1.2, "1", "one planet's share of the total"),
    ("gear_ratio_mean", 0.5, "1", "omega_s / omega_c > 2 with a fixed ring"),
    ("sun_velocity_x_m_per_s_std", -0.01, "m/s", "a standard deviation is >= 0"),
    ("power_friction_W", -5.0, "W", "friction dissipates"),
]


@pytest.mark.parametrize("quantity,value,unit,why", IMPOSSIBLE, ids=[q for q, *_ in IMPOSSIBLE])
def test_impossible_observations_are_refused(prior, tmp_path, quantity, value, unit, why):
    # a 1 % error: every value above lies outside its range by far more than 5 of them
    refused_update(prior, tmp_path, observation(quantity, value, unit, std=abs(value) / 100 or 1e-3),
                   "error: observation.0.value", f"{quantity} of {value:g}", "lies outside")


def test_an_honest_noisy_reading_just_outside_the_range_is_accepted():
    """A measurement error can carry a reading past its quantity's physical bound (K_gamma of a
    symmetric set read as 0.99 +- 0.02, a wear depth of -0.05 +- 0.05 um): within 5 standard
    deviations it is data, beyond them a slip."""
    import tomllib

    from taichi_wear.errors import SpecError
    from taichi_wear.updating.observations import parse_observations

    quantities = ["load_sharing_factor_sp", "wear_max_sun_m"] + [f"mesh_force_sp_p{n}_N_mean" for n in range(4)]  # 4 planets
    for quantity, value, unit, std in (("load_sharing_factor_sp", 0.99, "1", 0.02), ("wear_max_sun_m", -0.05, "um", 0.05)):
        obs = parse_observations(tomllib.loads(observation(quantity, value, unit, std)), quantities, 1e5)
        assert obs.value_si[0] == pytest.approx(value * (1e-6 if unit == "um" else 1.0))
    with pytest.raises(SpecError, match="more than 5 standard deviations"):
        parse_observations(tomllib.loads(observation("load_sharing_factor_sp", 0.5, "1", 0.02)), quantities, 1e5)


def test_the_range_of_every_observable_admits_what_the_model_computes(prior):
    """Each stage column is matched by its own range (none falls back to the unit's generic
    magnitude) and every value the campaign computed lies in it: a range that refused the
    model's own output would refuse true observations."""
    from taichi_wear.updating.observations import MAGNITUDE, NOT_OBSERVABLE, n_planets_of, observable_range

    stages = pd.read_parquet(prior / "stages")
    n = n_planets_of(stages.columns)
    assert n == 4  # chen2023
    for col in sorted(set(stages.columns) - NOT_OBSERVABLE):
        rng = observable_range(col, n)
        generic = any(rng is m for m in MAGNITUDE.values())
        assert not generic, col
        values = stages[col].to_numpy(dtype=float)
        assert all(rng.ok(v) for v in values), (col, rng.describe(), values.min(), values.max())


# --- prior-data conflict ------------------------------------------------------------------------

def _truth(prior: Path) -> float:
    """The median sun wear at 1e4 cycles of the prior's samples [um]: an observation the prior expects."""
    return float(pd.read_parquet(prior / "samples.parquet")["wear_max_sun_m_at_10000"].median() * 1e6)


CONFLICTS = {
    # 3.9e-6 given in um: a value in m written with the unit "um" (the wear of 3.9 um read as
    # 3.9 pm); the posterior of k is pressed against the grid's lower edge (30 % of it beyond the
    # prior's 1e-6 quantile), the best fit 3.7 sigma off
    "unit slip": (dict(quantity="wear_max_sun_m", value=3.9e-6, unit="um", std=0.2), "below its prior's 1e-06"),
    # at 1 cycle every sample at every k predicts no wear: the likelihood is flat, the posterior
    # would be the prior (log evidence -175.6), and the best fit is 19.5 sigma off
    "cycles = 1": (dict(quantity="wear_max_sun_m", value=3.9, unit="um", std=0.2, cycles=1.0), "chi^2 = 380"),
    # alive at 3e4 cycles needs k 5.6 sigma below the prior's median
    "alive far too long": (dict(quantity="wear_max_sun_m", value=1.0, unit="um", std=0.05,
                                extra="alive_at_cycles = 3e4\n"), "below its prior's 1e-06"),
}


@pytest.mark.parametrize("case", list(CONFLICTS))
def test_a_prior_data_conflict_is_refused(prior, tmp_path, case):
    kw, words = CONFLICTS[case]
    refused_update(prior, tmp_path, observation(**kw), "error: observations = ", "prior-data conflict", words)


def test_an_observation_the_prior_expects_is_no_conflict(prior):
    """The criterion is not always on: the median wear of the prior's own samples, and one 2.2
    sigma below the median k (alive at 1.5e4), pass it."""
    from taichi_wear.campaign.analyze import load_result_set
    from taichi_wear.campaign.design import independent_draws
    from taichi_wear.campaign.spec import parse_spec
    from taichi_wear.updating.observations import parse_observations
    from taichi_wear.updating.run import k_integration, particles_from, prior_data_conflict

    samples, stages, manifest = load_result_set(prior)
    spec = parse_spec(manifest["spec_resolved"])
    for alive in (None, 1.5e4):
        data = {"observation": [{"cycles": 1e4, "quantity": "wear_max_sun_m", "value": 1.0 if alive else _truth(prior),
                                 "unit": "um", "std": 0.05}]}
        if alive:
            data["alive_at_cycles"] = alive
        obs = parse_observations(data, stages.columns, spec.life.cycle_limit)
        kint = k_integration(spec, stages, manifest)
        indep = independent_draws(samples, spec).sort_values("sample_id").reset_index(drop=True)
        particles = particles_from(indep, stages, obs, list(spec.inputs), "prior", kint)
        assert prior_data_conflict(particles, obs, kint) is None


# --- an interval that is wrong: no lower end the samples can give ---------------------------------

def test_a_b_life_the_samples_cannot_bound_from_below_says_so():
    """16 equally weighted remaining lives (n_eff 16 < 24 = z^2 (1 - p) / p): the B10's lower
    end is unknown below the smallest life, not 0; the text says "< smallest".  With 400 the
    same lives (n_eff 400) bound it, at the order statistic.  Kaplan-Meier of 8 lives: the
    exact band before the first failure reaches 0.69 < 0.9, so its B10 and B1 are open below
    the first failure too, while its B50 (0.69 > 0.5) is bounded."""
    from taichi_wear.campaign import life as lifelib
    from taichi_wear.updating import likelihood as lk
    from taichi_wear.updating.report import summary_lines

    life = 1e4 + np.linspace(1.89e4, 4e4, 16)  # remaining lives 1.89e4 ... 4e4 after 1e4
    r = lk.remaining_life(life, np.zeros(16, bool), np.full(16, 1 / 16), 1e4, 1e6, 1 / 90000, 16.0)
    assert r["B10"]["ci"][0] is None and r["B10"]["ci_open_below"] == pytest.approx(1.89e4)
    assert r["B10"]["ci"][1] is not None and r["B50"]["ci"][0] is not None and r["B50"]["ci_open_below"] is None
    m = {"name": "p", "observations": [{}], "effective_sample_size": 16, "particles": 16, "steps": [], "inputs": {},
         "alive_at_cycles": 1e4, "remaining_life": {"prior": r, "posterior": r}}
    assert "B10 " in summary_lines(m)[1] and " [< 1.89e+04, " in summary_lines(m)[1].split("B10 ")[1]
    many = lk.remaining_life(np.repeat(life, 25), np.zeros(400, bool), np.full(400, 1 / 400), 1e4, 1e6, 1 / 90000, 400.0)
    assert many["B10"]["ci"][0] >= 1.89e4 and many["B10"]["ci_open_below"] is None
    km = lifelib.life_analysis(np.linspace(1.89e4, 4e4, 8), np.zeros(8, bool))["kaplan_meier"]
    for b in ("B1", "B10"):
        assert km[b]["ci"][0] is None and km[b]["ci_open_below"] == pytest.approx(1.89e4), km[b]
    assert km["B50"]["ci"][0] is not None and km["B50"]["ci_open_below"] is None


# --- raw library warnings ---------------------------------------------------------------------------

def test_analyze_of_a_saltelli_set_shows_no_library_warning(tmp_path):
    """A Saltelli campaign (the campaign tests' 8 samples): ln Lambda does not change with k at
    all (AB_k rows share A's history), so its bootstrap for k was degenerate and scipy warned
    twice on stderr.  Now any warning fails the analysis here, k's index is exact and
    friction's has an interval."""
    spec = tmp_path / "s.toml"
    spec.write_text(SALTELLI.format(batch=8))
    out = tmp_path / "out"
    assert runner.invoke(app, ["campaign", str(spec), "--out", str(out)]).exit_code == 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a raw warning raises, and the command fails
        r = runner.invoke(app, ["analyze", str(out / "small"), "--json", "--no-plots"])
    assert r.exit_code == 0, r.output
    assert "Warning" not in r.stderr, r.stderr
    sob = json.loads(r.stdout)["sensitivity"]["sobol"]
    k_free = sob["k_free_life"]
    assert k_free["first_order_ci"][0][0] == k_free["first_order_ci"][0][1] == k_free["first_order"][0]  # exact
    assert all(v is not None for v in k_free["first_order_ci"][1])


def test_a_huge_lognormal_sigma_is_refused_in_one_line(tmp_path):
    """sigma = 1e300 overflowed exp() in a drawn value (a warning and a drawn inf named
    instead of the key); sigma has a range of its own."""
    text = BASE.replace('distribution = "uniform"\nlow = 0.1\nhigh = 0.2',
                        'distribution = "lognormal"\nmedian = 0.15\nsigma = 1e300')
    refused_campaign(tmp_path, text, "error: inputs.friction_coefficient.sigma = 1e+300", "outside (0, 5]")


def test_a_normal_std_wider_than_the_physical_range_is_refused(tmp_path):
    text = BASE.replace('distribution = "uniform"\nlow = 0.1\nhigh = 0.2',
                        'distribution = "normal"\nmean = 0.15\nstd = 1e300')
    refused_campaign(tmp_path, text, "error: inputs.friction_coefficient.std = 1e+300", "wider than the whole")


# --- the prior is locked while update reads it ---------------------------------------------------

@pytest.fixture
def prior_copy(prior, tmp_path):
    """A copy of the prior result set (its own lock file beside it), for tests that replace it."""
    root = tmp_path / "results"
    shutil.copytree(prior, root / "prior")
    return root / "prior"


def test_campaign_overwrite_of_a_prior_being_read_is_refused(prior_copy, tmp_path):
    """While an update holds its prior, ``campaign --overwrite`` (and --resume) of the prior
    is refused in one line and the prior is untouched; once the update is over it runs, and
    ``analyze`` of the posterior then says that its prior was replaced."""
    from taichi_wear.updating.run import open_update
    from taichi_wear.updating.settings import SMCSettings

    obs = tmp_path / "obs.toml"
    obs.write_text(OBS.format(value=_truth(prior_copy)))
    spec = tmp_path / "prior.toml"
    spec.write_text(PRIOR.replace("seed = 5", "seed = 6"))  # another campaign of the same name
    campaign = ["campaign", str(spec), "--out", str(prior_copy.parent)]
    before = (prior_copy / "manifest.json").read_bytes()
    with open_update(prior_copy, obs, settings=SMCSettings(min_ess=10, particles=16, max_rounds=1, seed=3)) as up:
        for flag in ("--overwrite", "--resume"):
            line = one_line(runner.invoke(app, campaign + [flag]))
            assert "a taichi-wear update is reading this result set as its prior" in line, line
        assert (prior_copy / "manifest.json").read_bytes() == before
        posterior = Path(up.execute()["directory"])
    r = runner.invoke(app, campaign + ["--overwrite"])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["analyze", str(posterior), "--no-plots"])
    assert r.exit_code == 0, r.output
    warned = [ln for ln in r.stderr.splitlines() if ln.startswith("warning: ") and FEW_STAGES_NOTE not in ln]
    assert len(warned) == 1 and str(prior_copy) in warned[0] and "was replaced" in warned[0], r.stderr
    assert "was replaced" in (posterior / "analysis.md").read_text()
    # the prior unchanged: analyze of the same posterior says nothing of it (the check can be passed)
    m = json.loads((posterior / "manifest.json").read_text())
    m["prior"]["spec_hash"] = json.loads((prior_copy / "manifest.json").read_text())["spec_hash"]
    (posterior / "manifest.json").write_text(json.dumps(m))
    r = runner.invoke(app, ["analyze", str(posterior), "--no-plots"])
    assert r.exit_code == 0 and "warning: " not in r.stderr, r.stderr


@pytest.mark.parametrize("where", ["inside", "holding"])
def test_update_out_inside_the_prior_is_refused(prior, tmp_path, where):
    """--out inside the prior's folder (its posterior among the prior's files), or a posterior
    folder that would hold the prior (--overwrite would delete it), is refused and nothing
    is written."""
    obs = tmp_path / "obs.toml"
    obs.write_text(OBS.format(value=_truth(prior)))
    before = sorted(str(p.relative_to(prior)) for p in prior.rglob("*"))
    if where == "inside":
        args, words = ["--out", str(prior / "posteriors")], ("error: --out = ", "inside the prior result set")
    else:
        args, words = ["--out", str(prior.parent.parent), "--name", prior.parent.name], ("error: name = ",
                                                                                           "would hold the prior")
    line = one_line(runner.invoke(app, ["update", str(prior), str(obs), *args, *SMALL_UPDATE]))
    assert all(w in line for w in words), line
    assert sorted(str(p.relative_to(prior)) for p in prior.rglob("*")) == before


# --- messages that name the wrong thing -----------------------------------------------------------

def _gearset_file(tmp_path, text: str) -> Path:
    p = tmp_path / "mine.toml"
    p.write_text(text)
    return p


CHEN = (GEARSETS / "chen2023.toml").read_text()
MESSAGES = {
    # a gear-set file's error names the file and its key, not gearset.overrides
    "gear-set file": (lambda d: with_gearset(BASE, f'[gearset]\nname = "{_gearset_file(d, CHEN.replace("teeth = 25", "teeth = -25"))}"\n'),
                      ["mine.toml: sun.teeth = -25", "gear-set file"], ["overrides"]),
    "empty gear-set file": (lambda d: with_gearset(BASE, f'[gearset]\nname = "{_gearset_file(d, "")}"\n'),
                            ["error: gearset.name = ", "mine.toml", "empty"], ["None"]),
    "planet that is not there": (lambda d: BASE + '[inputs.pin_tangential_p9_m]\ndistribution = "uniform"\nlow = 0.0\nhigh = 1e-5\n',
                                 ["error: inputs.pin_tangential_p9_m: no planet 9", "has 4 planets"], ["cannot be sampled"]),
    "p4 on 4 planets": (lambda d: BASE + '[inputs.pin_radial_p4_m]\ndistribution = "uniform"\nlow = 0.0\nhigh = 1e-5\n',
                        ["error: inputs.pin_radial_p4_m: no planet 4", "pin_radial_p3_m"], ["'uniform'"]),
    "unquoted dotted override": (lambda d: with_gearset(BASE, '[gearset]\nname = "chen2023"\n[gearset.overrides]\n'
                                                          'errors.pin_tangential_m = [1e-5, 0.0, 0.0, 0.0]\n'),
                                 ["gearset.overrides.errors.pin_tangential_m", 'quote it: "errors.pin_tangential_m" = '],
                                 []),
    "unknown distribution": (lambda d: BASE.replace('distribution = "uniform"', 'distribution = "beta"'),
                             ["error: inputs.friction_coefficient.distribution = 'beta': unknown distribution"], []),
    "no distribution": (lambda d: BASE.replace('distribution = "uniform"\n', ""),
                        ["error: inputs.friction_coefficient.distribution: missing required key", "'uniform'"], []),
    "a section that is not a table": (lambda d: with_gearset(BASE, '[gearset]\nname = "chen2023"\noverrides = {"errors" = "x"}\n'),
                                      ["error: gearset.overrides.errors = 'x': must be a table"], []),
    "an empty list": (lambda d: BASE.replace("values = [2.74e-15, 1.67e-15, 1.19e-15]", "values = []"),
                      ["error: inputs.wear_coefficient_m2_per_N.values = []: needs at least 1 entry"], []),
    "a quoted number": (lambda d: BASE.replace("samples = 6", 'samples = "6"'),
                        ["error: samples = '6': must be a whole number"], []),
}


@pytest.mark.parametrize("case", list(MESSAGES))
def test_messages_name_the_right_thing_in_plain_words(tmp_path, case):
    make, present, absent = MESSAGES[case]
    line = refused_campaign(tmp_path, make(tmp_path), *present)
    assert not any(a in line for a in absent), line


# --- silent choices -------------------------------------------------------------------------------

def test_duplicate_observations_are_refused_naming_both(prior, tmp_path):
    value = _truth(prior)
    text = (observation("wear_max_sun_m", value, "um", 0.05, cycles=5e3)
            + observation("wear_max_sun_m", value, "um", 0.05, cycles=1e4)
            + observation("wear_max_sun_m", value * 1.01, "um", 0.05, cycles=10000.0))
    refused_update(prior, tmp_path, text, "error: observation.2: observes wear_max_sun_m at 10000 cycles",
                   "as observation.1 does")


def test_a_wear_limit_reached_in_few_stages_is_noted_and_run(tmp_path):
    """A life reached in fewer stage increments than the convergence study's (8 um in 5.3 dry
    stages of 1.5 um) is not converged at the defaults (docs/model.md section 10): the campaign
    says so in one warning line naming the limit and the command that checks it, and runs; the
    default campaign's own limit gives no such note."""
    import tomllib

    from taichi_wear.campaign.plan import check_campaign
    from taichi_wear.campaign.spec import parse_spec
    from taichi_wear.errors import InputWarning

    default = (Path(__file__).parent.parent / "campaigns" / "table3.toml").read_text()
    with warnings.catch_warnings():
        warnings.simplefilter("error", InputWarning)
        check_campaign(parse_spec(tomllib.loads(default)))  # 8 um in 1.5 um stages: no note
    short = default.replace("wear_limit_m = 8e-6", "wear_limit_m = 3e-6")
    with pytest.warns(InputWarning, match=r"life\.wear_limit_m = 3e-06 m is reached in about 2\.0 stage increments "
                                          r"of 1\.5e-06 m.*converge --wear-limit 3e-06"):
        check_campaign(parse_spec(tomllib.loads(short)))
    # the sun's own limit, the least of those given, is the one named
    sun = short.replace("wear_limit_m = 3e-6", "wear_limit_m = 8e-6\nwear_limit_sun_m = 4e-6")
    with pytest.warns(InputWarning, match=r"life\.wear_limit_sun_m = 4e-06 m"):
        check_campaign(parse_spec(tomllib.loads(sun)))


def test_a_per_sample_pin_input_warns_that_it_replaces_the_gear_sets(tmp_path):
    """The gear-set file gives planet 0 a pin error and the spec samples it: one warning line
    names both.  (The campaign is stopped after its checks by an existing folder of its name,
    so that no kernel runs; the refusal is the second line.)"""
    gs = _gearset_file(tmp_path, CHEN + "\n[errors]\npin_tangential_m = [2.5e-05, 0.0, 0.0, 0.0]\n")
    text = (with_gearset(BASE, f'[gearset]\nname = "{gs}"\n')
            + '[inputs.pin_tangential_p0_m]\ndistribution = "uniform"\nlow = -1e-5\nhigh = 1e-5\n')
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    (tmp_path / "out" / "small").mkdir(parents=True)
    (tmp_path / "out" / "small" / "keep.txt").write_text("x")
    r = runner.invoke(app, ["campaign", str(spec), "--out", str(tmp_path / "out")])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and FEW_STAGES_NOTE not in ln]
    assert r.exit_code == 2 and len(lines) == 2 and lines[1].startswith("error: "), r.stderr
    assert lines[0] == (f"warning: inputs.pin_tangential_p0_m replaces gear-set file {gs}: "
                        "errors.pin_tangential_m[0] = 2.5e-05 m (planet 0) in every sample")
    import tomllib

    from taichi_wear.campaign.plan import check_campaign
    from taichi_wear.campaign.spec import parse_spec
    from taichi_wear.errors import InputWarning

    with pytest.warns(InputWarning):  # the library's own warning, for callers other than the CLI
        check_campaign(parse_spec(tomllib.loads(text)))


def test_a_refinement_of_the_convergence_study_out_of_range_is_refused_before_any_run(tmp_path):
    """converge refines each setting of its base (x2, and x4 for the reference): the refined
    settings are checked against their ranges before the first run, one line naming the
    setting; at the defaults the reference (3201 flank points, 2048 steps) is in range."""
    from taichi_wear.coupled.convergence import reference_settings, refinements
    from taichi_wear.coupled.settings import WearSettings

    ref = reference_settings(WearSettings())
    assert ref.n_profile == 3201 and ref.steps_per_period == 2048 and ref.settle_steps_per_period == 1024
    assert len(refinements(WearSettings())) == 7
    line = one_line(runner.invoke(app, ["converge", "--steps", "8192", "--json"]))
    assert "steps_per_period = 16384" in line and "refinement" in line, line
    r = runner.invoke(app, ["converge", "--wear-limit", "2e-3", "--json"])  # the study's own wear limit, ranged
    assert r.exit_code == 2 and "--wear-limit" in one_line(r), r.output


def test_a_derived_k_free_horizon_out_of_range_is_refused_before_anything_is_written(tmp_path):
    """The k-free horizon a campaign derives (cycle limit x the largest wear coefficient it
    draws) is checked when the campaign opens: one line naming life.cycle_limit, exit 2, no
    result set."""
    spec = tmp_path / "far.toml"
    spec.write_text('name = "far"\nsamples = 4\nseed = 1\n[inputs.wear_coefficient_m2_per_N]\n'
                    'distribution = "uniform"\nlow = 1e-13\nhigh = 1e-12\n[life]\nwear_limit_m = 8e-6\n'
                    'cycle_limit = 1e11\n')
    line = one_line(runner.invoke(app, ["campaign", str(spec), "--out", str(tmp_path / "out")]))
    assert "life.cycle_limit" in line and "k-free horizon" in line, line
    assert not (tmp_path / "out" / "far").exists()
