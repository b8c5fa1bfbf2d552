"""Does wear even out the planets' load sharing?  (docs/model.md section 13)

One coupled run per case: a representative tangential pin-position error on planet 0 of a
3- and a 4-planet set, each with a fixed and a floating sun (``bearings.sun_N_per_m = 0``),
each planet wearing on its own; the mesh load factor K_gamma = N max F_n / sum F_n of the
sun-planet meshes at every stage, and each planet's wear.

    taichi-wear planet-sharing --out results/planet_sharing
"""

from __future__ import annotations

import numpy as np

from ..gearset import load_gearset
from ..stage import SampleInputs, Stage
from .history import stages_frame
from .loop import run_coupled
from .settings import WearSettings

# planet 0 is 20 um behind its position (against the carrier's turn), so it takes more load: a
# pin-hole position error at the middle of the 5-50 um range of carrier tolerances
# (taichi_wear.limits.PIN_ERROR_M)
PIN_ERROR_M = -20e-6
# sun, planet and ring teeth of chen2023's stage with N planets: (z_s + z_r) / N whole spaces
# them equally (Parker & Lin 2004), z_r = z_s + 2 z_p, room between the planets' tips;
# chen2023's own 25/31/87 allows only 4
TEETH = {3: (27, 30, 87), 4: (25, 31, 87), 5: (35, 25, 85)}
FLOATING = ["bearings.sun_N_per_m=0.0"]


def planets_overrides(n_planets: int) -> list[str]:
    """Gear-set overrides of chen2023 for ``n_planets`` planets (:data:`TEETH`)."""
    zs, zp, zr = TEETH[n_planets]
    return [f"n_planets={n_planets}", f"sun.teeth={zs}", f"planet.teeth={zp}", f"ring.teeth={zr}"]


CASES = {
    "4 planets, fixed sun": [],
    "4 planets, floating sun": FLOATING,
    "3 planets, fixed sun": planets_overrides(3),
    "3 planets, floating sun": planets_overrides(3) + FLOATING,
}


def static_load_factor(stage: Stage, pin_tangential_m) -> float:
    """K_gamma of the sun-planet meshes in the static state (mean mesh stiffnesses, unworn)
    with tangential pin errors ``pin_tangential_m`` [N] (m) at the gear set's torque."""
    from ..dynamics.simulate import DynamicsProblem, unworn_tables
    from ..layouts import Excitation

    N = stage.n_planets
    e = np.asarray(pin_tangential_m, dtype=float)[None]
    prob = DynamicsProblem(stage, unworn_tables(stage), SampleInputs.from_gearset(
        stage.gearset, 1, pin_tangential_m=e, pin_radial_m=np.zeros_like(e)))
    J = prob.model.full_rows(prob.model.mesh_rows()[0])
    F = (prob.k_mesh * (prob.static_state() @ J.T + prob.excitation_m[:, :, Excitation.CONST] - prob.e_mesh))[0, :N]
    return float(N * F.max() / F.sum())


def static_table(errors_m=(10e-6, 25e-6, 50e-6)) -> list[dict]:
    """K_gamma of one planet behind its position by each error, N = 3, 4, 5, fixed and
    floating sun (docs/model.md section 13's table)."""
    rows = []
    for N in TEETH:
        for floating in (False, True):
            stage = Stage.build(load_gearset("chen2023", planets_overrides(N) + (FLOATING if floating else [])))
            for e in errors_m:
                pins = np.zeros(N)
                pins[0] = -e
                rows.append({"planets": N, "floating_sun": floating, "pin_error_m": e,
                             "k_gamma": static_load_factor(stage, pins)})
    return rows


def run_study(settings: WearSettings | None = None, pin_error_m: float = PIN_ERROR_M,
              wear_coefficient_m2_per_N: float = 2e-15, friction_coefficient: float = 0.15, cases=None) -> dict:
    """{case: stages frame} of the four cases (or those named in ``cases``; one sample each) at
    ``settings`` (default: the coupled loop's converged defaults to an 8 um wear limit or 8e4
    cycles)."""
    settings = settings or WearSettings(cycle_limit=8e4, wear_limit_m=8e-6)
    out = {}
    for case, overrides in CASES.items():
        if cases is not None and case not in cases:
            continue
        stage = Stage.build(load_gearset("chen2023", overrides))
        N = stage.n_planets
        pins = np.zeros((1, N))
        pins[0, 0] = pin_error_m
        inputs = SampleInputs.from_gearset(stage.gearset, 1, wear_coefficient_m2_per_N=wear_coefficient_m2_per_N,
                                           friction_coefficient=friction_coefficient, pin_tangential_m=pins,
                                           pin_radial_m=np.zeros((1, N)))
        h = run_coupled(stage, inputs, settings)
        st = stages_frame(h)
        st["case"] = case
        out[case] = {"stages": st, "life_cycles": float(h.life_cycles[0]), "failure_mode": str(h.failure_mode[0]),
                     "pin_error_m": pin_error_m}
    return out


def summary(study: dict) -> dict:
    """K_gamma at the start and at the end of each case, and its trend."""
    rows = {}
    for case, r in study.items():
        st = r["stages"]
        kg = st["load_sharing_factor_sp"].to_numpy()
        rows[case] = {"k_gamma_start": float(kg[0]), "k_gamma_end": float(kg[-1]),
                      "k_gamma_change": float(kg[-1] - kg[0]), "end_cycles": float(st["cycles"].iloc[-1]),
                      "life_cycles": r["life_cycles"], "failure_mode": r["failure_mode"]}
    return rows


def report(study: dict, out_dir) -> list:
    """``planet_sharing.json``, ``planet_sharing.md`` and ``planet_sharing.png`` in ``out_dir``."""
    import json
    from pathlib import Path

    import pandas as pd

    from ..io import atomic_path, json_safe, save_figures
    from .report import plot_load_sharing

    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    s = summary(study)
    pin = next(iter(study.values()))["pin_error_m"]
    table = static_table()
    with atomic_path(d / "planet_sharing.json") as tmp:
        tmp.write_text(json.dumps(json_safe({"pin_error_m": pin, "cases": s, "static": table}), indent=2))
    lines = ["# Planet load sharing as the flanks wear", "",
             f"Tangential pin error {pin * 1e6:g} um on planet 0; K_gamma = N max F_n / sum F_n "
             "(sun-planet meshes, mean forces over the recorded period).", "",
             "| case | K_gamma at start | at end | change | end [rev] | life [rev] | failure |", "|---|---|---|---|---|---|---|"]
    for case, r in s.items():
        lines.append(f"| {case} | {r['k_gamma_start']:.4f} | {r['k_gamma_end']:.4f} | {r['k_gamma_change']:+.4f} | "
                     f"{r['end_cycles']:.0f} | {r['life_cycles']:.0f} | {r['failure_mode'] or 'censored'} |")
    lines += ["", "Static K_gamma, one planet behind its position, unworn:", "",
              "| planets | sun | pin error [um] | K_gamma |", "|---|---|---|---|"]
    lines += [f"| {r['planets']} | {'floating' if r['floating_sun'] else 'fixed'} | {r['pin_error_m'] * 1e6:g} | "
              f"{r['k_gamma']:.3f} |" for r in table]
    with atomic_path(d / "planet_sharing.md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    frame = pd.concat([r["stages"] for r in study.values()], ignore_index=True)
    return [d / "planet_sharing.json", d / "planet_sharing.md"] + save_figures(
        {"planet_sharing.png": plot_load_sharing(frame, label="case")}, d)
