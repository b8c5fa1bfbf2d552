"""The ``taichi-wear`` command line: a thin shell over the library.

Each command parses options, calls the library and turns :class:`SpecError` into a
one-line message on stderr with exit code 2.
"""

from __future__ import annotations

import json
import sys

import numpy as np
from pathlib import Path
from typing import List, Optional

import typer

from .errors import SpecError
from .geometry import FLANK_NAMES

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Coupled wear-dynamics of planetary gear sets (Chen, Dong & Min 2023).")

GEARSET_OPT = typer.Option("chen2023", "--gearset", "-g", help="Built-in gear set name or TOML path.")
SET_OPT = typer.Option(None, "--set", "-s", help="Override one key, e.g. --set sun.teeth=26 (repeatable).")


@app.callback()
def _root() -> None:
    """Coupled wear-dynamics of planetary gear sets (Chen, Dong & Min, Machines 2023)."""


def fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(2)


def _load(gearset: str, overrides: Optional[List[str]]):
    from .gearset import load_gearset

    return load_gearset(gearset, overrides or [])


def _metadata(gs) -> dict:
    from . import __version__

    return {"taichi_wear_version": __version__, "gearset": gs.model_dump(mode="json")}


@app.command()
def stiffness(
    gearset: str = GEARSET_OPT,
    set_: Optional[List[str]] = SET_OPT,
    positions: int = typer.Option(200, min=8, help="Mesh positions per base pitch."),
    quadrature: int = typer.Option(32, min=2, help="Gauss points per potential-energy integral."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
    out: Optional[Path] = typer.Option(None, help="Write the curves to this Parquet file."),
    plot: Optional[Path] = typer.Option(None, help="Draw the curves to this PNG file."),
):
    """Contact ratios and unworn mesh stiffness of the sun-planet and ring-planet meshes.

    Example: taichi-wear stiffness --gearset chen2023 --set face_width_m=0.025 --json
    """
    try:
        gs = _load(gearset, set_)
        if out is not None and out.suffix != ".parquet":
            raise SpecError("--out", str(out), "must end in .parquet")
        if plot is not None and plot.suffix != ".png":
            raise SpecError("--plot", str(plot), "must end in .png")
    except SpecError as exc:
        fail(str(exc))
    from .io import write_parquet
    from .stiffness.report import plot_curves, stiffness_report

    summary, curves = stiffness_report(gs, positions, quadrature)
    if out is not None:
        write_parquet(curves, out, _metadata(gs))
    if plot is not None and not curves.empty:
        from .io import save_figures

        save_figures({plot.name: plot_curves(curves)}, plot.parent)
    if as_json:
        sys.stdout.write(json.dumps(summary) + "\n")
        return
    if summary["kind"] == "lumped":
        typer.echo(f"lumped gear set: k_sp = {summary['mesh_stiffness_sp_N_per_m']['mean']:.4g} N/m, "
                   f"k_rp = {summary['mesh_stiffness_rp_N_per_m']['mean']:.4g} N/m")
        return
    typer.echo(f"gear set {summary['gearset']}: gear ratio {summary['gear_ratio']:.4f}, "
               f"mesh frequency {summary['mesh_frequency_Hz']:.2f} Hz")
    for name, label in (("sp", "sun-planet"), ("rp", "ring-planet")):
        k = summary[f"mesh_stiffness_{name}_N_per_m"]
        typer.echo(f"{label:12s} contact ratio {summary[f'contact_ratio_{name}']:.4f}  "
                   f"mesh stiffness min {k['min']:.4g} mean {k['mean']:.4g} max {k['max']:.4g} N/m  "
                   f"(ISO 6336-1 B: {summary[f'iso6336_mesh_stiffness_{name}_N_per_m']:.4g} N/m)")


@app.command()
def modes(
    gearset: str = GEARSET_OPT,
    set_: Optional[List[str]] = SET_OPT,
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
):
    """Natural frequencies of the linear time-invariant model (mean mesh stiffness), each
    classified rotational, translational or planet mode (Lin & Parker 1999).

    Example: taichi-wear modes --gearset linparker1999 --set n_planets=4
    """
    try:
        gs = _load(gearset, set_)
    except SpecError as exc:
        fail(str(exc))
    from .dynamics.model import build_model
    from .dynamics.modes import mode_table
    from .dynamics.simulate import mesh_tables

    k = mesh_tables(gs).mean_mesh_stiffness_N_per_m()[0]
    table = mode_table(build_model(gs), float(k[0]), float(k[1]))
    if as_json:
        sys.stdout.write(json.dumps({"mean_mesh_stiffness_sp_N_per_m": float(k[0]),
                                     "mean_mesh_stiffness_rp_N_per_m": float(k[1]), "modes": table}) + "\n")
        return
    typer.echo(f"mean mesh stiffness: sun-planet {k[0]:.4g} N/m, ring-planet {k[1]:.4g} N/m")
    for row in table:
        typer.echo(f"{row['frequency_Hz']:12.2f} Hz  x{row['multiplicity']}  {row['type']}")


def _check_choice(key: str, value, choices) -> None:
    if value not in choices:
        raise SpecError(key, value, f"must be one of {', '.join(choices)}")


ARCHS = ("cpu", "cuda", "vulkan")
PRECISIONS = ("f64", "f32")


def _check_out_dir(out: Optional[Path], overwrite: bool, names) -> None:
    if out is None:
        return
    if out.exists() and not out.is_dir():
        raise SpecError("--out", str(out), "exists and is not a directory")
    clash = [n for n in names if (out / n).exists()]
    if clash and not overwrite:
        raise SpecError("--out", str(out), f"already holds {clash[0]}; pass --overwrite to replace")


@app.command()
def dynamics(
    gearset: str = GEARSET_OPT,
    set_: Optional[List[str]] = SET_OPT,
    periods: int = typer.Option(20, min=1, help="Mesh periods recorded after settling."),
    settle: int = typer.Option(30, min=0, help="Mesh periods integrated before recording."),
    steps: int = typer.Option(256, min=16, help="RK4 steps per mesh period."),
    no_friction: bool = typer.Option(False, "--no-friction", help="Switch sliding friction off."),
    precision: str = typer.Option("f64", help="f64 or f32."),
    arch: str = typer.Option("cpu", help="cpu, cuda or vulkan."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
    out: Optional[Path] = typer.Option(None, help="Directory for series.parquet, summary.json and plots."),
    overwrite: bool = typer.Option(False, help="Replace files of an earlier run in --out."),
):
    """One dynamic run of a gear set from static equilibrium; statistics over whole mesh
    periods after settling (keys: README, 'dynamics --json').

    Example: taichi-wear dynamics --periods 20 --json --out results/dyn
    """
    names = ["series.parquet", "summary.json", "dte.png", "sun_velocity.png", "load_sharing.png", "dte_spectrum.png"]
    try:
        gs = _load(gearset, list(set_ or []) + (["mesh.friction_coefficient=0"] if no_friction else []))
        _check_choice("--precision", precision, PRECISIONS)
        _check_choice("--arch", arch, ARCHS)
        _check_out_dir(out, overwrite, names)
    except SpecError as exc:
        fail(str(exc))
    from .dynamics.report import plot_series, series_frame, summary
    from .dynamics.simulate import DynamicsProblem
    from .io import write_json, write_parquet

    if gs.bearings.sun_torsional_N_per_m == 0 and gs.bearings.carrier_torsional_N_per_m == 0:
        typer.echo("warning: neither sun nor carrier has a torsional support: the input torque accelerates "
                   "the gearbox as a whole (set bearings.carrier_torsional_N_per_m for a load shaft)", err=True)
    prob = DynamicsProblem(gs, precision=precision, arch=arch)
    res = prob.run(settle + periods, periods, steps_per_period=steps, series=out is not None)
    summ = summary(res, gs.n_planets)
    summ.update({"gearset": gs.name, "friction": not no_friction and gs.mesh.friction_coefficient > 0,
                 "steps_per_period": steps, "settle_periods": settle, "record_periods": periods,
                 "precision": precision, "arch": arch})
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        df = series_frame(res)
        write_parquet(df, out / "series.parquet", _metadata(gs))
        plot_series(df, summ["mesh_frequency_Hz"], gs.n_planets, out)
        write_json(out / "summary.json", summ)
    if as_json:
        sys.stdout.write(json.dumps(summ) + "\n")
        return
    typer.echo(f"{gs.name}: mesh frequency {summ['mesh_frequency_Hz']:.2f} Hz, dt {summ['dt_s']:.3g} s, "
               f"friction {'on' if summ['friction'] else 'off'}")
    for key in ("mesh_force_sp_N", "mesh_force_rp_N", "dte_sp_m", "dte_rp_m", "sun_velocity_x_m_per_s", "gear_ratio"):
        s = summ[key]
        typer.echo(f"  {key:24s} mean {s['mean']: .5g}  std {s['std']:.4g}  min {s['min']: .5g}  max {s['max']: .5g}")
    ls = summ["load_sharing_dynamic"]
    typer.echo("  load sharing (dynamic) " + "  ".join(f"{x['mean']:.4f}+-{x['std']:.4f}" for x in ls))
    P = summ["power_W"]
    typer.echo(f"  power in {P['input']:.1f} W, out {P['output']:.1f} W, friction {P['friction']:.1f} W, "
               f"damping {P['damping']:.2f} W (balance error {summ['power_balance_error']:.2e})")


@app.command()
def bench(
    samples: Optional[List[int]] = typer.Option(None, "--samples", help="Batch sizes (default 1 64 1024 8192)."),
    arch: str = typer.Option("cpu", help="cpu, cuda or vulkan."),
    precision: str = typer.Option("f64", help="f64 or f32."),
    compile_times: bool = typer.Option(True, "--compile-times/--no-compile-times",
                                       help="Measure cold and warm kernel compile time."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
):
    """Throughput of the dynamics kernel (sample-steps/s, GFLOP/s) beside the NumPy batch
    version of the same right-hand side, on the paper's gear set.

    Example: taichi-wear bench --samples 1024 --samples 8192 --json
    """
    try:
        _check_choice("--arch", arch, ARCHS)
        _check_choice("--precision", precision, PRECISIONS)
        for b in samples or []:
            if b < 1:
                raise SpecError("--samples", b, "must be positive")
    except SpecError as exc:
        fail(str(exc))
    from .dynamics.bench import run_bench

    res = run_bench(tuple(samples) if samples else (1, 64, 1024, 8192), arch, precision, compile_times)
    if as_json:
        sys.stdout.write(json.dumps(res) + "\n")
        return
    fp = "fast math" if res["fast_math"] else "strict IEEE"
    typer.echo(f"arch {res['arch']} {res['precision']} ({fp}), {res['flops_per_step']:.0f} flop per sample-step")
    for r in res["results"]:
        typer.echo(f"  batch {r['batch']:6d}: taichi {r['taichi_sample_steps_per_s']:.3e} sample-steps/s "
                   f"({r['taichi_GFLOP_per_s']:.2f} GFLOP/s), numpy {r['numpy_sample_steps_per_s']:.3e}, "
                   f"speed-up {r['speedup']:.1f}x")
    if "compile" in res:
        typer.echo(f"  compile: {res['compile']}")


@app.command()
def simulate(
    gearset: str = GEARSET_OPT,
    set_: Optional[List[str]] = SET_OPT,
    cycles: float = typer.Option(8e4, help="Cycle limit (sun revolutions)."),
    wear_limit: Optional[float] = typer.Option(None, help="Stop when any flank point wears this deep [m]."),
    wear_model: str = typer.Option("improved", help="improved (paper), classic (peak pressure) or integral."),
    sun_only: bool = typer.Option(False, "--sun-only", help="Wear the sun alone (paper Figs. 11-12)."),
    no_friction: bool = typer.Option(False, "--no-friction", help="Switch sliding friction off."),
    max_increment: float = typer.Option(1e-6, help="Largest wear increment per stage [m]."),
    steps: int = typer.Option(256, min=16, help="RK4 steps per mesh period."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
    out: Optional[Path] = typer.Option(None, help="Directory for stages.parquet, profiles.parquet and figures."),
    overwrite: bool = typer.Option(False, help="Replace files of an earlier run in --out."),
):
    """One coupled wear-dynamics run (paper Fig. 6): wear of the sun, both planet flanks and
    the ring fed back into stiffness and contact, stage by stage.

    Example: taichi-wear simulate --cycles 8e4 --out results/sim
    """
    from .coupled.loop import WEAR_MODELS, WearSettings

    names = ["stages.parquet", "profiles.parquet", "summary.json", "fig15_wear_profiles.png",
             "fig17_tvms.png", "fig18_23_dynamics_vs_wear.png"]
    try:
        gs = _load(gearset, list(set_ or []) + (["mesh.friction_coefficient=0"] if no_friction else []))
        if gs.kind != "involute":
            raise SpecError("kind", gs.kind, "wear needs an involute gear set")
        _check_choice("--wear-model", wear_model, WEAR_MODELS)
        if not cycles > 0:
            raise SpecError("--cycles", cycles, "must be positive")
        if wear_limit is not None and not wear_limit > 0:
            raise SpecError("--wear-limit", wear_limit, "must be positive")
        if not max_increment > 0:
            raise SpecError("--max-increment", max_increment, "must be positive")
        _check_out_dir(out, overwrite, names)
    except SpecError as exc:
        fail(str(exc))
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.console import Console

    from .io import write_json, write_parquet
    from .coupled.loop import profiles_frame, run_coupled, stages_frame

    settings = WearSettings(wear_model=wear_model, sun_only=sun_only, cycle_limit=cycles,
                            wear_limit_m=wear_limit, max_increment_m=max_increment, steps_per_period=steps)
    timings: dict = {}
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[cyc]}"),
                  TimeElapsedColumn(), console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task("coupled wear", total=cycles, cyc="")

        def progress(stage, cyc, active):
            bar.update(task, completed=float(cyc.min()), cyc=f"stage {stage + 1}, {cyc.min():.3g} cycles")

        hist = run_coupled(gs, settings=settings, progress=progress, timings=timings)
    stages = stages_frame(hist)
    profiles = profiles_frame(hist)
    last = stages.iloc[-1]
    summ = {"gearset": gs.name, "wear_model": wear_model, "sun_only": sun_only,
            "friction": gs.mesh.friction_coefficient > 0, "stages": int(len(stages)),
            "cycles": float(last["cycles"]),
            "life_cycles": None if np.isnan(hist.life_cycles[0]) else float(hist.life_cycles[0]),
            "wear_max_m": {f: float(last[f"wear_max_{f}_m"]) for f in FLANK_NAMES},
            "dte_sp_std_m": {"start": float(stages["dte_sp_m_std"].iloc[0]), "end": float(last["dte_sp_m_std"])},
            "dte_rp_std_m": {"start": float(stages["dte_rp_m_std"].iloc[0]), "end": float(last["dte_rp_m_std"])},
            "timings_s": timings}
    if out is not None:
        from .coupled.report import save_run_figures

        out.mkdir(parents=True, exist_ok=True)
        write_parquet(stages, out / "stages.parquet", _metadata(gs))
        write_parquet(profiles, out / "profiles.parquet", _metadata(gs))
        save_run_figures(gs, hist, stages, profiles, out)
        write_json(out / "summary.json", summ)
    if as_json:
        sys.stdout.write(json.dumps(summ) + "\n")
        return
    typer.echo(f"{gs.name}: {summ['stages']} stages to {summ['cycles']:.4g} cycles ({wear_model} model"
               f"{', sun only' if sun_only else ''}, friction {'on' if summ['friction'] else 'off'})")
    for f, w in summ["wear_max_m"].items():
        typer.echo(f"  max wear {f:18s} {w * 1e6:8.3f} um")
    typer.echo(f"  DTE std s-p {summ['dte_sp_std_m']['start']:.3e} -> {summ['dte_sp_std_m']['end']:.3e} m, "
               f"r-p {summ['dte_rp_std_m']['start']:.3e} -> {summ['dte_rp_std_m']['end']:.3e} m")


@app.command()
def reproduce(out: Path = typer.Option(Path("results/chen2023"), help="Directory of the report.")):
    """Run the paper's study (all flanks / sun only, friction on / off, 8e4 cycles) and write
    the reproduction report README.md with its figures.

    Example: taichi-wear reproduce --out results/chen2023
    """
    from .coupled.reproduce import run_study, write_report

    write_report(run_study(), out)
    typer.echo(f"wrote {out / 'README.md'}")


@app.command()
def campaign(
    spec_path: Path = typer.Argument(..., metavar="SPEC.toml", help="Campaign spec (TOML)."),
    samples: Optional[int] = typer.Option(None, help="Override the spec's sample count."),
    out: Path = typer.Option(Path("results"), help="Output root; the result set goes to OUT/<name>/."),
    arch: str = typer.Option("cpu", help="cpu, cuda or vulkan."),
    batch_size: Optional[int] = typer.Option(None, help="Samples per shard (one batched Taichi run each)."),
    resume: bool = typer.Option(False, help="Finish an interrupted campaign, skipping completed shards."),
    overwrite: bool = typer.Option(False, help="Replace an existing result set of this name."),
    scheduler: Optional[str] = typer.Option(None, help="Run shards on a Dask scheduler, tcp://HOST:PORT."),
    workers: Optional[int] = typer.Option(None, help="Run shards on a local Dask cluster of K worker processes."),
    as_json: bool = typer.Option(False, "--json", help="Print the manifest as one JSON object on stdout."),
):
    """Run a Monte-Carlo wear campaign: sampled inputs, sharded batched coupled runs, a
    Parquet result set under OUT/<name>/ (samples.parquet, stages/, manifest.json).

    Example: taichi-wear campaign campaigns/table3.toml && taichi-wear analyze results/table3
    """
    from .campaign.spec import load_spec

    try:
        _check_choice("--arch", arch, ARCHS)
        if samples is not None and samples < 1:
            raise SpecError("--samples", samples, "must be positive")
        if batch_size is not None and batch_size < 1:
            raise SpecError("--batch-size", batch_size, "must be positive")
        if workers is not None and workers < 1:
            raise SpecError("--workers", workers, "must be positive")
        if scheduler is not None and workers is not None:
            raise SpecError("--workers", workers, "cannot be combined with --scheduler")
        executor = None
        if scheduler is not None or workers is not None:
            from .campaign.distributed import dask_executor

            executor = dask_executor(scheduler, workers)
        spec, text = load_spec(spec_path, samples, batch_size)
        from .campaign.run import prepare

        prepare(spec, text, out, resume, overwrite)  # refuse before any work starts
    except SpecError as exc:
        fail(str(exc))
    import time as _time

    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from .campaign.run import run_campaign

    t0 = _time.perf_counter()
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[info]}"),
                  TimeRemainingColumn(), console=Console(stderr=True), transient=False) as bar:
        task = bar.add_task(spec.name, total=spec.samples, info="")

        def progress(done, _):
            rate = done / max(_time.perf_counter() - t0, 1e-9)
            bar.update(task, completed=done, info=f"{done:.0f}/{spec.samples} samples, {rate:.2f} samples/s")

        manifest = run_campaign(spec, text, out, arch, resume=True, overwrite=False, progress=progress,
                                executor=executor)
    if as_json:
        sys.stdout.write(json.dumps(manifest) + "\n")
        return
    typer.echo(f"{manifest['samples']} samples in {manifest['wall_s']:.1f} s: {manifest['failed']} reached end of "
               f"life, {manifest['diverged']} diverged -> {manifest['directory']}")


@app.command()
def analyze(
    directory: Path = typer.Argument(..., metavar="DIR", help="A campaign result set, OUT/<name>/."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as one JSON object on stdout."),
    plots: bool = typer.Option(True, "--plots/--no-plots", help="Draw reliability, Weibull and wear-band plots."),
):
    """Life prediction of a campaign: censored Weibull fit, B10 and B50 with confidence
    intervals, reliability and Weibull plots, wear bands, sensitivity; writes analysis.md
    and analysis.json beside the data.

    Example: taichi-wear analyze results/table3
    """
    from .campaign.analyze import analyze as run_analysis

    try:
        summary = run_analysis(directory, plots)
    except SpecError as exc:
        fail(str(exc))
    if as_json:
        sys.stdout.write(json.dumps(summary) + "\n")
        return
    typer.echo((directory / "analysis.md").read_text())


def main() -> None:  # pragma: no cover
    app()


if __name__ == "__main__":  # pragma: no cover
    app()
