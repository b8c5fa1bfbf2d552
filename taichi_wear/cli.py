"""The ``taichi-wear`` command line: a thin shell over the library.

Each command parses options (choices as enums, ranges from :mod:`taichi_wear.limits`,
defaults from the library), calls the library, and one error wrapper turns library errors,
bad paths and unreadable files into a one-line message on stderr with exit code 2.
"""

from __future__ import annotations

import enum
import functools
import json
import sys
import warnings
from pathlib import Path
from typing import List, Optional

import numpy as np
import typer
from typer.core import TyperGroup

from . import __version__, choices
from . import limits as L
from .errors import InputWarning, SpecError, one_line
from .geometry import FLANK_NAMES

# library parameter names -> the command-line flag a user typed
FLAGS = {"duty": "--duty", "overrides": "--set", "out_root": "--out", "resume": "--resume", "overwrite": "--overwrite", "scheduler": "--scheduler",
         "workers": "--workers", "directory": "DIR", "spec": "SPEC.toml", "min_ess": "--min-ess",
         "hours": "--hours"}


class _OneLineErrors(TyperGroup):
    """Usage errors (bad option values, unknown options) as one line on stderr, exit 2."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        argv = list(sys.argv[1:] if args is None else args)
        try:
            rv = super().main(args=argv, prog_name=prog_name, complete_var=complete_var, standalone_mode=False,
                              **extra)
        except typer.BadParameter as e:
            hint = "/".join(e.param.opts) if e.param is not None and getattr(e.param, "opts", None) else (
                e.param_hint or "value")
            msg = e.message if e.message else e.format_message()
            typer.echo(f"error: {hint}: {msg}", err=True)
            rv = e.exit_code
        except typer.TyperException as e:  # the public base of typer's (vendored) Click errors
            typer.echo(f"error: {e.format_message()}", err=True)
            rv = e.exit_code
        except typer.Abort:
            typer.echo("aborted", err=True)
            rv = 1
        if standalone_mode:
            sys.exit(rv if isinstance(rv, int) else 0)
        return rv


app = typer.Typer(cls=_OneLineErrors, add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  pretty_exceptions_enable=False,
                  help="Coupled wear-dynamics of planetary gear sets (Chen, Dong & Min, Machines 2023).")


def _choice(name: str, values: tuple) -> type[enum.Enum]:
    """A command-line choice (a str enum) from one of the lists of :mod:`taichi_wear.choices`."""
    return enum.Enum(name, {v: v for v in values}, type=str)


Arch = _choice("Arch", choices.ARCHES)
Precision = _choice("Precision", choices.PRECISIONS)
WearModel = _choice("WearModel", choices.WEAR_MODELS)
StageUpdate = _choice("StageUpdate", choices.STAGE_UPDATES)


def ranged(rng: L.Range):
    """An option callback that refuses values outside ``rng`` (value and reason named)."""

    def check(value):
        for v in value if isinstance(value, (list, tuple)) else [value]:
            if v is not None and not rng.ok(v):
                raise typer.BadParameter(f"{v!r} {rng.message()}")
        return value

    return check


def _range_help(text: str, rng: L.Range) -> str:
    return f"{text} Range {rng.describe()}."


def fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(2)


def _one_line_warnings(default):
    """A ``warnings.showwarning`` that shows the library's own warnings
    (:class:`~taichi_wear.errors.InputWarning`) as one line on stderr and any other as
    ``default`` does (a foreign warning on valid input is a defect to fix where it arises, not
    to hide here)."""

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, InputWarning):
            typer.echo(f"warning: {one_line(message)}", err=True)
        else:
            default(message, category, filename, lineno, file, line)

    return show


def cli_errors(fn):
    """The one error wrapper: library errors, bad paths and unreadable files become one line
    on stderr and exit code 2 (a library key that is a command-line flag is shown as the flag);
    the library's warnings one line each (:func:`_one_line_warnings`), each once per command."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("default", InputWarning)  # once per command (also in SMC rounds)
                warnings.showwarning = _one_line_warnings(warnings.showwarning)
                return fn(*args, **kwargs)
        except SpecError as exc:
            fail(exc.line(FLAGS.get(exc.key, exc.key)))
        except OSError as exc:
            where = f"{exc.filename}: " if exc.filename else ""
            fail(f"{where}{exc.strerror or exc}")
        except Exception as exc:  # unreadable data files (pyarrow), reported as such
            if type(exc).__module__.startswith("pyarrow"):
                fail(f"unreadable result file: {exc}")
            from pydantic import ValidationError

            if isinstance(exc, ValidationError):  # a setting the library derived outside its range: one line
                from .config import translate

                err = translate(exc, root="settings")
                fail(err.line(FLAGS.get(err.key, err.key)))
            raise

    return wrapper


def _version(value: bool):
    if value:
        typer.echo(f"taichi-wear {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version and exit."),
    verbose: bool = typer.Option(False, "--verbose", help="Show Taichi's own start-up and log lines on stderr."),
) -> None:
    """Coupled wear-dynamics of planetary gear sets (Chen, Dong & Min, Machines 2023)."""
    if verbose:
        from . import backend

        backend.set_verbose(True)


GEARSET_OPT = typer.Option("chen2023", "--gearset", "-g", help="Built-in gear set name or TOML path.")
SET_OPT = typer.Option(None, "--set", "-s", help="Override one key, e.g. --set sun.teeth=26 (repeatable).")
JSON_OPT = typer.Option(False, "--json", help="Print one JSON object on stdout.")


def _stage(gearset: str, overrides: Optional[List[str]]):
    """The stage of a gear set with ``--set`` overrides (schema, then physics check); an
    error names the ``--set`` key or the gear-set file's (:func:`taichi_wear.gearset.locate_error`)."""
    from .gearset import load_gearset, locate_error
    from .stage import Stage

    overrides = overrides or []
    try:
        return Stage.build(load_gearset(gearset, overrides))
    except SpecError as exc:
        # a --set key as the user typed it after --set; malformed overrides (key "overrides") as --set
        raise locate_error(exc, gearset, overrides, "--gearset", lambda key: key) from None


def _metadata(gs) -> dict:
    return {"taichi_wear_version": __version__, "gearset": gs.model_dump(mode="json")}


def _check_out_dir(out: Optional[Path], overwrite: bool, names) -> None:
    if out is None:
        return
    for parent in [out, *out.parents]:
        if parent.exists():
            if not parent.is_dir():
                raise SpecError("--out", str(out), f"{parent} exists and is not a directory")
            break
    clash = [n for n in names if (out / n).exists()]
    if clash and not overwrite:
        raise SpecError("--out", str(out), f"already holds {clash[0]}; pass --overwrite to replace")


def _check_suffix(key: str, path: Optional[Path], suffix: str) -> None:
    if path is not None and path.suffix != suffix:
        raise SpecError(key, str(path), f"must end in {suffix}")


