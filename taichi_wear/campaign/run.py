"""Sharded execution of a campaign and its result set.

Each shard is one pure function of (resolved spec, shard index), :func:`run_shard`, so an
executor can map shards to processes or machines.  A shard's files are written under
temporary names and renamed when complete; the per-shard sample file is written last and
marks the shard done.  ``samples.parquet`` and ``manifest.json`` are written when every
shard is done, the manifest last.

Layout of ``OUT/<name>/``: ``samples.parquet``, ``stages/part-<shard>.parquet``,
``profiles/part-<shard>.parquet`` (if kept), ``shards/samples-<shard>.parquet``,
``campaign.json`` (the resolved spec, written first, for --resume), ``manifest.json``.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import platform
import shutil
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import NO_VALUE, InputWarning, SpecError
from .design import build_design, check_drawn_values
from .spec import CampaignSpec, gearset_error, gearset_location, gearset_of, parse_spec


def resolved(spec: CampaignSpec) -> dict:
    """The spec with every default filled in, as plain JSON data."""
    return spec.model_dump(mode="json")


def spec_hash(res: dict) -> str:
    return hashlib.sha256(json.dumps(res, sort_keys=True).encode()).hexdigest()[:16]


def histories(spec: CampaignSpec, design: pd.DataFrame | None = None) -> np.ndarray:
    """[samples] the design row whose coupled history each sample reads (:mod:`.histories`: k is
    an exact scale, so rows that differ in k alone share one)."""
    from .histories import history_of

    design = build_design(spec) if design is None else design
    return history_of(design, list(spec.inputs), spec.life.cycle_limit, k_free_horizon(spec))


def shard_members(spec: CampaignSpec, history: np.ndarray | None = None) -> list[np.ndarray]:
    """The sample ids of every shard: ``execution.batch_size`` coupled histories each and the
    samples that read them (:func:`taichi_wear.campaign.histories.shard_members`)."""
    from .histories import shard_members as members

    return members(histories(spec) if history is None else history, spec.execution.batch_size)


def versions() -> dict:
    import pyarrow
    import scipy

    from .. import __version__
    from ..backend import ti

    return {"taichi_wear": __version__, "taichi": ".".join(map(str, ti.__version__)), "numpy": np.__version__,
            "pandas": pd.__version__, "pyarrow": pyarrow.__version__, "scipy": scipy.__version__,
            "python": platform.python_version()}


def _settings(spec: CampaignSpec):
    from ..coupled.loop import WearSettings

    sim, life = spec.simulation, spec.life
    return WearSettings(
        wear_model=sim.wear_model, cycle_limit=life.cycle_limit, wear_limit_m=life.wear_limit_m,
        flank_wear_limits_m=(life.wear_limit_sun_m, life.wear_limit_planet_m, life.wear_limit_planet_m,
                             life.wear_limit_ring_m),
        dte_std_growth=life.dte_std_growth, max_increment_m=sim.max_increment_m, n_profile=sim.n_profile,
        first_settle_periods=sim.first_settle_periods, settle_periods=sim.settle_periods,
        record_periods=sim.record_periods, steps_per_period=sim.steps_per_period,
        stage_update=sim.stage_update,
        # the stages follow the wear alone: milestones are read from the history (campaign.histories)
        milestones=(), k_free_horizon_m2_per_N=k_free_horizon(spec))


def k_free_horizon(spec: CampaignSpec) -> float | None:
    """The k-free horizon Lambda_max [m^2/N x rev] up to which every sample runs (docs/model.md
    section 12): ``[life] k_free_horizon_m2_per_N`` where given, else cycle_limit x the
    largest wear coefficient the spec draws (:func:`taichi_wear.campaign.kscale.k_free_horizon`:
    a sample still alive there adds < 1e-6 to the life distribution within the cycle limit).
    None where k is not sampled, or sampled in a grid with the other inputs: the run stops at
    the cycle limit as before."""
    from . import kscale

    if spec.life.k_free_horizon_m2_per_N is not None:
        return spec.life.k_free_horizon_m2_per_N
    dist = spec.inputs.get(kscale.K_INPUT)
    if dist is None or dist.distribution in ("fixed", "grid"):
        return None
    if dist.distribution == "listed":  # a design made elsewhere: up to its largest k
        return spec.life.cycle_limit * max(dist.values)
    return kscale.k_free_horizon(kscale.k_distribution(dist), spec.life.cycle_limit)


def stage_of(spec: CampaignSpec):
    """The campaign's :class:`~taichi_wear.stage.Stage` (its gear set's physics check; a
    SpecError names the spec key)."""
    from ..stage import Stage

    gs = gearset_of(spec)
    try:
        return Stage.build(gs)
    except SpecError as exc:
        raise gearset_error(spec, exc) from None


def check_campaign(spec: CampaignSpec):
    """The physics check of a campaign, run once when it opens, before anything is written:
    the stage builds, a sampled pin error names a planet the set has (and a warning says which
    of the gear set's pin errors it replaces), a sampled relief scale
    has a relief to scale, RK4 is stable at the
    slowest operating point, and every value the distributions draw lies in its input's
    physical range.  Returns the stage."""
    from ..dynamics.simulate import check_stable_steps

    from ..stage import PIN_INPUT

    stage = stage_of(spec)
    N = stage.n_planets
    for key in spec.inputs:
        m = PIN_INPUT.match(key)
        if not m:
            continue
        if int(m["n"]) >= N:
            raise SpecError(f"inputs.{key}", NO_VALUE, f"no planet {m['n']}: the gear set {stage.gearset.name!r} has {N} "
                            f"planets (pin inputs pin_{m['dir']}_p0_m ... pin_{m['dir']}_p{N - 1}_m)")
        field = f"pin_{m['dir']}_m"
        given = getattr(stage.gearset.errors, field)
        if given:  # the per-sample input replaces the gear set's value for its planet: say so
            n = int(m["n"])
            warnings.warn(f"inputs.{key} replaces {gearset_location(spec, f'errors.{field}')}[{n}] = {given[n]:g} m "
                          f"(planet {n}) in every sample", InputWarning, stacklevel=2)
    if "relief_scale" in spec.inputs and not stage.has_relief:
        raise SpecError("inputs.relief_scale", NO_VALUE,
                        "the gear set has no profile modifications to scale ([modifications] in the gear set)")
    slowest = min(b.speed_rpm for b in spec.duty.bin) if spec.duty is not None else None
    check_stable_steps(stage, spec.simulation.steps_per_period, "simulation.steps_per_period", speed_rpm=slowest)
    check_drawn_values(spec)
    return stage


def run_shard(resolved_spec: dict, shard: int, arch: str = "cpu", progress=None):
    """Run shard ``shard``: (samples, stages, profiles or None, timings) DataFrames/dict.

    The shard integrates its coupled histories once each, in k-free time, and every one of its
    samples reads its answers from its history with its own wear coefficient
    (:mod:`taichi_wear.campaign.histories`)."""
    from ..coupled.loop import profiles_frame, run_coupled, stages_frame
    from ..stage import SampleInputs
    from .histories import milestone_columns

    spec = parse_spec(resolved_spec)
    stage = stage_of(spec)
    full = build_design(spec)
    history = histories(spec, full)
    ids = shard_members(spec, history)[shard]
    design = full.iloc[ids].reset_index(drop=True)
    heads = np.unique(history[ids])                  # the histories this shard integrates
    rows = np.searchsorted(heads, history[ids])      # each sample's history
    B = len(design)
    columns = lambda d: {k: d[k].to_numpy() for k in spec.inputs}  # noqa: E731
    inputs = SampleInputs.from_gearset(stage.gearset, B, **columns(design))
    timings: dict = {"histories": int(len(heads))}
    t0 = time.perf_counter()
    duty = spec.duty.cycle() if spec.duty is not None else None
    hist = run_coupled(stage, SampleInputs.from_gearset(stage.gearset, len(heads), **columns(full.iloc[heads])),
                       _settings(spec), precision=spec.simulation.precision, arch=arch, progress=progress,
                       timings=timings, duty=duty)
    timings["wall_s"] = time.perf_counter() - t0
    k = inputs.wear_coefficient_m2_per_N
    # a history in k-free time lam; a sample's cycles are lam / k, as in the loop (coupled.loop)
    lam_end = hist.k_cycles[-1][rows]
    eol = ~np.isnan(hist.life_cycles[rows])             # an end of life within the k-free end
    end_cycles = lam_end / k
    life = np.where(eol, end_cycles, np.nan)
    stages = stages_frame(hist)
    per = pd.DataFrame({"sample_id": design["sample_id"].to_numpy(), "sample": rows, "_k": k})
    stages = per.merge(stages, on="sample", how="inner", sort=False)
    stages["cycles"] = stages["k_cycles_m2_per_N"] / stages["_k"]
    stages = stages.sort_values(["stage", "sample_id"], kind="stable").drop(columns=["sample", "_k"])
    stages = stages.reset_index(drop=True)
    samples = design.copy()
    limit = spec.life.cycle_limit
    failed = eol & (life <= limit * (1 + 1e-12))        # ... within the cycle limit (to rounding)
    samples["life_cycles"] = np.where(failed, life, np.minimum(end_cycles, limit))
    samples["life_hours"] = samples["life_cycles"] * duty.hours_per_cycle if duty is not None else \
        samples["life_cycles"] / (inputs.input_speed_rpm * 60.0)
    samples["censored"] = ~failed
    mode = hist.failure_mode[rows]
    samples["failure_mode"] = pd.array(np.where(failed, mode, "").astype(str), dtype="string")
    samples["k_life_m2_per_N"] = k * np.where(eol, life, end_cycles)  # Lambda = k x cycles
    samples["k_life_censored"] = ~eol
    samples["k_life_failure_mode"] = pd.array(np.where(eol, mode, "").astype(str), dtype="string")
    samples["status"] = pd.array(np.where(hist.diverged[rows], "diverged", "ok"), dtype="string")
    samples["stages"] = design["sample_id"].map(stages["sample_id"].value_counts()).fillna(0).astype(np.int64)
    # the planets' load sharing of the unworn set (docs/model.md section 13)
    first = stages[stages["stage"] == 0].drop_duplicates("sample_id").set_index("sample_id")
    samples["load_sharing_factor_sp_initial"] = design["sample_id"].map(first["load_sharing_factor_sp"]).to_numpy(float)
    for col, v in milestone_columns(hist, rows, k, spec.outputs.milestones, limit).items():
        samples[col] = v
    profiles = None
    if spec.outputs.profiles:
        profiles = profiles_frame(hist)
        keep = profiles.groupby(["sample", "stage", "flank"]).cumcount() % spec.outputs.profile_decimation == 0
        profiles = per.merge(profiles[keep], on="sample", how="inner", sort=False)
        lam_stage = np.stack(hist.k_cycles)[profiles["stage"].to_numpy(), profiles["sample"].to_numpy()]
        profiles["cycles"] = lam_stage / profiles["_k"].to_numpy()
        profiles = profiles.sort_values(["stage", "sample_id"], kind="stable").drop(columns=["sample", "_k"])
        profiles = profiles.reset_index(drop=True)
    return samples, stages, profiles, timings


class ResultSet:
    """The directory of one campaign's results, ``OUT/<name>/``."""

    def __init__(self, root: Path, name: str):
        root = Path(root).resolve()
        self.root = root
        self.dir = (root / name).resolve()
        if self.dir.parent != root:  # the spec's name pattern already forbids this
            raise SpecError("name", name, "must not leave the output root")

    @property
    def lock_file(self) -> Path:
        """Beside the result set (``--overwrite`` deletes the set while its lock is held)."""
        return self.root / f".{self.dir.name}.lock"

    def shard_file(self, shard: int) -> Path:
        return self.dir / "shards" / f"samples-{shard:05d}.parquet"

    def part_file(self, kind: str, shard: int) -> Path:
        """``stages`` or ``profiles`` part of a shard."""
        return self.dir / kind / f"part-{shard:05d}.parquet"

    def done_shards(self) -> set[int]:
        out = set()
        for p in (self.dir / "shards").glob("samples-*.parquet"):
            tag = p.stem.split("-", 1)[1]
            if tag.isdigit():  # ignore foreign files
                out.add(int(tag))
        return out

    def remove_temporaries(self) -> list[Path]:
        """Delete the temporary files a killed writer left (``io.atomic_path`` names them
        ``.<target>.<random>.tmp``); only the lock holder may call this."""
        stale = [p for p in self.dir.rglob(".*.tmp") if p.is_file()]
        for p in stale:
            p.unlink()
        return stale

    def verified_shards(self, res: dict, members: list[np.ndarray]) -> tuple[set[int], dict[int, str]]:
        """The finished shards whose files are readable and hold what they should (their
        sample ids, this spec, the stage and profile parts the outputs ask for), and the
        reason each other shard file was rejected; rejected shards' files are deleted so
        that the shard is computed again."""
        import pyarrow.parquet as pq

        good, bad = set(), {}
        want = spec_hash(res)
        for i in sorted(self.done_shards()):
            try:
                if i >= len(members):
                    raise ValueError("shard index beyond the spec's shards")
                want_ids = members[i].tolist()
                table = pq.read_table(self.shard_file(i))
                meta = table.schema.metadata or {}
                spec = json.loads(meta.get(b"taichi_wear_spec", b"null"))
                if spec is None or spec_hash(spec) != want:
                    raise ValueError("written for another spec")
                ids = table.column("sample_id").to_pylist()
                if ids != want_ids:
                    raise ValueError(f"holds samples {ids[:3]}... instead of {want_ids[:3]}...")
                for kind, wanted in (("stages", res["outputs"]["stages"]), ("profiles", res["outputs"]["profiles"])):
                    if wanted:
                        part = pq.read_table(self.part_file(kind, i), columns=["sample_id"]).column("sample_id")
                        if len(part) and not set(part.to_pylist()) <= set(want_ids):
                            raise ValueError(f"{kind} part holds samples of another shard")
                good.add(i)
            except (ValueError, KeyError, OSError) as exc:  # unreadable (ArrowInvalid is a ValueError) or inconsistent
                if isinstance(exc, OSError) and not isinstance(exc, FileNotFoundError):
                    raise  # a transient I/O error (permissions, NFS) is no reason to delete a shard
                bad[i] = f"{type(exc).__name__}: {exc}"
                for f in (self.shard_file(i), self.part_file("stages", i), self.part_file("profiles", i)):
                    f.unlink(missing_ok=True)
        return good, bad


class ResultSetLock:
    """One writer at a time per result set, and no writer while it is read as a prior: an
    ``flock`` on ``OUT/.<name>.lock``, exclusive for a writer (a campaign, an update's
    posterior) and shared for a reader (``taichi-wear update`` holds one on its prior for its
    whole run, so that ``campaign --overwrite`` cannot replace the prior under it).  The
    kernel releases it when the holder exits or is killed, so a crash never leaves a lock
    behind to block ``--resume``.  ``what`` names the holder in the refusal."""

    def __init__(self, rs: ResultSet, what: str = "campaign", shared: bool = False):
        self.path = rs.lock_file
        self.rs = rs
        self.what = what
        self.shared = shared
        self.fd = None

    def __enter__(self):
        import fcntl

        if self.shared and not self.rs.dir.is_dir():
            return self  # no result set to read (the reader refuses it); no lock file beside nothing
        if not self.shared:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError:
            if not self.shared:
                raise
            try:  # a prior in a directory this user cannot write: its lock file as it is, if there is one
                fd = os.open(self.path, os.O_RDONLY)
            except OSError:
                return self  # no lock file and none can be made: no campaign of this user can write there
        try:
            fcntl.flock(fd, (fcntl.LOCK_SH if self.shared else fcntl.LOCK_EX) | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 64).decode(errors="replace").strip() or "?"
            readers = False
            if not self.shared:  # held shared (by readers only) if a shared lock can still be had
                try:
                    fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
                    readers = True
                except BlockingIOError:
                    pass
            os.close(fd)
            if readers:
                raise SpecError("out_root", str(self.rs.dir), "a taichi-wear update is reading this result set as "
                                f"its prior; wait for it to finish before the {self.what} replaces or changes it, or "
                                "choose another output") from None
            if self.shared:
                raise SpecError("directory", str(self.rs.dir), f"another taichi-wear campaign (pid {holder}) is "
                                "writing this result set; wait for it to finish") from None
            raise SpecError("out_root", str(self.rs.dir), f"another taichi-wear {self.what} (pid {holder}) is writing "
                            "this result set; wait for it to finish or choose another output") from None
        if not self.shared:  # the writer's pid, for the refusal of another (readers leave it alone)
            os.ftruncate(fd, 0)
            os.write(fd, str(os.getpid()).encode())
        self.fd = fd
        return self

    def __exit__(self, *exc):
        import fcntl

        if self.fd is not None:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
            self.fd = None


def start_or_resume(rs: ResultSet, record_name: str, record: dict, hash_key: str, resume: bool, overwrite: bool,
                    what: str, owned_by=()) -> bool:
    """The life cycle of a result set, for every kind (campaigns, posteriors): create it and
    write its record (``record_name``, the JSON that ``--resume`` checks), or with
    ``overwrite`` replace a result set of this kind (one holding ``record_name`` or a file of
    ``owned_by``; anything else is refused, never deleted), or with ``resume`` go on with the
    one whose record has the same ``record[hash_key]``.  Call it holding the
    :class:`ResultSetLock`.  Returns whether an existing result set is resumed."""
    from ..io import atomic_path

    if resume and overwrite:
        raise SpecError("resume", True, "cannot be combined with --overwrite")
    if rs.dir.exists() and not rs.dir.is_dir():
        raise SpecError("out_root", str(rs.dir), "exists and is not a directory")
    if rs.dir.is_dir():
        rs.remove_temporaries()  # a writer killed while writing its record leaves only its temporary
    exists = rs.dir.exists() and any(rs.dir.iterdir())
    if exists and overwrite:
        if not any((rs.dir / f).is_file() for f in (record_name, *owned_by)):
            raise SpecError("overwrite", str(rs.dir), f"not a taichi-wear {what} result set; refusing to delete it")
        shutil.rmtree(rs.dir)
        exists = False
    if exists and not resume:
        raise SpecError("out_root", str(rs.dir), "holds a result set already; pass --resume or --overwrite")
    if exists:
        try:
            old = json.loads((rs.dir / record_name).read_text())
        except (OSError, ValueError):
            raise SpecError("resume", str(rs.dir), f"no readable {record_name}: not resumable, use --overwrite") from None
        if old.get(hash_key) != record[hash_key]:
            raise SpecError("resume", str(rs.dir), f"the {what} differs from the interrupted one (its inputs or settings)")
        return True
    rs.dir.mkdir(parents=True, exist_ok=True)
    with atomic_path(rs.dir / record_name) as tmp:
        tmp.write_text(json.dumps(record, indent=2))
    return False


def _meta(res: dict, extra: dict | None = None) -> dict:
    meta = {"taichi_wear_spec": res, "taichi_wear_versions": versions()}
    meta.update(extra or {})
    return meta


def write_shard(rs: ResultSet, res: dict, shard: int, samples, stages, profiles) -> None:
    from ..io import write_parquet

    meta = _meta(res, {"shard": str(shard)})
    if stages is not None and res["outputs"]["stages"]:
        write_parquet(stages, rs.part_file("stages", shard), meta)
    if profiles is not None:
        write_parquet(profiles, rs.part_file("profiles", shard), meta)
    write_parquet(samples, rs.shard_file(shard), meta)  # last: marks the shard complete


def _check_output_root(out_root) -> Path:
    root = Path(out_root)
    for parent in [root, *root.parents]:
        if parent.exists():
            if not parent.is_dir():
                raise SpecError("out_root", str(root), f"{parent} exists and is not a directory")
            break
    return root


def prepare(spec: CampaignSpec, spec_text: str, out_root, resume: bool, overwrite: bool,
            rs: ResultSet | None = None) -> tuple[ResultSet, dict]:
    """Check the output directory against ``resume`` / ``overwrite`` and record the spec
    (``campaign.json``, :func:`start_or_resume`).  Call it holding the result set's
    :class:`ResultSetLock`."""
    res = resolved(spec)
    rs = rs or ResultSet(_check_output_root(out_root), spec.name)
    record = {"spec_hash": spec_hash(res), "spec_resolved": res, "spec_given": spec_text}
    start_or_resume(rs, "campaign.json", record, "spec_hash", resume, overwrite, "campaign", owned_by=("manifest.json",))
    return rs, res


def fitted_inputs(spec: CampaignSpec) -> dict:
    """The distributions that ``distribution = "fit"`` inputs were fitted to, as parameters."""
    return {k: d.fitted().model_dump() for k, d in spec.inputs.items() if d.distribution == "fit"}


def finish(rs: ResultSet, res: dict, spec_text: str, arch: str, shard_info: list, wall_s: float) -> dict:
    """Combine the shard sample files into samples.parquet, then write the manifest."""
    from ..io import atomic_path, write_parquet

    spec = parse_spec(res)
    n = len(shard_members(spec))
    parts = [pd.read_parquet(rs.shard_file(i)) for i in range(n)]
    samples = pd.concat(parts, ignore_index=True).sort_values("sample_id", kind="stable").reset_index(drop=True)
    write_parquet(samples, rs.dir / "samples.parquet", _meta(res))
    manifest = {"name": res["name"], "status": "complete", "spec_given": spec_text, "spec_resolved": res,
                "spec_hash": spec_hash(res), "versions": versions(), "seed": res["seed"], "arch": arch,
                "samples": res["samples"], "wall_s": wall_s, "shards": shard_info,
                "failed": int((~samples["censored"]).sum()), "diverged": int((samples["status"] != "ok").sum()),
                "fitted_inputs": fitted_inputs(spec), "k_free_horizon_m2_per_N": k_free_horizon(spec)}
    with atomic_path(rs.dir / "manifest.json") as tmp:
        tmp.write_text(json.dumps(manifest, indent=2))
    return manifest


def _local_results(res: dict, todo: list[int], arch: str, on_stage):
    """Run the shards one after another in this process."""
    for i in todo:
        yield i, run_shard(res, i, arch, lambda st, c, a, i=i: on_stage(i, c, a))


class Campaign:
    """A prepared campaign whose result set this process holds the lock of."""

    def __init__(self, spec: CampaignSpec, spec_text: str, rs: ResultSet, res: dict):
        self.spec, self.spec_text, self.rs, self.res = spec, spec_text, rs, res

    def execute(self, arch: str = "cpu", progress=None, executor=None) -> dict:
        """Run the shards not finished yet and write samples.parquet and the manifest.

        ``executor(res, todo, arch, on_stage)`` yields ``(shard, run_shard result)`` as shards
        finish, in any order; the default runs them here one after another
        (:mod:`taichi_wear.campaign.distributed` maps them onto a Dask cluster).  Whatever the
        executor, only complete shards are written, each atomically, by this process.
        Finished shards are checked first (:meth:`ResultSet.verified_shards`): a shard
        damaged by a crash or a full disk is computed again.
        """
        from ..backend import init

        spec, rs, res = self.spec, self.rs, self.res
        rs.remove_temporaries()
        members = shard_members(spec)
        size = [len(m) for m in members]
        span = lambda i: [int(members[i][0]), int(members[i][-1]) + 1]  # noqa: E731  first and last + 1 sample id
        done, rejected = rs.verified_shards(res, members)
        todo = [i for i in range(len(members)) if i not in done]
        info = {i: {"shard": i, "samples": span(i), "n_samples": size[i], "skipped": True} for i in done}
        t0 = time.perf_counter()
        n_done = sum(size[i] for i in done)
        partial: dict[int, float] = {}
        limit = spec.life.cycle_limit

        def report():
            if progress:
                progress(n_done + sum(partial.values()), None)

        def on_stage(i, cycles, active):
            partial[i] = float(np.mean(np.where(active, np.minimum(cycles / limit, 1.0), 1.0))) * size[i]
            report()

        if executor is None:
            init(arch)
            executor = _local_results
        report()
        for i, (samples, stages, profiles, timings) in executor(res, todo, arch, on_stage):
            write_shard(rs, res, i, samples, stages, profiles)
            partial.pop(i, None)
            n_done += size[i]
            info[i] = {"shard": i, "samples": span(i), "n_samples": size[i],
                       "file": str(rs.shard_file(i).relative_to(rs.dir)), **timings}
            if i in rejected:
                info[i]["recomputed_because"] = rejected[i]
            report()
        shard_info = [info[i] for i in sorted(info)]
        return finish(rs, res, self.spec_text, arch, shard_info, time.perf_counter() - t0) | {"directory": str(rs.dir)}


@contextlib.contextmanager
def open_campaign(spec: CampaignSpec, spec_text: str, out_root="results", resume: bool = False,
                  overwrite: bool = False):
    """Check the campaign's physics (:func:`check_campaign`), lock the result set
    ``out_root/<name>/``, check it against ``resume`` / ``overwrite`` and record the spec
    (every refusal before any work starts), and yield a
    :class:`Campaign` to execute; the lock is held until the block ends."""
    rs = ResultSet(_check_output_root(out_root), spec.name)
    if resume and overwrite:
        raise SpecError("resume", True, "cannot be combined with --overwrite")
    check_campaign(spec)  # the physics, once, before anything is written
    with ResultSetLock(rs):
        rs, res = prepare(spec, spec_text, out_root, resume, overwrite, rs=rs)
        yield Campaign(spec, spec_text, rs, res)


def run_campaign(spec: CampaignSpec, spec_text: str, out_root="results", arch: str = "cpu",
                 resume: bool = False, overwrite: bool = False, progress=None, executor=None) -> dict:
    """Run (or finish, with ``resume``) a campaign: :func:`open_campaign`, then
    :meth:`Campaign.execute`."""
    with open_campaign(spec, spec_text, out_root, resume, overwrite) as c:
        return c.execute(arch, progress, executor)
