"""Summary, curves and plot of the unworn TVMS of a gear set (``taichi-wear stiffness``)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..deviation import relief_profiles_m
from . import iso6336
from .tvms import DEFAULT_POSITIONS, DEFAULT_QUADRATURE, mesh_stiffness, pair_stiffness_at


RELIEF_GRID_POINTS = 641  # roll spacing ~15 um: the relief's kink is resolved to < 1 % of a base pitch


def _stats(x: np.ndarray) -> dict:
    return {"min": float(np.min(x)), "mean": float(np.mean(x)), "max": float(np.max(x))}


def stiffness_report(stage, n_positions: int = DEFAULT_POSITIONS,
                     n_quadrature: int = DEFAULT_QUADRATURE) -> tuple[dict, pd.DataFrame]:
    """(summary, curves) of a stage's (:class:`taichi_wear.stage.Stage`) unworn sun-planet and ring-planet mesh stiffness, and the
    loaded (effective) stiffness F / (delta - e_min) at the nominal planet load with the
    gear set's profile modifications, with its largest jump between neighbouring positions
    (pair entry and exit; without modifications the geometric stiffness's).

    ``curves`` has one row per mesh position: mesh, position_m (over one base pitch),
    roll_m (tooth-1 roll of pair 0), pair_<j>_N_per_m, total_N_per_m.
    """
    gs = stage.gearset
    if not stage.involute:
        return {
            "kind": "lumped",
            "mesh_stiffness_sp_N_per_m": {k: gs.mesh_stiffness_sp_N_per_m for k in ("min", "mean", "max")},
            "mesh_stiffness_rp_N_per_m": {k: gs.mesh_stiffness_rp_N_per_m for k in ("min", "mean", "max")},
        }, pd.DataFrame()
    geo = stage.geometry
    summary: dict = {
        "kind": "involute",
        "gearset": gs.name,
        "base_radius_sun_m": geo.sun.base_radius_m,
        "base_radius_planet_m": geo.planet.base_radius_m,
        "base_radius_ring_m": geo.ring.base_radius_m,
        "centre_distance_m": geo.centre_distance_m,
        "profile_shift_coefficient": {"sun": geo.sun.profile_shift_coefficient,
                                      "planet": geo.planet.profile_shift_coefficient,
                                      "ring": geo.ring.profile_shift_coefficient},
        "tip_radius_m": {"sun": geo.sun.tip_radius_m, "planet": geo.planet.tip_radius_m, "ring": geo.ring.tip_radius_m},
        "root_radius_m": {"sun": geo.sun.root_radius_m, "planet": geo.planet.root_radius_m,
                          "ring": geo.ring.root_radius_m},
        "operating_pressure_angle_sp_deg": math.degrees(geo.sp.pressure_angle_rad),
        "operating_pressure_angle_rp_deg": math.degrees(geo.rp.pressure_angle_rad),
        "gear_ratio": geo.gear_ratio,
        "mesh_frequency_Hz": geo.mesh_frequency_Hz(gs.operating.input_speed_rpm),
        "nominal_planet_load_N": geo.nominal_planet_load_N(gs.operating.input_torque_Nm),
    }
    frames = []
    # profile modifications as the deviation of load sharing (Eq. 20), on a fine flank grid
    relief = relief_profiles_m(geo, gs.modifications, RELIEF_GRID_POINTS)[None]
    force = geo.nominal_planet_load_N(gs.operating.input_torque_Nm)
    for name, mesh in (("sp", geo.sp), ("rp", geo.rp)):
        ms = mesh_stiffness(geo, gs.material, name, None, n_positions, n_quadrature)
        loaded = mesh_stiffness(geo, gs.material, name, relief, n_positions, n_quadrature).loaded(
            np.array([force]))[3][0]
        summary[f"loaded_stiffness_{name}_N_per_m"] = _stats(loaded)
        summary[f"stiffness_jump_{name}_N_per_m"] = float(np.max(np.abs(np.diff(np.r_[loaded, loaded[:1]]))))
        k_pairs = ms.pair_stiffness_N_per_m[0]
        total = ms.geometric_stiffness_N_per_m[0]
        pitch_roll = mesh.tooth1.base_radius_m * math.tan(mesh.pressure_angle_rad)
        k_pitch = float(pair_stiffness_at(geo, gs.material, name, pitch_roll, None, n_quadrature)[0, 0])
        # ISO 6336-1 Method B: pinion first (sun for sp, planet for rp).
        g1, g2 = (geo.sun, geo.planet) if name == "sp" else (geo.planet, geo.ring)
        iso_single, iso_mesh = iso6336.mesh_stiffness_N_per_m(
            g1.teeth, g2.teeth, mesh.internal, mesh.contact_ratio, geo.face_width_m,
            x1=g1.profile_shift_coefficient, x2=g2.profile_shift_coefficient,
            dedendum_coefficient=gs.addendum_coefficient + gs.tip_clearance_coefficient,
            pressure_angle_deg=gs.pressure_angle_deg)
        summary[f"contact_ratio_{name}"] = mesh.contact_ratio
        summary[f"mesh_stiffness_{name}_N_per_m"] = _stats(total)
        summary[f"pair_stiffness_pitch_{name}_N_per_m"] = k_pitch
        summary[f"hertz_stiffness_{name}_N_per_m"] = ms.hertz_N_per_m
        summary[f"iso6336_single_stiffness_{name}_N_per_m"] = iso_single
        summary[f"iso6336_mesh_stiffness_{name}_N_per_m"] = iso_mesh
        summary[f"ratio_to_iso6336_{name}"] = float(np.mean(total)) / iso_mesh
        df = pd.DataFrame({"mesh": name, "position_m": ms.xi_m, "roll_m": ms.roll1_m[:, 0]})
        for j in range(k_pairs.shape[1]):
            df[f"pair_{j}_N_per_m"] = k_pairs[:, j]
        df["total_N_per_m"] = total
        frames.append(df)
    return summary, pd.concat(frames, ignore_index=True)


def plot_curves(curves: pd.DataFrame):
    """Figure of pair and total stiffness against mesh position, one panel per mesh."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.6), constrained_layout=True)
    axes = fig.subplots(1, 2)
    for ax, (name, df) in zip(axes, curves.groupby("mesh", sort=False)):
        x = df["position_m"] * 1e3
        for col in [c for c in df.columns if c.startswith("pair_")]:
            ax.plot(x, df[col] / 1e8, lw=1, label=col.replace("_N_per_m", "").replace("_", " "))
        ax.plot(x, df["total_N_per_m"] / 1e8, "k", lw=1.6, label="mesh")
        ax.set_title({"sp": "sun-planet", "rp": "ring-planet"}[name])
        ax.set_xlabel("mesh position along line of action [mm]")
        ax.set_ylabel("stiffness [1e8 N/m]")
        ax.legend(fontsize=8)
    return fig