@app.command()
@cli_errors
def stiffness(
    gearset: str = GEARSET_OPT,
    set_: Optional[List[str]] = SET_OPT,
    positions: int = typer.Option(200, callback=ranged(L.MESH_POSITIONS),
                                  help=_range_help("Mesh positions per base pitch.", L.MESH_POSITIONS)),
    quadrature: int = typer.Option(32, callback=ranged(L.QUADRATURE_POINTS),
                                   help=_range_help("Gauss points per potential-energy integral.", L.QUADRATURE_POINTS)),
    as_json: bool = JSON_OPT,
    out: Optional[Path] = typer.Option(None, help="Write the curves to this Parquet file."),
    plot: Optional[Path] = typer.Option(None, help="Draw the curves to this PNG file."),
):
    """Contact ratios and unworn mesh stiffness.

    Both meshes over one base pitch, with the ISO 6336-1 Method B cross-check.

    Example: taichi-wear stiffness --gearset chen2023 --set face_width_m=0.025 --json
    """
    stage = _stage(gearset, set_)
    gs = stage.gearset
    _check_suffix("--out", out, ".parquet")
    _check_suffix("--plot", plot, ".png")
    for p, key in ((out, "--out"), (plot, "--plot")):
        if p is not None:
            _check_out_dir(p.parent, True, [])
    from .io import write_parquet
    from .stiffness.report import plot_curves, stiffness_report

    summary, curves = stiffness_report(stage, positions, quadrature)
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
        kl = summary[f"loaded_stiffness_{name}_N_per_m"]
        typer.echo(f"{'':12s} loaded at the nominal load min {kl['min']:.4g} mean {kl['mean']:.4g} max "
                   f"{kl['max']:.4g} N/m, largest jump {summary[f'stiffness_jump_{name}_N_per_m']:.4g} N/m")


@app.command()
@cli_errors
def modes(
    gearset: str = GEARSET_OPT,
    set_: Optional[List[str]] = SET_OPT,
    as_json: bool = JSON_OPT,
):
    """Natural frequencies and mode types.

    Lin & Parker (1999) classification of the time-invariant model.

    Frequencies at the mean mesh stiffness, each mode classified rotational,
    translational or planet.

    Example: taichi-wear modes --gearset linparker1999 --set n_planets=4
    """
    stage = _stage(gearset, set_)
    from .dynamics.model import build_model
    from .dynamics.modes import mode_table
    from .dynamics.simulate import unworn_tables

    k = unworn_tables(stage).mean_mesh_stiffness_N_per_m()[0]
    table = mode_table(build_model(stage), float(k[0]), float(k[1]))
    if as_json:
        sys.stdout.write(json.dumps({"mean_mesh_stiffness_sp_N_per_m": float(k[0]),
                                     "mean_mesh_stiffness_rp_N_per_m": float(k[1]), "modes": table}) + "\n")
        return
    typer.echo(f"mean mesh stiffness: sun-planet {k[0]:.4g} N/m, ring-planet {k[1]:.4g} N/m")
    for row in table:
        typer.echo(f"{row['frequency_Hz']:12.2f} Hz  x{row['multiplicity']}  {row['type']}")


from .dynamics.simulate import DEFAULT_RECORD_PERIODS, DEFAULT_SETTLE_PERIODS, DEFAULT_STEPS_PER_PERIOD  # noqa: E402


@app.command()
@cli_errors
def dynamics(
    gearset: str = GEARSET_OPT,
    set_: Optional[List[str]] = SET_OPT,
    periods: int = typer.Option(DEFAULT_RECORD_PERIODS, callback=ranged(L.PERIODS),
                                help=_range_help("Mesh periods recorded after settling.", L.PERIODS)),
    settle: int = typer.Option(DEFAULT_SETTLE_PERIODS, callback=ranged(L.SETTLE_PERIODS),
                               help=_range_help("Mesh periods integrated before recording.", L.SETTLE_PERIODS)),
    steps: int = typer.Option(DEFAULT_STEPS_PER_PERIOD, callback=ranged(L.STEPS_PER_PERIOD),
                              help=_range_help("RK4 steps per mesh period.", L.STEPS_PER_PERIOD)),
    no_friction: bool = typer.Option(False, "--no-friction", help="Switch sliding friction off."),
    precision: Precision = typer.Option(Precision.f64, help="Floating-point type of the kernel."),
    arch: Arch = typer.Option(Arch.cpu, help="Taichi backend."),
    as_json: bool = JSON_OPT,
    out: Optional[Path] = typer.Option(None, help="Directory for series.parquet, summary.json and plots."),
    overwrite: bool = typer.Option(False, help="Replace files of an earlier run in --out."),
):
    """One dynamic run from static equilibrium.

    Statistics over whole mesh periods after settling.

    Keys of --json: docs/outputs.md.

    Example: taichi-wear dynamics --periods 20 --json --out results/dyn
    """
    names = ["series.parquet", "summary.json", "dte.png", "sun_velocity.png", "load_sharing.png", "dte_spectrum.png"]
    stage = _stage(gearset, list(set_ or []) + (["mesh.friction_coefficient=0"] if no_friction else []))
    gs = stage.gearset
    _check_out_dir(out, overwrite, names)
    from .dynamics.report import plot_series, series_frame, summary
    from .dynamics.simulate import DynamicsProblem, check_stable_steps
    from .io import write_json, write_parquet

    check_stable_steps(stage, steps, "--steps")
    if gs.bearings.sun_torsional_N_per_m == 0 and gs.bearings.carrier_torsional_N_per_m == 0:
        typer.echo("warning: neither sun nor carrier has a torsional support: the input torque accelerates "
                   "the gearbox as a whole (set bearings.carrier_torsional_N_per_m for a load shaft)", err=True)
    prob = DynamicsProblem(stage, precision=precision.value, arch=arch.value)
    res = prob.run(settle + periods, periods, steps_per_period=steps, series=out is not None)
    summ = summary(res, gs.n_planets)
    summ.update({"gearset": gs.name, "friction": not no_friction and gs.mesh.friction_coefficient > 0,
                 "steps_per_period": steps, "settle_periods": settle, "record_periods": periods,
                 "precision": precision.value, "arch": arch.value})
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
@cli_errors
def bench(
    samples: Optional[List[int]] = typer.Option(None, "--samples", callback=ranged(L.SAMPLES),
                                                help="Batch sizes (default 1 64 1024 8192)."),
    arch: Arch = typer.Option(Arch.cpu, help="Taichi backend."),
    precision: Precision = typer.Option(Precision.f64, help="Floating-point type of the kernel."),
    compile_times: bool = typer.Option(True, "--compile-times/--no-compile-times",
                                       help="Measure cold and warm kernel compile time."),
    coupled: int = typer.Option(64, callback=ranged(L.BENCH_COUPLED_SAMPLES), help=(
        "Samples of the coupled-loop timing at the default resolution (0: none).")),
    as_json: bool = JSON_OPT,
):
    """Kernel throughput and the coupled loop's cost per sample.

    Beside the NumPy batch version of the same right-hand side.

    Sample-steps per second and GFLOP/s on the paper's gear set, kernel compile time, and the
    wall time per sample of the coupled loop at the default resolution (the default campaign's
    samples to 8 um).

    Example: taichi-wear bench --samples 1024 --samples 8192 --json
    """
    from .coupled.cost import time_coupled
    from .dynamics.bench import DEFAULT_BATCHES, run_bench

    res = run_bench(tuple(samples) if samples else DEFAULT_BATCHES, arch.value, precision.value, compile_times)
    if coupled:
        res["coupled"] = time_coupled(coupled, precision.value, arch.value)
    if as_json:
        sys.stdout.write(json.dumps(res) + "\n")
        return
    fp = "fast math" if res["fast_math"] else "strict IEEE"
    typer.echo(f"arch {res['arch']} {res['precision']} ({fp}), {res['flops_per_step']:.0f} flop per sample-step")
    for r in res["results"]:
        typer.echo(f"  batch {r['batch']:6d}: taichi {r['taichi_sample_steps_per_s']:.3e} sample-steps/s "
                   f"({r['taichi_GFLOP_per_s']:.2f} GFLOP/s), numpy {r['numpy_sample_steps_per_s']:.3e}, "
                   f"speed-up {r['speedup']:.1f}x")
    if "coupled" in res:
        c = res["coupled"]
        typer.echo(f"  coupled loop, {c['batch']} samples to 8 um ({c['n_profile']} points, {c['steps_per_period']} "
                   f"steps): {c['s_per_sample']:.3f} s per sample, {c['samples_per_min']:.0f} samples/min "
                   f"(stiffness {c['stiffness_s']:.1f} s, dynamics {c['dynamics_s']:.1f} s, wear {c['wear_s']:.1f} s)")
    if "compile" in res:
        c = res["compile"]
        if "error" in c:
            typer.echo(f"  compile: {c['error']}")
        else:
            w = c["warm_start"]
            typer.echo(f"  compile (dynamics without wear, fresh process): cold {c['cold_s']:.1f} s, warm {c['warm_s']:.2f} s "
                       f"(Taichi's AST transform {w['kernel_ast_s']:.2f} s, cache lookup and load "
                       f"{w['kernel_load_s']:.2f} s); import {w['import_s']:.2f} s, ti.init {w['init_s']:.2f} s")


