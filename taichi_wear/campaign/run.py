"""Sharded execution of a campaign: open it (physics check, lock, record), run the shards not
finished yet here or on an executor, and write the result set (:mod:`.resultset`).

Jobs, one module each: what to run (:mod:`.plan`), one shard (:mod:`.shard`), the files and
their life cycle (:mod:`.resultset`), and here the execution.
"""

from __future__ import annotations

import contextlib
import functools
import time

import numpy as np

from ..errors import SpecError
from .plan import check_campaign, resolved, shard_members, spec_hash
from .resultset import (ResultSet, ResultSetLock, check_output_root, start_or_resume, write_manifest,
                        write_shard)
from .shard import run_shard
from .spec import CampaignSpec


def prepare(spec: CampaignSpec, spec_text: str, out_root, resume: bool, overwrite: bool,
            rs: ResultSet | None = None) -> tuple[ResultSet, dict]:
    """Check the output directory against ``resume`` / ``overwrite`` and record the spec
    (``campaign.json``, :func:`start_or_resume`).  Call it holding the result set's
    :class:`ResultSetLock`."""
    res = resolved(spec)
    rs = rs or ResultSet(check_output_root(out_root), spec.name)
    record = {"spec_hash": spec_hash(res), "spec_resolved": res, "spec_given": spec_text}
    start_or_resume(rs, "campaign.json", record, "spec_hash", resume, overwrite, "campaign", owned_by=("manifest.json",))
    return rs, res


def _local_results(res: dict, todo: list[int], arch: str, on_stage, stage=None):
    """Run the shards one after another in this process, on the campaign's checked ``stage``."""
    for i in todo:
        yield i, run_shard(res, i, arch, lambda st, c, a, i=i: on_stage(i, c, a), stage=stage)


class Campaign:
    """A prepared campaign whose result set this process holds the lock of."""

    def __init__(self, spec: CampaignSpec, spec_text: str, rs: ResultSet, res: dict, stage=None):
        self.spec, self.spec_text, self.rs, self.res = spec, spec_text, rs, res
        self.stage = stage  # the checked stage (check_campaign), reused by the shards run here

    def execute(self, arch: str = "cpu", progress=None, executor=None, precision_percent: float | None = None) -> dict:
        """Run the shards not finished yet and write samples.parquet and the manifest.

        ``executor(res, todo, arch, on_stage)`` yields ``(shard, run_shard result)`` as shards
        finish, in any order; the default runs them here one after another
        (:mod:`taichi_wear.campaign.distributed` maps them onto a Dask cluster).  Whatever the
        executor, only complete shards are written, each atomically, by this process.
        Finished shards are checked first (:meth:`ResultSet.verified_shards`): a shard
        damaged by a crash or a full disk is computed again.

        ``precision_percent``: a precision stop (:mod:`.precision`; here, one shard after
        another): the B10's interval is checked on the finished shards before the first shard
        runs and after each, and the campaign stops once it is within +- that percentage of
        the B10.  samples.parquet then holds the finished shards, the manifest says
        ``"status": "precision_reached"`` with what was reached, and ``--resume`` runs the rest.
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

        stop = None if precision_percent is None else _PrecisionStop(spec, precision_percent, rs, done)
        if executor is None:
            init(arch)
            executor = functools.partial(_local_results, stage=self.stage)
        report()
        if stop is not None and stop.reached():
            todo = []
        for i, (samples, stages, profiles, timings) in executor(res, todo, arch, on_stage):
            write_shard(rs, res, i, samples, stages, profiles)
            partial.pop(i, None)
            n_done += size[i]
            info[i] = {"shard": i, "samples": span(i), "n_samples": size[i],
                       "file": str(rs.shard_file(i).relative_to(rs.dir)), **timings}
            if i in rejected:
                info[i]["recomputed_because"] = rejected[i]
            report()
            if stop is not None and stop.add(i, samples):
                break
        shard_info = [info[i] for i in sorted(info)]
        extra = None if stop is None else stop.record(len(members))
        return write_manifest(rs, res, self.spec_text, arch, shard_info, time.perf_counter() - t0,
                              extra) | {"directory": str(rs.dir)}


class _PrecisionStop:
    """The precision stop of :meth:`Campaign.execute` (:mod:`.precision`): the samples of the
    finished shards and the B10 check on them."""

    def __init__(self, spec: CampaignSpec, precision_percent: float, rs: ResultSet, done: set[int]):
        import pandas as pd

        self.spec, self.target = spec, float(precision_percent)
        self.parts = {i: pd.read_parquet(rs.shard_file(i)) for i in sorted(done)}
        self.check = None
        self._update()

    def _update(self):
        import pandas as pd

        from .precision import b10_precision

        self.check = b10_precision(pd.concat(list(self.parts.values()), ignore_index=True),
                                   self.spec) if self.parts else None

    def reached(self) -> bool:
        from .precision import reached

        return reached(self.check, self.target)

    def add(self, shard: int, samples) -> bool:
        """Count a finished shard; True when the target is reached."""
        self.parts[shard] = samples
        self._update()
        return self.reached()

    def record(self, n_shards: int) -> dict:
        """What the manifest says of the stop."""
        c = dict(self.check or {})
        if "half_width_percent" in c and not np.isfinite(c["half_width_percent"]):
            c["half_width_percent"] = None  # an open interval (JSON has no infinity)
        return {"precision": {"target_percent": self.target, "reached": self.reached(),
                              "shards_used": len(self.parts), "shards": n_shards, **c}}


@contextlib.contextmanager
def open_campaign(spec: CampaignSpec, spec_text: str, out_root="results", resume: bool = False,
                  overwrite: bool = False):
    """Check the campaign's physics (:func:`check_campaign`), lock the result set
    ``out_root/<name>/``, check it against ``resume`` / ``overwrite`` and record the spec
    (every refusal before any work starts), and yield a
    :class:`Campaign` to execute; the lock is held until the block ends."""
    rs = ResultSet(check_output_root(out_root), spec.name)
    if resume and overwrite:
        raise SpecError("resume", True, "cannot be combined with --overwrite")
    stage = check_campaign(spec)  # the physics, once, before anything is written
    with ResultSetLock(rs):
        rs, res = prepare(spec, spec_text, out_root, resume, overwrite, rs=rs)
        yield Campaign(spec, spec_text, rs, res, stage)


def run_campaign(spec: CampaignSpec, spec_text: str, out_root="results", arch: str = "cpu",
                 resume: bool = False, overwrite: bool = False, progress=None, executor=None) -> dict:
    """Run (or finish, with ``resume``) a campaign: :func:`open_campaign`, then
    :meth:`Campaign.execute`."""
    with open_campaign(spec, spec_text, out_root, resume, overwrite) as c:
        return c.execute(arch, progress, executor)
