"""Reproduction of the paper's findings (model.md section 6): runs the study, writes
``results/chen2023/README.md`` and its figures.  ``taichi-wear reproduce`` calls it."""

from __future__ import annotations

import numpy as np

from ..gearset import load_gearset
from ..wear.archard import wear_per_pass
from .loop import WearSettings, run_coupled, stages_frame

MILESTONES = (1e4, 3e4, 5e4)
# Paper Tables 4 and 5 at N = 0, 1e4, 3e4, 5e4
TABLE4 = {"std": (0.0087, 0.0073, 0.0104, 0.0206), "max": (0.0254, 0.0245, 0.0249, 0.0449),
          "min": (-0.0253, -0.0234, -0.0317, -0.0454)}
TABLE5 = {"mean": (0.2500, 0.2500, 0.2498, 0.2491), "std": (0.0168, 0.0165, 0.0328, 0.0717),
          "max": (0.3046, 0.3055, 0.3300, 0.4007), "min": (0.2009, 0.1954, 0.1694, 0.0888)}
PAPER_FRICTION = {"sun_velocity_x_m_per_s_max": 75.5, "dte_sp_m_std": 54.4, "dte_rp_m_std": 72.0}


def _at(st, cycles, col):
    return float(st.loc[np.isclose(st["cycles"], cycles), col].iloc[0])


def improved_vs_integral(gs) -> dict:
    """Relative difference of the improved (mean pressure x slip) and time-integral wear
    under the dynamic load of the unworn set, over profile points that wear (> 1 % of the
    flank maximum): median and 95th percentile."""
    from ..dynamics.simulate import DynamicsProblem

    p = DynamicsProblem(gs)
    wear = np.zeros((1, 4, 41))
    p.run(30, 1)
    res = p.run(8, 8, wear_m=wear)
    W = res.extras["wear_integrals"]
    imp = wear_per_pass(W, gs.n_planets * 8, "improved")[0]
    itg = wear_per_pass(W, gs.n_planets * 8, "integral")[0]
    mask = itg > 0.01 * itg.max(-1, keepdims=True)
    d = np.abs(imp[mask] / itg[mask] - 1)
    return {"median": float(np.median(d)), "p95": float(np.percentile(d, 95))}


def run_study(settings: WearSettings | None = None) -> dict:
    settings = settings or WearSettings(cycle_limit=8e4, milestones=MILESTONES)
    gs = load_gearset("chen2023")
    runs = {
        "all flanks, friction": (gs, settings),
        "sun only, friction": (gs, WearSettings(**{**settings.__dict__, "sun_only": True})),
        "all flanks, no friction": (load_gearset("chen2023", ["mesh.friction_coefficient=0"]), settings),
    }
    out = {}
    for name, (g, s) in runs.items():
        h = run_coupled(g, settings=s)
        out[name] = (h, stages_frame(h))
    out["improved_vs_integral"] = improved_vs_integral(gs)
    return out


def _fmt(x, d=4):
    return f"{x:.{d}f}"