from .coupled.settings import RANGES as _SETTING_RANGES  # noqa: E402  (the settings of a coupled run, declared once)
from .coupled.settings import Resolution as _Resolution  # noqa: E402
from .coupled.settings import WearSettings as _W  # noqa: E402
from .coupled.settings import CONVERGENCE_WEAR_LIMIT_M, few_stages_note  # noqa: E402
from .coupled.settings import option_help, setting_default, settling_steps  # noqa: E402
from .updating.settings import SMCSettings as _SMCSettings  # noqa: E402  (the defaults of an update)

_SMC = _SMCSettings()


def _setting(name: str, flag: str, hidden: bool = False):
    """The option ``flag`` of the coupled-run setting ``name``: its one default, range and meaning
    (taichi_wear/coupled/settings.py); a choice (wear model, stage update) as its str enum."""
    default = setting_default(name)
    choice = {"wear_model": WearModel, "stage_update": StageUpdate}.get(name)
    rng = _SETTING_RANGES.get(name)
    return typer.Option(default if choice is None else choice(default), flag, help=option_help(name), hidden=hidden,
                        callback=None if rng is None else ranged(rng))


def _resolution(base: _W, params: dict) -> _W:
    """``base`` with the resolution settings among a command's parameters ``params`` (named as
    the fields of :class:`~taichi_wear.coupled.settings.Resolution`)."""
    from dataclasses import fields, replace

    given = {f.name: params[f.name] for f in fields(_Resolution) if f.name in params}
    return replace(base, **{k: getattr(v, "value", v) for k, v in given.items()})  # a choice: its value


@app.command()
@cli_errors
def simulate(
    gearset: str = GEARSET_OPT,
    set_: Optional[List[str]] = SET_OPT,
    cycle_limit: float = _setting("cycle_limit", "--cycles"),
    wear_limit_m: Optional[float] = _setting("wear_limit_m", "--wear-limit"),
    wear_model: WearModel = _setting("wear_model", "--wear-model"),
    sun_only: bool = typer.Option(False, "--sun-only", help="Wear the sun alone (paper Figs. 11-12)."),
    no_friction: bool = typer.Option(False, "--no-friction", help="Switch sliding friction off."),
    max_increment_m: float = _setting("max_increment_m", "--max-increment"),
    lubricated_max_increment_m: float = _setting("lubricated_max_increment_m", "--lubricated-max-increment"),
    steps_per_period: int = _setting("steps_per_period", "--steps"),
    settle_steps_per_period: int = _setting("settle_steps_per_period", "--settle-steps"),
    n_profile: int = _setting("n_profile", "--n-profile"),
    first_settle_periods: int = _setting("first_settle_periods", "--first-settle"),
    settle_periods: int = _setting("settle_periods", "--settle"),
    record_periods: int = _setting("record_periods", "--record"),
    stage_update: StageUpdate = _setting("stage_update", "--stage-update"),
    as_json: bool = JSON_OPT,
    duty: Optional[Path] = typer.Option(None, help="TOML file with a [duty] table (load spectrum): its bins "
                                               "replace the gear set's torque and speed."),
    out: Optional[Path] = typer.Option(None, help="Directory for stages.parquet, profiles.parquet and figures."),
    overwrite: bool = typer.Option(False, help="Replace files of an earlier run in --out."),
):
    """One coupled wear-dynamics run.

    The loop of the paper's Fig. 6, stage by stage, with a progress bar.

    Wear of the sun, both planet flanks and the ring is fed back into stiffness and
    contact; every resolution setting of a campaign spec is an option here.

    Example: taichi-wear simulate --cycles 8e4 --out results/sim
    """
    names = ["stages.parquet", "profiles.parquet", "summary.json", "fig15_wear_profiles.png",
             "fig17_tvms.png", "fig18_23_dynamics_vs_wear.png"]
    stage = _stage(gearset, list(set_ or []) + (["mesh.friction_coefficient=0"] if no_friction else []))
    if stage.lubricated:
        names.append("film_and_wear.png")
    gs = stage.gearset
    if not stage.involute:
        raise SpecError("kind", gs.kind, "wear needs an involute gear set")
    _check_out_dir(out, overwrite, names)
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from .coupled.duty import load_duty
    from .coupled.history import profiles_frame, stages_frame
    from .coupled.loop import run_coupled
    from .dynamics.simulate import check_stable_steps
    from .io import write_json, write_parquet
    from .stage import SampleInputs

    duty_cycle = load_duty(duty).cycle() if duty is not None else None
    slowest = min(duty_cycle.speed_rpm) if duty_cycle is not None else None
    check_stable_steps(stage, steps_per_period, "--steps", speed_rpm=slowest)
    settings = _resolution(_W(cycle_limit=cycle_limit, wear_limit_m=wear_limit_m), locals())
    check_stable_steps(stage, settling_steps(settings), "--settle-steps", speed_rpm=slowest)
    note = few_stages_note({"--wear-limit": wear_limit_m}, settings.lubricated_max_increment_m if stage.lubricated
                           else settings.max_increment_m, stage.lubricated)
    if note:  # a short life in stages is not converged at the defaults: say so, and run
        warnings.warn(note, InputWarning, stacklevel=2)
    timings: dict = {}
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[cyc]}"),
                  TimeElapsedColumn(), console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task("coupled wear", total=cycle_limit, cyc="")

        def progress(stage, cyc, active):
            bar.update(task, completed=float(cyc.min()), cyc=f"stage {stage + 1}, {cyc.min():.3g} cycles")

        hist = run_coupled(stage, SampleInputs.from_gearset(gs, sun_only=float(sun_only)), settings,
                           progress=progress, timings=timings, duty=duty_cycle)
    stages = stages_frame(hist)
    profiles = profiles_frame(hist)
    ref = stages[stages["duty_bin"] == 0] if "duty_bin" in stages else stages  # the dynamics at bin 0
    last = ref.iloc[-1]
    summ = {"gearset": gs.name, "wear_model": wear_model.value, "sun_only": sun_only,
            "friction": gs.mesh.friction_coefficient > 0, "stages": int(len(ref)),
            "cycles": float(last["cycles"]),
            "life_cycles": None if np.isnan(hist.life_cycles[0]) else float(hist.life_cycles[0]),
            "hours_per_cycle": duty_cycle.hours_per_cycle if duty_cycle is not None else
            1.0 / (60.0 * gs.operating.input_speed_rpm),
            "duty": None if duty_cycle is None else {"torque_Nm": list(duty_cycle.torque_Nm),
                                                     "speed_rpm": list(duty_cycle.speed_rpm),
                                                     "cycle_fraction": list(duty_cycle.cycle_fraction)},
            "wear_max_m": {f: float(last[f"wear_max_{f}_m"]) for f in FLANK_NAMES},
            # the mass every member lost (docs/model.md section 15)
            "mass_loss_mg": {c[len("mass_loss_"):-len("_mg")]: float(last[c]) for c in ref.columns
                             if c.startswith("mass_loss_")},
            "dte_sp_std_m": {"start": float(ref["dte_sp_m_std"].iloc[0]), "end": float(last["dte_sp_m_std"])},
            "dte_rp_std_m": {"start": float(ref["dte_rp_m_std"].iloc[0]), "end": float(last["dte_rp_m_std"])},
            "failure_mode": str(hist.failure_mode[0]) or None,
            # the planets' load sharing (docs/model.md section 13)
            "load_sharing_factor_sp": {"start": float(ref["load_sharing_factor_sp"].iloc[0]),
                                       "end": float(last["load_sharing_factor_sp"])},
            "settings": {"sun_only": sun_only, **{k: v for k, v in settings.__dict__.items() if not isinstance(v, tuple)}},
            "timings_s": timings}
    if stage.lubricated:  # the oil film (docs/model.md section 14)
        summ["lubrication"] = _film_summary(stage, ref, last)
    if out is not None:
        from .coupled.report import save_run_figures

        out.mkdir(parents=True, exist_ok=True)
        write_parquet(stages, out / "stages.parquet", _metadata(gs))
        write_parquet(profiles, out / "profiles.parquet", _metadata(gs))
        save_run_figures(stage, hist, ref, profiles, out)
        write_json(out / "summary.json", summ)
    if as_json:
        sys.stdout.write(json.dumps(summ) + "\n")
        return
    typer.echo(f"{gs.name}: {summ['stages']} stages to {summ['cycles']:.4g} cycles ({wear_model.value} model"
               f"{', sun only' if sun_only else ''}, friction {'on' if summ['friction'] else 'off'})")
    for f, w in summ["wear_max_m"].items():
        typer.echo(f"  max wear {f:18s} {w * 1e6:8.3f} um")
    typer.echo(f"  DTE std s-p {summ['dte_sp_std_m']['start']:.3e} -> {summ['dte_sp_std_m']['end']:.3e} m, "
               f"r-p {summ['dte_rp_std_m']['start']:.3e} -> {summ['dte_rp_std_m']['end']:.3e} m")
    kg = summ["load_sharing_factor_sp"]
    typer.echo(f"  K_gamma s-p {kg['start']:.4f} -> {kg['end']:.4f}"
               + (f"; life ends on {summ['failure_mode']}" if summ["failure_mode"] else ""))
    ml = summ["mass_loss_mg"]
    typer.echo(f"  mass loss: sun {ml['sun']:.4g} mg, planets {ml['planets']:.4g} mg, ring {ml['ring']:.4g} mg, "
               f"total {ml['total']:.4g} mg")
    if "lubrication" in summ:
        lub = summ["lubrication"]
        typer.echo(f"  oil {lub['lubricant'] or '(unnamed)'} at {lub['temperature_C']:g} C: nu {lub['nu_mm2_per_s']:.4g} "
                   f"mm^2/s, alpha {lub['alpha_Pa_inv'] * 1e9:.3g} 1/GPa; lambda_min {lub['lambda_min']['start']:.3g} -> "
                   f"{lub['lambda_min']['end']:.3g}, asperity share of the sun's load "
                   f"{lub['asperity_load_share']['sun']['start']:.3g} -> {lub['asperity_load_share']['sun']['end']:.3g}")


