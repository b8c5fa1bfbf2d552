"""Gear-set specs: built-in set, overrides, and rejection of what cannot be built."""

import json
import math

import pytest
from typer.testing import CliRunner

from taichi_wear.stage import Stage
from taichi_wear.cli import app
from taichi_wear.errors import SpecError
from taichi_wear.gearset import builtin_gearsets, load_gearset

runner = CliRunner()


def test_builtin_and_override():
    assert "chen2023" in builtin_gearsets()
    gs = load_gearset("chen2023", ["face_width_m=0.025", "operating.input_torque_Nm=150"])
    assert gs.face_width_m == 0.025 and gs.operating.input_torque_Nm == 150


def test_lumped_parameters_accepted(tmp_path):
    p = tmp_path / "lumped.toml"
    p.write_text("""
kind = "lumped"
name = "toy"
n_planets = 3
pressure_angle_deg = 20.0
base_radius_sun_m = 0.02
base_radius_planet_m = 0.02
base_radius_ring_m = 0.06
carrier_radius_m = 0.04
mesh_stiffness_sp_N_per_m = 5e8
mesh_stiffness_rp_N_per_m = 5e8
[operating]
input_torque_Nm = 10.0
input_speed_rpm = 1000.0
[sun]
mass_kg = 0.4
inertia_kg_m2 = 1e-4
[planet]
mass_kg = 0.6
inertia_kg_m2 = 2e-4
[ring]
mass_kg = 2.0
inertia_kg_m2 = 1e-2
""")
    gs = load_gearset(str(p))
    assert gs.kind == "lumped" and gs.mesh_stiffness_sp_N_per_m == 5e8


BAD = [
    ("module_m=-0.002", "module_m"),
    ("sun.teeth=0", "sun.teeth"),
    ("face_width_m=0", "face_width_m"),
    ("ring.teeth=88", "ring.teeth"),              # z_r != z_s + 2 z_p
    ("n_planets=5", "n_planets"),                 # (25 + 87) / 5 not whole
    ("addendum_coefficient=0.3", "addendum_coefficient"),  # contact ratio < 1
    ("sun.teeth='25'", "sun.teeth"),             # wrong type
    ("sun.colour=1", "sun.colour"),               # unknown key
    ("material.poisson_ratio=0.7", "material.poisson_ratio"),
    ("sun.bore_radius_m=0.03", "sun.bore_radius_m"),  # bore beyond root circle
]


@pytest.mark.parametrize("override,key", BAD)
def test_bad_sets_rejected(override, key):
    """Refused by the schema (load_gearset) or by the physics check of the stage build."""
    with pytest.raises(SpecError) as exc:
        Stage.build(load_gearset("chen2023", [override]))
    assert exc.value.key == key


def test_undercut_and_tip_interference():
    # 14 sun teeth < 17.1 for alpha = 20 deg (undercut)
    with pytest.raises(SpecError, match="undercut"):
        Stage.build(load_gearset("chen2023", ["sun.teeth=14", "ring.teeth=76", "n_planets=3"]))
    # a large ring with a long addendum: the ring tip passes the planet's base tangency
    with pytest.raises(SpecError, match="interference"):
        Stage.build(load_gearset("chen2023", ["sun.teeth=60", "planet.teeth=22", "ring.teeth=104",
                                              "addendum_coefficient=1.2"]))


def test_cli_rejects_with_exit_2_and_writes_nothing(tmp_path):
    out = tmp_path / "curves.parquet"
    r = runner.invoke(app, ["stiffness", "--set", "sun.teeth=-1", "--out", str(out)])
    assert r.exit_code == 2
    assert "sun.teeth" in r.output and "-1" in r.output
    assert len([ln for ln in r.output.strip().splitlines() if ln.startswith("error")]) == 1
    assert not out.exists() and list(tmp_path.iterdir()) == []
    r = runner.invoke(app, ["stiffness", "--gearset", str(tmp_path / "nope.toml")])
    assert r.exit_code == 2 and "gearset" in r.output


def test_cli_json_and_outputs(tmp_path):
    out, png = tmp_path / "c.parquet", tmp_path / "c.png"
    r = runner.invoke(app, ["stiffness", "--json", "--positions", "40", "--out", str(out), "--plot", str(png)])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    for key in ("mesh_stiffness_sp_N_per_m", "mesh_stiffness_rp_N_per_m"):
        assert d[key]["min"] <= d[key]["mean"] <= d[key]["max"]
    assert d["contact_ratio_sp"] == pytest.approx(1.6362, rel=1e-4)
    assert d["pair_stiffness_pitch_sp_N_per_m"] > 0 and d["pair_stiffness_pitch_rp_N_per_m"] > 0
    import pandas as pd
    import pyarrow.parquet as pq

    df = pd.read_parquet(out)
    assert set(df["mesh"]) == {"sp", "rp"} and len(df) == 80
    assert b"gearset" in pq.read_schema(out).metadata
    assert png.stat().st_size > 1000


def test_every_command_documented_with_help():
    from pathlib import Path

    readme = (Path(__file__).parent.parent / "README.md").read_text()
    names = [c.name or c.callback.__name__ for c in app.registered_commands]
    assert {"campaign", "analyze", "stiffness", "modes", "dynamics", "bench", "simulate", "reproduce"} <= set(names)
    for name in names:
        assert f"taichi-wear {name}" in readme, name
        r = runner.invoke(app, [name, "--help"])
        assert r.exit_code == 0 and "Example:" in r.output, name


def test_lecad_kos_stage_reproduces_its_source():
    """The built-in profile-shifted stage (taichi_wear/gearsets/lecad_kos.toml) against the
    pg listing it comes from: transmission ratio 6.14286, centre distance 56.8 mm, tip
    diameters 41.7008 / 78.8170 / 185.4992 mm.  The listing prints x to 4 decimals, which
    fixes the sun and planet tips to +-2 m x 5e-5 = 0.0002 mm (we hold 0.0003); its ring tip
    lies 0.0008 mm inside the basic-rack value for its printed x_r = 0.0000 (a tip
    alteration it does not print), so the ring is held to 0.001 mm."""
    from taichi_wear.geometry import PlanetaryGeometry

    gs = load_gearset("lecad_kos")
    geo = PlanetaryGeometry.from_gearset(gs)
    assert geo.gear_ratio == pytest.approx(6.14286, abs=5e-6)
    assert geo.centre_distance_m * 1e3 == pytest.approx(56.8, abs=5e-2)
    assert 2e3 * geo.sun.tip_radius_m == pytest.approx(41.7008, abs=3e-4)
    assert 2e3 * geo.planet.tip_radius_m == pytest.approx(78.8170, abs=3e-4)
    assert 2e3 * geo.ring.tip_radius_m == pytest.approx(185.4992, abs=1e-3)
    # z_r = z_s + 2 z_p + 1: the meshes run at different operating pressure angles
    assert gs.ring.teeth == gs.sun.teeth + 2 * gs.planet.teeth + 1
    assert geo.sp.pressure_angle_rad > math.radians(20) > geo.rp.pressure_angle_rad
    assert geo.sp.contact_ratio > 1.2 and geo.rp.contact_ratio > 1.2