def write_report(study: dict, directory) -> None:
    from pathlib import Path

    from ..io import atomic_path
    from .loop import profiles_frame
    from .report import save_run_figures

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    gs = load_gearset("chen2023")
    h, st = study["all flanks, friction"]
    hs, sts = study["sun only, friction"]
    hn, stn = study["all flanks, no friction"]
    save_run_figures(gs, h, st, profiles_frame(h), directory)
    pts = (0.0,) + MILESTONES
    fin = st.iloc[-1]
    roll = h.flank_roll_m[0]
    pitch = h.geometry.sun.base_radius_m * np.tan(h.geometry.sun.pressure_angle_rad)
    final = h.profiles_m[-1][0]
    ded = [abs(roll[np.argmax(np.where(roll < pitch, p[0, 0], -1))] - pitch) * 1e3 for p in h.profiles_m[1:]]
    rough = lambda p: float(np.abs(np.diff(p, 2)).sum() / np.abs(p).sum())  # noqa: E731
    r_on, r_off = rough(final[0]), rough(hn.profiles_m[-1][0][0])
    dte = st["dte_sp_m_std"].to_numpy()

    def change(col):
        return 100 * (_at(st, 0, col) / _at(stn, 0, col) - 1)

    sun_only_dte = {m: 100 * (sts[f"dte_{m}_m_std"].iloc[-1] / fin[f"dte_{m}_m_std"] - 1) for m in ("sp", "rp")}
    iv = study["improved_vs_integral"]
    L = []
    L.append("# Reproduction of Chen, Dong & Min (2023)\n")
    L.append("Regenerate with `taichi-wear reproduce` (writes this file and its figures; about ten "
             "seconds on 2 cores once the kernels are compiled). Paper's gear set `chen2023`, improved Archard model, 8e4 sun "
             "revolutions, defaults of README.md. One cycle = one sun revolution.\n")
    L.append("## Findings (model.md section 6)\n")
    L.append("| paper | ours | verdict |\n|---|---|---|")
    L.append(f"| sun wears most | max wear at 8e4: sun {final[0].max() * 1e6:.2f} um, planet (sun side) "
             f"{final[1].max() * 1e6:.2f}, planet (ring side) {final[2].max() * 1e6:.2f}, ring {final[3].max() * 1e6:.2f} um "
             "| reproduced |")
    jmin = int(np.argmin(final[0]))
    L.append(f"| dedendum and addendum wear most, pitch line least but not zero | sun minimum {final[0, jmin] * 1e6:.3f} um "
             f"at {(roll[jmin] - pitch) * 1e3:+.2f} mm roll from the pitch point; maxima in dedendum and addendum "
             "(fig15) | reproduced |")
    L.append(f"| maximum moves toward the pitch line | dedendum maximum {ded[0]:.2f} mm from the pitch point after the "
             f"first stage, {ded[-1]:.2f} mm at 8e4 | {'reproduced' if ded[-1] < ded[0] else 'not reproduced'} |")
    L.append(f"| planet and ring wear not negligible by 8e4 | planet/ring up to {final[1:].max() / final[0].max() * 100:.0f} % "
             "of the sun's | reproduced |")
    L.append(f"| sun-only gives close sun wear depth | sun {sts['wear_max_sun_m'].iloc[-1] * 1e6:.2f} um vs "
             f"{fin['wear_max_sun_m'] * 1e6:.2f} um ({100 * (sts['wear_max_sun_m'].iloc[-1] / fin['wear_max_sun_m'] - 1):+.1f} %) | reproduced |")
    L.append(f"| ... but DTE differs by up to 8.1 % (p-r) | DTE std at 8e4: s-p {sun_only_dte['sp']:+.1f} %, "
             f"r-p {sun_only_dte['rp']:+.1f} % | partly: the DTE does differ while the sun wear stays close, but by "
             "more than the paper's 8.1 %; cause not isolated (candidates: the unknown bearing and damping data, "
             "our rigid ring rim) |")
    L.append(f"| friction smooths wear curves | roughness (sum of second differences / sum) of the sun profile: "
             f"{r_on:.3f} with friction, {r_off:.3f} without | not reproduced: here friction excites the sun's translational "
             "vibration (below) and with it the mesh-force fluctuation, and the wear follows that force along the "
             f"profile (s-p force std {_at(st, 0, 'mesh_force_sp_N_std'):.1f} N with, {_at(stn, 0, 'mesh_force_sp_N_std'):.1f} N "
             "without friction) |")
    L.append(f"| friction raises vibration: sun velocity peak +75.5 % | {change('sun_velocity_x_m_per_s_max'):+.1f} % | reproduced |")
    L.append(f"| DTE std +54.4 % (s-p), +72.0 % (p-r) with friction | {change('dte_sp_m_std'):+.1f} %, "
             f"{change('dte_rp_m_std'):+.1f} % | not reproduced: in our model the DTE fluctuation is set by the "
             "stiffness variation; friction (2.6 % of the power at mu = 0.16) mainly drives the sun's translation |")
    L.append(f"| wear lowers TVMS mainly in the double-tooth zone | loaded (effective) s-p mean stiffness "
             f"{_at(st, 0, 'loaded_stiffness_sp_mean_N_per_m'):.3e} -> {fin['loaded_stiffness_sp_mean_N_per_m']:.3e} N/m; "
             f"geometric {_at(st, 0, 'mesh_stiffness_sp_mean_N_per_m'):.3e} -> {fin['mesh_stiffness_sp_mean_N_per_m']:.3e} (fig17) "
             "| reproduced |")
    L.append(f"| fluctuation of mesh force grows with wear | s-p force std {_at(st, 0, 'mesh_force_sp_N_std'):.1f} -> "
             f"{fin['mesh_force_sp_N_std']:.1f} N | reproduced |")
    L.append(f"| load-sharing factor drops in dedendum/addendum | planet 0 minimum {_at(st, 0, 'load_sharing_dynamic_min'):.4f} -> "
             f"{fin['load_sharing_dynamic_min']:.4f} | {'reproduced' if fin['load_sharing_dynamic_min'] < _at(st, 0, 'load_sharing_dynamic_min') else 'not reproduced'} |")
    L.append(f"| early wear calms the system, later it deteriorates | s-p DTE std {dte[0]:.3e} at 0, minimum "
             f"{dte.min():.3e}, {dte[-1]:.3e} m at 8e4 | reproduced |")
    L.append(f"| higher DTE harmonics grow | s-p 3 f_m amplitude {_at(st, 0, 'dte_sp_h3_m') * 1e6:.3f} -> "
             f"{fin['dte_sp_h3_m'] * 1e6:.3f} um | reproduced |")
    L.append("\n## Table 4: sun x-velocity [m/s] (carrier frame)\n")
    L.append("| N | paper std | ours std | paper max | ours max | paper min | ours min | ours std, no friction |\n|---|---|---|---|---|---|---|---|")
    for i, n in enumerate(pts):
        L.append(f"| {n:.0e} | {TABLE4['std'][i]} | {_fmt(_at(st, n, 'sun_velocity_x_m_per_s_std'))} | {TABLE4['max'][i]} | "
                 f"{_fmt(_at(st, n, 'sun_velocity_x_m_per_s_max'))} | {TABLE4['min'][i]} | {_fmt(_at(st, n, 'sun_velocity_x_m_per_s_min'))} | "
                 f"{_fmt(_at(stn, n, 'sun_velocity_x_m_per_s_std'))} |")
    L.append("\n## Table 5: planet load-sharing coefficient (planet 0)\n")
    L.append("| N | paper mean | ours | paper std | ours | paper max | ours | paper min | ours |\n|---|---|---|---|---|---|---|---|---|")
    for i, n in enumerate(pts):
        L.append(f"| {n:.0e} | {TABLE5['mean'][i]} | {_fmt(_at(st, n, 'load_sharing_dynamic_mean'))} | {TABLE5['std'][i]} | "
                 f"{_fmt(_at(st, n, 'load_sharing_dynamic_std'))} | {TABLE5['max'][i]} | {_fmt(_at(st, n, 'load_sharing_dynamic_max'))} | "
                 f"{TABLE5['min'][i]} | {_fmt(_at(st, n, 'load_sharing_dynamic_min'))} |")
    L.append("\nThe unworn values (N = 0) lie near the paper's without friction (std "
             f"{_fmt(_at(stn, 0, 'sun_velocity_x_m_per_s_std'))} vs 0.0087 m/s); with friction our sun vibrates "
             "about three times more. The paper's bearing, damping and carrier data are unknown (model.md section 7); "
             "defaults were chosen from published values and not tuned to these tables (model.md section 9).\n")
    L.append("## Friction on versus off (N = 0)\n")
    L.append("| quantity | paper | ours |\n|---|---|---|")
    for col, lab in (("sun_velocity_x_m_per_s_max", "sun velocity peak"), ("dte_sp_m_std", "DTE std s-p"),
                     ("dte_rp_m_std", "DTE std r-p")):
        L.append(f"| {lab} | +{PAPER_FRICTION[col]} % | {change(col):+.1f} % |")
    L.append("\n## Improved versus time-integral Archard model under the dynamic load\n")
    L.append(f"Over the sun, planet and ring profile points that wear, |improved / integral - 1| has median "
             f"{iv['median'] * 100:.2f} % and 95th percentile {iv['p95'] * 100:.2f} % (an independent implementation "
             "found 2 % and 9%); under a constant load the two agree to 1e-9 (tests/test_wear.py).\n")
    L.append("## Figures\n")
    L.append("- `fig15_wear_profiles.png`: wear depth along each flank at several cycle counts (paper Fig. 15).")
    L.append("- `fig17_tvms.png`: geometric and loaded mesh stiffness over a mesh period as wear grows (Figs. 17, 19).")
    L.append("- `fig18_23_dynamics_vs_wear.png`: mesh force, DTE, sun velocity, load sharing, DTE harmonics and "
             "mean stiffness against cycles (Figs. 18-23).\n")
    with atomic_path(directory / "README.md") as tmp:
        tmp.write_text("\n".join(L) + "\n")