def _film_summary(stage, ref, last) -> dict:
    """simulate's summary of the oil film: the oil at its temperature, lambda_min and each flank's
    asperity share of the load at the first and the last stage."""
    from .wear.lubrication import oil_at

    oil = stage.gearset.lubricant
    props = oil_at(oil, oil.temperature_C)
    first = ref.iloc[0]
    return {"lubricant": oil.name, "temperature_C": oil.temperature_C,
            **{k: float(v) for k, v in props.items()},
            "lambda_min": {"start": float(first["lambda_min"]), "end": float(last["lambda_min"])},
            "asperity_load_share": {f: {"start": float(first[f"asperity_load_share_{f}"]),
                                        "end": float(last[f"asperity_load_share_{f}"])} for f in FLANK_NAMES}}


@app.command()
@cli_errors
def converge(
    gearset: str = GEARSET_OPT,
    set_: Optional[List[str]] = SET_OPT,
    n_profile: int = _setting("n_profile", "--n-profile"),
    steps_per_period: int = _setting("steps_per_period", "--steps"),
    settle_steps_per_period: int = _setting("settle_steps_per_period", "--settle-steps"),
    max_increment_m: float = _setting("max_increment_m", "--max-increment"),
    lubricated_max_increment_m: float = _setting("lubricated_max_increment_m", "--lubricated-max-increment"),
    first_settle_periods: int = _setting("first_settle_periods", "--first-settle"),
    settle_periods: int = _setting("settle_periods", "--settle"),
    record_periods: int = _setting("record_periods", "--record"),
    stage_update: StageUpdate = _setting("stage_update", "--stage-update"),
    reference: bool = typer.Option(False, help="Also run the reference: 4x the points, 4x the steps, a quarter "
                                               "of the stage (minutes)."),
    study_wear_limit_m: float = typer.Option(CONVERGENCE_WEAR_LIMIT_M, "--wear-limit",
                                             help="The lives' wear limit [m] (the default campaign's): a shorter "
                                                  "limit is reached in fewer stages.",
                                             callback=ranged(_SETTING_RANGES["wear_limit_m"])),
    as_json: bool = JSON_OPT,
):
    """Convergence study of the coupled loop's resolution settings.

    Friction 0.05, 0.10, 0.15, 0.20, 0.30 at one wear coefficient (an exact scale), each setting of
    the base refined alone and all together, and with --reference a run with 4x the points, 4x
    the steps and a quarter of the stage: the largest relative change of life, of the final wear
    profiles and of the s-p DTE std, with the cost (docs/model.md section 10).

    Example: taichi-wear converge --n-profile 161 --steps 512 --json
    """
    from .coupled.convergence import convergence_study, format_table, reference_settings, refinements

    stage = _stage(gearset, set_)
    if not stage.involute:
        raise SpecError("kind", stage.gearset.kind, "wear needs an involute gear set")
    base = _resolution(_W(), locals())
    from pydantic import ValidationError

    from .config import translate

    try:  # every refined setting in its range before any run (the ranges of coupled/settings.py)
        refinements(base)
        ref = reference_settings(base) if reference else None
    except ValidationError as exc:
        e = translate(exc, root="settings")
        raise SpecError(e.key, e.value, f"a refinement of the study's base: {e.reason}") from None
    res = convergence_study(stage, base, ref, study_wear_limit_m)
    if as_json:
        sys.stdout.write(json.dumps(res) + "\n")
        return
    typer.echo(format_table(res))


