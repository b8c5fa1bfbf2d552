"""Summaries, time series and plots of one dynamic run (``taichi-wear dynamics``)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .simulate import DynamicsResult

STATS = ("mean", "std", "max", "min", "rms")


def _stats(res: DynamicsResult, name: str, b: int = 0) -> dict:
    i = res.channels.index(name)
    return {s: float(getattr(res, s)[b, i]) for s in STATS}


def summary(res: DynamicsResult, n_planets: int, b: int = 0) -> dict:
    """Statistics of sample ``b`` over the recorded mesh periods (planet 0 for per-mesh
    quantities; every planet for load sharing)."""
    P = {k: float(v[b]) for k, v in res.power_W.items()}
    out = {
        "mesh_frequency_Hz": float(res.mesh_frequency_Hz[b]),
        "dt_s": res.dt_s,
        "mesh_force_sp_N": _stats(res, "force_sp_0_N", b),
        "mesh_force_rp_N": _stats(res, "force_rp_0_N", b),
        "dte_sp_m": _stats(res, "dte_sp_0_m", b),
        "dte_rp_m": _stats(res, "dte_rp_0_m", b),
        "sun_velocity_x_m_per_s": _stats(res, "sun_velocity_x_m_per_s", b),
        "sun_velocity_y_m_per_s": _stats(res, "sun_velocity_y_m_per_s", b),
        "gear_ratio": _stats(res, "gear_ratio", b),
        "load_sharing_dynamic": [_stats(res, f"load_sharing_dynamic_{n}", b) for n in range(n_planets)],
        "load_sharing_static": [_stats(res, f"load_sharing_static_{n}", b) for n in range(n_planets)],
        "dte_sp_harmonics_m": [float(x) for x in res.dte_harmonics_m[b, 0]],
        "dte_rp_harmonics_m": [float(x) for x in res.dte_harmonics_m[b, 1]],
        "power_W": P,
        "power_balance_error": (P["input"] - P["output"] - P["friction"] - P["damping"]) / P["input"],
    }
    return out


def series_frame(res: DynamicsResult, b: int = 0) -> pd.DataFrame:
    """Recorded time series of sample ``b``: time_s and every channel."""
    df = pd.DataFrame(res.series[b], columns=res.channels)
    df.insert(0, "time_s", res.series_time_s)  # the step starts: the steps end on the contact events
    return df


def plot_series(df: pd.DataFrame, mesh_frequency_Hz: float, n_planets: int, directory) -> list:
    """PNG plots of DTE, sun velocity, load sharing and the DTE spectrum; returns paths."""
    from matplotlib.figure import Figure

    from ..io import save_figures

    t_ms = (df["time_s"] - df["time_s"].iloc[0]) * 1e3
    figs = {}
    fig = Figure(figsize=(7, 3.2), constrained_layout=True)
    ax = fig.subplots()
    ax.plot(t_ms, df["dte_sp_0_m"] * 1e6, label="sun-planet")
    ax.plot(t_ms, df["dte_rp_0_m"] * 1e6, label="ring-planet")
    ax.set(xlabel="time [ms]", ylabel="DTE [um]", title="dynamic transmission error, planet 0")
    ax.legend()
    figs["dte.png"] = fig
    fig = Figure(figsize=(7, 3.2), constrained_layout=True)
    ax = fig.subplots()
    ax.plot(t_ms, df["sun_velocity_x_m_per_s"], label="x")
    ax.plot(t_ms, df["sun_velocity_y_m_per_s"], label="y")
    ax.set(xlabel="time [ms]", ylabel="velocity [m/s]", title="sun vibration velocity (carrier frame)")
    ax.legend()
    figs["sun_velocity.png"] = fig
    fig = Figure(figsize=(7, 3.2), constrained_layout=True)
    ax = fig.subplots()
    for n in range(n_planets):
        ax.plot(t_ms, df[f"load_sharing_dynamic_{n}"], label=f"planet {n}")
    ax.set(xlabel="time [ms]", ylabel="load sharing R", title="dynamic load-sharing coefficient")
    ax.legend(fontsize=8)
    figs["load_sharing.png"] = fig
    fig = Figure(figsize=(7, 3.2), constrained_layout=True)
    ax = fig.subplots()
    t = df["time_s"].to_numpy()
    dt = (t[-1] - t[0]) / (len(t) - 1)
    t_uniform = t[0] + dt * np.arange(len(t))  # the steps end on the contact events: resample uniformly for the FFT
    for col, label in (("dte_sp_0_m", "sun-planet"), ("dte_rp_0_m", "ring-planet")):
        x = np.interp(t_uniform, t, df[col].to_numpy())
        x -= x.mean()
        amp = 2 * np.abs(np.fft.rfft(x)) / len(x)
        f = np.fft.rfftfreq(len(x), dt) / mesh_frequency_Hz
        ax.semilogy(f, amp * 1e6 + 1e-12, label=label)
    ax.set(xlim=(0, 8), xlabel="frequency / mesh frequency", ylabel="amplitude [um]", title="DTE spectrum")
    ax.legend()
    figs["dte_spectrum.png"] = fig
    return save_figures(figs, directory)