@app.command()
@cli_errors
def reproduce(
    out: Path = typer.Option(Path("results/chen2023"), help="Directory of the report."),
    # the resolution of the three coupled runs, for a quick check (hidden: the report is
    # the reproduction at the defaults only, and says so otherwise)
    n_profile: int = _setting("n_profile", "--n-profile", hidden=True),
    steps_per_period: int = _setting("steps_per_period", "--steps", hidden=True),
    settle_steps_per_period: int = _setting("settle_steps_per_period", "--settle-steps", hidden=True),
    max_increment_m: float = _setting("max_increment_m", "--max-increment", hidden=True),
    first_settle_periods: int = _setting("first_settle_periods", "--first-settle", hidden=True),
    settle_periods: int = _setting("settle_periods", "--settle", hidden=True),
    record_periods: int = _setting("record_periods", "--record", hidden=True),
):
    """Reproduce the paper's study and report.

    Writes the reproduction report README.md with its figures.

    All flanks / sun only, friction on / off, to 8e4 cycles; each verdict is computed from
    a stated criterion (docs/model.md section 9).

    Example: taichi-wear reproduce --out results/chen2023
    """
    _check_out_dir(out, True, [])
    from .coupled.reproduce import default_settings, run_study, write_report
    from .dynamics.simulate import check_stable_steps

    stage = _stage("chen2023", [])
    check_stable_steps(stage, steps_per_period, "--steps")
    settings = _resolution(default_settings(), locals())
    check_stable_steps(stage, settling_steps(settings), "--settle-steps")
    write_report(run_study(settings, stage), out)
    typer.echo(f"wrote {out / 'README.md'}")


@app.command("planet-sharing")
@cli_errors
def planet_sharing(
    out: Path = typer.Option(Path("results/planet_sharing"), help="Directory of the report."),
    pin_error: float = typer.Option(-20e-6, callback=ranged(L.PIN_ERROR_M), help=_range_help(
        "Tangential pin-position error of planet 0 [m] (negative: behind, the planet takes more).", L.PIN_ERROR_M)),
    # a coarse resolution for a smoke test (hidden: the finding is the study at the defaults)
    quick: bool = typer.Option(False, hidden=True),
):
    """Whether wear evens out the load sharing of the planets.

    One pin error on planet 0, 3 and 4 planets, fixed and floating sun, each planet wearing
    on its own to 8 um or 8e4 cycles: K_gamma against cycles (docs/model.md section 13).

    Example: taichi-wear planet-sharing --out results/planet_sharing
    """
    _check_out_dir(out, True, [])
    from .coupled.planet_sharing import CASES, report, run_study

    settings = _W(cycle_limit=8e4, wear_limit_m=8e-6)
    cases = None
    if quick:  # the 4-planet cases at a coarse resolution: the kernels the other checks compile anyway
        settings = _W(cycle_limit=8e4, wear_limit_m=8e-6, n_profile=21, steps_per_period=128,
                                max_increment_m=4e-6, first_settle_periods=2, settle_periods=1)
        cases = [c for c in CASES if c.startswith("4 planets")]
    for p in report(run_study(settings, pin_error, cases=cases), out):
        typer.echo(f"wrote {p}")


# --batch-size, the old name of --histories-per-shard (hidden; it warns, _histories_per_shard)
OLD_BATCH_SIZE_OPT = typer.Option(None, "--batch-size", callback=ranged(L.HISTORIES_PER_SHARD), hidden=True)


def _histories_per_shard(given: Optional[int], old: Optional[int]) -> Optional[int]:
    """--histories-per-shard, or its old name --batch-size with a warning."""
    if old is None:
        return given
    if given is not None:
        raise SpecError("--batch-size", old, "given with --histories-per-shard, its new name: give one")
    warnings.warn("--batch-size is now --histories-per-shard (it counts coupled histories per shard, not samples)",
                  InputWarning, stacklevel=2)
    return old


def _precision_line(p: dict, budget: int) -> str:
    """One line on a precision stop (``manifest["precision"]``)."""
    if p.get("estimate") is None:
        return (f"precision: no B10 interval within +-{p['target_percent']:g} % "
                f"({p.get('draws', 0)} independent draws, {budget} samples in the spec)")
    lo, hi = ("open" if v is None else f"{v:.5g}" for v in p["ci"])
    verdict = "reached" if p["reached"] else "not reached with every sample of the spec"
    half = "an open interval" if p["half_width_percent"] is None else f"+-{p['half_width_percent']:.3g} %"
    return (f"precision {verdict}: {p['method'].replace('_', '-')} B10 {p['estimate']:.5g} [{lo}, {hi}] cycles, "
            f"{half} (target +-{p['target_percent']:g} %), {p['draws']} independent draws, "
            f"{p['shards_used']} of {p['shards']} shards")


@app.command()
@cli_errors
def campaign(
    spec_path: Path = typer.Argument(..., metavar="SPEC.toml", help="Campaign spec (TOML)."),
    samples: Optional[int] = typer.Option(None, callback=ranged(L.SAMPLES),
                                          help=_range_help("Override the spec's sample count.", L.SAMPLES)),
    out: Path = typer.Option(Path("results"), help="Output root; the result set goes to OUT/<name>/."),
    arch: Arch = typer.Option(Arch.cpu, help="Taichi backend."),
    histories_per_shard: Optional[int] = typer.Option(
        None, callback=ranged(L.HISTORIES_PER_SHARD), help=_range_help(
            "Most coupled histories per shard (one batched Taichi run each; samples that differ in the wear "
            "coefficient alone share one; the first shard holds execution.first_shard_histories, each next "
            "one twice the one before).", L.HISTORIES_PER_SHARD)),
    batch_size: Optional[int] = OLD_BATCH_SIZE_OPT,
    resume: bool = typer.Option(False, help="Finish an interrupted campaign, recomputing missing or damaged shards."),
    overwrite: bool = typer.Option(False, help="Replace an existing result set of this name."),
    scheduler: Optional[str] = typer.Option(None, help="Run shards on a Dask scheduler, tcp://HOST:PORT."),
    workers: Optional[int] = typer.Option(None, callback=ranged(L.WORKERS),
                                          help="Run shards on a local Dask cluster of K worker processes."),
    as_json: bool = typer.Option(False, "--json", help="Print the manifest as one JSON object on stdout."),
    precision: Optional[float] = typer.Option(
        None, callback=ranged(L.PRECISION_PERCENT), help=_range_help(
            "Stop once the B10's 90 % interval is within +- this percentage of it (k-integrated where that "
            "applies, else Kaplan-Meier), checked after each shard; --resume runs the rest.", L.PRECISION_PERCENT)),
):
    """Run a Monte-Carlo wear campaign.

    The result set is written as Parquet under OUT/<name>/.

    Sampled inputs, sharded batched coupled runs; samples.parquet, stages/, manifest.json
    (docs/outputs.md).  One writer at a time per result set.

    Example: taichi-wear campaign campaigns/table3.toml && taichi-wear analyze results/table3
    """
    import time as _time

    from .campaign.run import open_campaign
    from .campaign.spec import load_spec

    if scheduler is not None and workers is not None:
        raise SpecError("--workers", workers, "cannot be combined with --scheduler")
    executor = None
    if scheduler is not None or workers is not None:
        from .campaign.distributed import dask_executor

        executor = dask_executor(scheduler, workers)
    spec, text = load_spec(spec_path, samples, _histories_per_shard(histories_per_shard, batch_size))
    if precision is not None:
        from .campaign.precision import check_precision_allowed

        check_precision_allowed(spec, precision, distributed=executor is not None)
    with open_campaign(spec, text, out, resume=resume, overwrite=overwrite) as run:  # refuses before any work
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        t0 = _time.perf_counter()
        with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[info]}"),
                      TimeRemainingColumn(), console=Console(stderr=True), transient=False) as bar:
            task = bar.add_task(spec.name, total=spec.samples, info="")

            def progress(done, _):
                rate = done / max(_time.perf_counter() - t0, 1e-9)
                bar.update(task, completed=done, info=f"{done:.0f}/{spec.samples} samples, {rate:.2f} samples/s")

            manifest = run.execute(arch.value, progress=progress, executor=executor, precision_percent=precision)
    if as_json:
        sys.stdout.write(json.dumps(manifest) + "\n")
        return
    typer.echo(f"{manifest['samples_run']} samples in {manifest['wall_s']:.1f} s: {manifest['failed']} reached end of "
               f"life, {manifest['diverged']} diverged -> {manifest['directory']}")
    if precision is not None:
        typer.echo(_precision_line(manifest["precision"], manifest["samples"]))


@app.command()
@cli_errors
def update(
    directory: Path = typer.Argument(..., metavar="RESULT_DIR", help="The prior: a campaign result set with stages."),
    observations: Path = typer.Argument(..., metavar="OBSERVATIONS.toml",
                                        help="What was measured on the gearbox (docs/model.md section 11)."),
    out: Optional[Path] = typer.Option(None, help="Output root (default: beside the prior); the posterior goes to "
                                                  "OUT/<name>/."),
    name: Optional[str] = typer.Option(None, help="Name of the posterior result set (default: "
                                                  "<prior>.<observation file stem>)."),
    min_ess: int = typer.Option(_SMC.min_ess, callback=ranged(L.MIN_ESS), help=_range_help(
        "Effective sample size the posterior must reach; below it, resample-move rounds run.", L.MIN_ESS)),
    particles: int = typer.Option(_SMC.particles, callback=ranged(L.PARTICLES), help=_range_help(
        "Particles (campaign samples) of every refinement round.", L.PARTICLES)),
    max_rounds: int = typer.Option(_SMC.max_rounds, callback=ranged(L.MAX_ROUNDS), help=_range_help(
        "Refinement rounds at most.", L.MAX_ROUNDS)),
    seed: int = typer.Option(_SMC.seed, callback=ranged(L.SEED), help="Seed of resampling and proposals."),
    arch: Arch = typer.Option(Arch.cpu, help="Taichi backend."),
    histories_per_shard: Optional[int] = typer.Option(
        None, callback=ranged(L.HISTORIES_PER_SHARD), help=_range_help(
            "Coupled histories per shard of the refinement rounds (default: the prior's).", L.HISTORIES_PER_SHARD)),
    batch_size: Optional[int] = OLD_BATCH_SIZE_OPT,
    resume: bool = typer.Option(False, help="Finish an interrupted update."),
    overwrite: bool = typer.Option(False, help="Replace an existing posterior of this name."),
    as_json: bool = typer.Option(False, "--json", help="Print the manifest as one JSON object on stdout."),
):
    """Remaining life of one gearbox from its observations.

    Likelihood weighting of the campaign's samples by the observations; when too few
    effective samples remain, sequential Monte Carlo rounds (resample-move) run new
    samples through the campaign machinery.  Writes posterior.parquet and manifest.json
    (docs/outputs.md).

    Example: taichi-wear update results/table3 observations.toml && taichi-wear analyze results/table3.observations
    """
    from .updating.run import open_update

    settings = _SMCSettings(min_ess=min_ess, particles=particles, max_rounds=max_rounds, seed=seed)
    with open_update(directory, observations, out, name, settings, _histories_per_shard(histories_per_shard, batch_size),
                     resume, overwrite) as up:
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        console = Console(stderr=True)
        with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[info]}"),
                      TimeElapsedColumn(), console=console, transient=True) as bar:
            task = bar.add_task("refinement round", total=None, info="")

            def progress(done, _):  # samples of the round being run
                bar.update(task, info=f"{done:.0f} samples done")

            def report(r):
                console.print(f"round {r['round']}: temperature {r['temperature']:.3g}, acceptance "
                              f"{r['acceptance']:.2f}, {r['distinct']} distinct particles")

            manifest = up.execute(arch.value, progress=progress, report=report)
    if as_json:
        sys.stdout.write(json.dumps(manifest) + "\n")
        return
    from .updating.report import summary_lines

    typer.echo("\n".join(summary_lines(manifest)))


@app.command()
@cli_errors
def observe(
    source: Path = typer.Argument(..., metavar="STAGES", help="simulate's --out directory or a stages Parquet file."),
    quantity: List[str] = typer.Option(..., help="A stage column to observe (repeatable), e.g. wear_max_sun_m."),
    at: List[float] = typer.Option(..., callback=lambda v: [ranged(L.CYCLE_LIMIT)(x) for x in v],
                                   help="Cycle count of an observation (repeatable)."),
    std: Optional[float] = typer.Option(None, help="Measurement error std in the quantity's SI unit."),
    relative_std: Optional[float] = typer.Option(None, callback=ranged(L.RELATIVE_STD),
                                                 help="Measurement error std relative to the true value."),
    log_std: Optional[float] = typer.Option(None, callback=ranged(L.LOG_SIGMA),
                                            help="A multiplicative error: the std of ln(value), as of a weighed "
                                                 "mass loss (0.3: a factor 1.35 per std)."),
    sample: int = typer.Option(0, min=0, help="Which sample of the stage rows (sample / sample_id)."),
    duty_bin: int = typer.Option(0, min=0, help="With a duty cycle: the bin (operating point) observed."),
    seed: int = typer.Option(0, callback=ranged(L.SEED), help="Seed of the noise."),
    out: Path = typer.Option(..., help="Observation file to write (TOML)."),
    overwrite: bool = typer.Option(False, help="Replace an existing --out file."),
):
    """Synthetic observations of a simulated gearbox.

    Its stage rows at the given cycles plus Gaussian noise.

    A twin experiment's data: each quantity at each cycle count, with Gaussian noise.

    Example: taichi-wear observe results/sim --quantity wear_max_sun_m --at 2e4 --at 4e4 --std 2e-7 --out obs.toml
    """
    import pandas as pd

    from .io import atomic_path
    from .updating.observations import synthesize

    if std is not None and not std > 0:
        raise SpecError("--std", std, "must be > 0")
    if out.exists() and not overwrite:
        raise SpecError("--out", str(out), "exists; pass --overwrite to replace it")
    path = source / "stages.parquet" if source.is_dir() else source
    if not path.is_file():
        raise SpecError("STAGES", str(source), "no stages.parquet there")
    stages = pd.read_parquet(path)
    key = "sample" if "sample" in stages else "sample_id"
    rows = stages[stages[key] == sample]
    if rows.empty:
        raise SpecError("--sample", sample, f"no such {key} in {path}")
    text = synthesize(rows, quantity, at, seed, std=std, relative_std=relative_std, log_std=log_std,
                      description=f"synthetic: {path} {key} {sample}, seed {seed}", duty_bin=duty_bin)
    with atomic_path(out) as tmp:
        tmp.write_text(text)
    typer.echo(f"{len(quantity) * len(at)} observations -> {out}")


@app.command()
@cli_errors
def analyze(
    directory: Path = typer.Argument(..., metavar="DIR", help="A campaign result set, OUT/<name>/."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as one JSON object on stdout."),
    plots: bool = typer.Option(True, "--plots/--no-plots", help="Draw reliability, probability and wear plots."),
):
    """Life analysis of a campaign or posterior result set.

    Writes analysis.md and analysis.json beside the data.

    Kaplan-Meier reliability and B-lives, parametric candidates, sensitivity (docs/outputs.md).

    Example: taichi-wear analyze results/table3
    """
    if (directory / "update.json").is_file():  # a posterior result set (taichi-wear update)
        from .updating.report import analyze_posterior as run_analysis
    else:
        from .campaign.analyze import analyze as run_analysis

    summary = run_analysis(directory, plots)
    if as_json:
        sys.stdout.write(json.dumps(summary) + "\n")
        return
    typer.echo((directory / "analysis.md").read_text())


@app.command()
@cli_errors
def twin(
    out: Path = typer.Option(Path("results/twin"), help="Directory of the study's campaigns, observations and posteriors."),
    truths: int = typer.Option(32, callback=ranged(L.TWIN_TRUTHS), help=_range_help(
        "Known gearboxes drawn from the prior, each observed and updated.", L.TWIN_TRUTHS)),
    prior_samples: int = typer.Option(1024, callback=ranged(L.SAMPLES), help=_range_help(
        "Samples of the prior campaign.", L.SAMPLES)),
    particles: int = typer.Option(256, callback=ranged(L.PARTICLES), help=_range_help(
        "Particles of every refinement round.", L.PARTICLES)),
    min_ess: int = typer.Option(100, callback=ranged(L.MIN_ESS), help=_range_help(
        "Effective sample size each posterior must reach.", L.MIN_ESS)),
    seed: int = typer.Option(2026, callback=ranged(L.SEED), help="Seed of the prior, the truths and the noise."),
    arch: Arch = typer.Option(Arch.cpu, help="Taichi backend."),
    scenario: Optional[list[str]] = typer.Option(
        None, help="A scenario to run (repeat for several): wear, vibration or mass; default all."),
    as_json: bool = JSON_OPT,
):
    """Twin experiments of update on known gearboxes.

    Truths drawn from the prior, observed with noise (sun wear; s-p DTE std alone; weighed mass loss alone), each
    updating the prior: coverage of the 90 % interval of k, narrowing, remaining-life error
    (docs/model.md section 11).  Resumable: finished campaigns and posteriors are kept.

    Example: taichi-wear twin --out results/twin
    """
    _check_out_dir(out, True, [])
    if min_ess > particles:  # refused before two campaigns run, as update would refuse it after
        raise SpecError("--min-ess", min_ess, f"cannot exceed --particles ({particles}): a refinement round of "
                        "that many particles never reaches it")
    from .updating.twin import SCENARIOS, run as run_twin

    for name in scenario or ():
        if name not in SCENARIOS:
            raise SpecError("--scenario", name, f"not one of {', '.join(SCENARIOS)}")
    res = run_twin(out, truths, prior_samples, particles, min_ess, seed, arch.value,
                   log=lambda line: typer.echo(line, err=True),
                   scenarios=tuple(dict.fromkeys(scenario)) if scenario else tuple(SCENARIOS))
    if as_json:
        sys.stdout.write(json.dumps(res) + "\n")
        return
    for name, r in res["scenarios"].items():
        typer.echo(f"{name}: coverage {r['covered']}/{r['n']} = {r['coverage']:.2f} (90 % CI {r['coverage_ci90'][0]:.2f}-"
                   f"{r['coverage_ci90'][1]:.2f}); interval {r['width_ratio_median']:.1f}x narrower (min "
                   f"{r['width_ratio_min']:.1f}x); remaining-life rms error {r['remaining_life_rms_error_posterior']:.4g}"
                   f" vs prior {r['remaining_life_rms_error_prior']:.4g} cycles ({r['remaining_life_error_ratio']:.1f}x)")


@app.command()
@cli_errors
def calibrate(
    spec: Path = typer.Argument(..., metavar="CALIBRATION.toml", help="The prior of k and the weighed wear tests "
                                "(campaigns/rig/dgmk377_example.toml shows the layout)."),
    out: Path = typer.Option(Path("results"), help="Output root; the calibration goes to OUT/<name>/."),
    overwrite: bool = typer.Option(False, help="Replace an existing calibration of this name."),
    twins: int = typer.Option(0, callback=ranged(L.TWIN_TRUTHS_OR_NONE), help=_range_help(
        "Also check the calibration on this many synthetic tests (true k drawn from the prior, weighed with the "
        "tests' errors): the coverage of the 90 % interval.", L.TWIN_TRUTHS_OR_NONE)),
    seed: int = typer.Option(2026, callback=ranged(L.SEED), help="Seed of the synthetic tests (--twins)."),
    as_json: bool = JSON_OPT,
):
    """The wear coefficient from weighed tests on a test pair.

    Each test (an FZG pair at a load stage and speed, its duration, its oil, the mass lost in mg
    with a multiplicative error) is run as the pair's quasi-static wear history; the posterior of k
    is computed on a grid in ln k and written as posterior_k.toml, an [inputs] table a campaign
    spec takes as it is (docs/model.md section 16).

    Example: taichi-wear calibrate campaigns/rig/dgmk377_example.toml
    """
    import os
    import shutil
    import tempfile

    from .testrig import calibrate as cb

    _check_suffix("CALIBRATION.toml", spec, ".toml")
    cal = cb.load_calibration(spec)
    target = out / cal.name
    if target.exists() and not overwrite:
        raise SpecError("--out", str(out), f"already holds {cal.name}; pass --overwrite to replace it")
    _check_out_dir(out, True, [])
    tests = cb.prepare(cal)
    post = cb.posterior(cal, tests)
    twin = cb.twins(cal, twins, seed) if twins else None
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{cal.name}.", suffix=".tmp", dir=out))
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, 0o777 & ~mask)  # mkdtemp makes 0700; results are for everyone to read
    try:  # written whole beside the target, then renamed onto it: never a partial calibration
        record = cb.write(post, cal, tmp, __version__, twin)
        if target.exists():
            old = target.with_name(f".{cal.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            target.rename(old)
            try:
                tmp.rename(target)
            except BaseException:
                old.rename(target)  # the finished calibration back in place
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            tmp.rename(target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if as_json:
        sys.stdout.write(json.dumps(record) + "\n")
        return
    typer.echo("\n".join(cb.report_lines(record)[2:4]))
    if twin:
        typer.echo(f"synthetic tests: the 90 % interval held the true k in {twin['covered']} of {twin['n']} "
                   f"({twin['coverage']:.2f}; binomial 90 % band {twin['binomial_band_90'][0]:.2f}-"
                   f"{twin['binomial_band_90'][1]:.2f})")
    typer.echo(f"wrote {target}/posterior_k.toml (paste it into a campaign spec's [inputs])")


@app.command("wear-test")
@cli_errors
def wear_test(
    pair: str = typer.Option("fzg_c", help="Built-in test pair or pair file (TOML)."),
    overrides: Optional[List[str]] = SET_OPT,
    load_stage: Optional[int] = typer.Option(None, callback=ranged(L.FZG_LOAD_STAGE), help=_range_help(
        "FZG load stage (DIN ISO 14635-1); or --torque.", L.FZG_LOAD_STAGE)),
    torque: Optional[float] = typer.Option(None, callback=ranged(L.INPUT_TORQUE_NM), help=_range_help(
        "Pinion torque [N m]; or --load-stage.", L.INPUT_TORQUE_NM)),
    speed: Optional[float] = typer.Option(None, callback=ranged(L.PITCH_LINE_SPEED_M_PER_S), help=_range_help(
        "Pitch-line speed [m/s] (DGMK 377: 0.05); or --rpm.", L.PITCH_LINE_SPEED_M_PER_S)),
    rpm: Optional[float] = typer.Option(None, callback=ranged(L.INPUT_SPEED_RPM), help=_range_help(
        "Pinion speed [rpm]; or --speed.", L.INPUT_SPEED_RPM)),
    hours: Optional[float] = typer.Option(None, callback=ranged(L.TEST_HOURS), help=_range_help(
        "Test duration [h]; or --cycles.", L.TEST_HOURS)),
    cycles: Optional[float] = typer.Option(None, callback=ranged(L.TEST_CYCLES), help=_range_help(
        "Test duration in pinion revolutions; or --hours.", L.TEST_CYCLES)),
    wear_coefficient: float = typer.Option(..., callback=ranged(L.WEAR_COEFFICIENT_M2_PER_N), help=_range_help(
        "(Boundary) wear coefficient k [m^2/N].", L.WEAR_COEFFICIENT_M2_PER_N)),
    oil: Optional[Path] = typer.Option(None, help="A TOML file with a [lubricant] table (a gear set's) for the test's "
                                                  "oil at its temperature; none: dry."),
    dynamic: bool = typer.Option(False, help="Each stage's pass by the dynamic pair (dynamics.pair) instead of the "
                                             "quasi-static one; for a test at speed."),
    friction: float = typer.Option(0.05, callback=ranged(L.FRICTION_COEFFICIENT), help=_range_help(
        "Friction coefficient of the dynamic pair (--dynamic; boundary lubrication ~0.05-0.1).", L.FRICTION_COEFFICIENT)),
    out: Optional[Path] = typer.Option(None, help="Directory for history.parquet and summary.json."),
    overwrite: bool = typer.Option(False, help="Replace files in --out."),
    as_json: bool = JSON_OPT,
):
    """A wear test on a test rig's pair: the mass each gear loses.

    The quasi-static wear history of the pair (valid at slow-speed tests such as DGMK 377,
    docs/model.md section 16), or with --dynamic the dynamic pair's, to the test's end at the wear
    coefficient given: each gear's mass loss in mg, the deepest wear, lambda_min.

    Example: taichi-wear wear-test --load-stage 12 --speed 0.05 --hours 40 --wear-coefficient 4e-16
    """
    from .config import read_toml
    from .io import json_safe, write_json, write_parquet
    from .testrig import calibrate as cb

    if out is not None:
        _check_out_dir(out, overwrite, ["history.parquet", "summary.json"])
    if (load_stage is None) == (torque is None):
        raise SpecError("--load-stage", load_stage, "give exactly one of --load-stage and --torque")
    if (speed is None) == (rpm is None):
        raise SpecError("--speed", speed, "give exactly one of --speed and --rpm")
    if (hours is None) == (cycles is None):
        raise SpecError("--hours", hours, "give exactly one of --hours and --cycles")
    from .gearset import override_pairs

    try:
        pair_overrides = dict(override_pairs(overrides or []))
    except SpecError as exc:
        raise SpecError("--set", exc.value, exc.reason) from None
    test = {"pair": pair, "load_stage": load_stage, "pinion_torque_Nm": torque, "pitch_line_speed_m_per_s": speed,
            "pinion_speed_rpm": rpm, "hours": hours, "cycles": cycles, "pair_overrides": pair_overrides}
    if oil is not None:
        data, _ = read_toml(oil, "--oil")
        if "lubricant" not in data:
            raise SpecError("--oil", str(oil), "has no [lubricant] table")
        test["lubricant"] = data["lubricant"]
    from .config import validate

    conditions = validate(cb.TestConditions, {k: v for k, v in test.items() if v is not None}, root="wear-test")
    t = cb.prepare_test(0, conditions, "")
    from .testrig.pairs import load_pair, rig_data
    from .testrig.quasistatic import DynamicPass, run_history

    dyn = None
    if dynamic:
        spec = load_pair(pair, conditions.pair_overrides)
        dyn = DynamicPass(rig_data(spec, t.geometry), friction)
    h = run_history(t.geometry, t.material, t.operating, wear_coefficient * t.cycles, max_depth_m=cb.MAX_DEPTH_M,
                    dynamic=dyn)
    if h.tau[-1] < wear_coefficient * t.cycles * (1 - 1e-12):
        raise SpecError("--wear-coefficient", wear_coefficient, f"wears a flank {cb.MAX_DEPTH_M * 1e6:g} um deep before "
                        f"the test's end ({h.tau[-1] / wear_coefficient:.4g} of {t.cycles:.4g} revolutions): the teeth "
                        "are gone")
    m = {k: float(v[-1]) * 1e6 for k, v in h.mass_loss_kg().items()}
    w = np.stack(h.wear_m)[-1]
    summary = {"pair": pair, "pinion_torque_Nm": t.operating.pinion_torque_Nm, "pinion_speed_rpm": t.operating.pinion_speed_rpm,
               "cycles": t.cycles, "wear_coefficient_m2_per_N": wear_coefficient, "mass_loss_mg": m,
               "wear_max_m": {"pinion": float(w[0].max()), "wheel": float(w[1].max())},
               "lambda_min": float(min(h.lambda_min)) if t.operating.film > 0 else None, "stages": len(h.tau) - 1,
               "pass": "dynamic" if dynamic else "quasi-static", "friction_coefficient": friction if dynamic else None,
               "taichi_wear_version": __version__}
    if out is not None:
        write_parquet(h.frame(wear_coefficient), out / "history.parquet")
        write_json(out / "summary.json", json_safe(summary))
    if as_json:
        sys.stdout.write(json.dumps(json_safe(summary)) + "\n")
        return
    lam = "" if summary["lambda_min"] is None else f", lambda_min {summary['lambda_min']:.3g}"
    typer.echo(f"{pair} at {t.operating.pinion_torque_Nm:g} N m, {t.operating.pinion_speed_rpm:.4g} rpm, {t.cycles:.4g} "
               f"revolutions: mass loss pinion {m['pinion']:.4g} mg, wheel {m['wheel']:.4g} mg, total {m['total']:.4g} mg; "
               f"deepest wear {1e6 * w[0].max():.3g} um (pinion), {1e6 * w[1].max():.3g} um (wheel){lam}")


def main() -> None:  # pragma: no cover
    app()


if __name__ == "__main__":  # pragma: no cover
    app()
