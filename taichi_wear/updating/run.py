"""``taichi-wear update``: the posterior of a campaign given observations of one gearbox,
as a result set beside the prior one (docs/model.md section 11, docs/outputs.md).

Layout of ``OUT/<name>/``: ``update.json`` (the prior, the observations and the settings,
written first, for ``--resume``), ``rounds/round-RRR.toml`` and ``rounds/round-RRR/`` (the
campaign of each resample-move round: an ordinary, resumable campaign result set whose
inputs are listed), ``prior_weights.parquet`` (the likelihood weight of every prior
sample), ``posterior.parquet`` (the posterior particles and their weights) and
``manifest.json``, written last.  Everything before the first round is checked first:
a bad observation file is refused before anything is written.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd

from ..campaign.analyze import load_result_set
from ..campaign.design import independent_draws
from ..campaign.run import ResultSet, ResultSetLock, open_campaign, start_or_resume, versions
from ..campaign.spec import NAME_RE, CampaignSpec, parse_spec
from ..config import to_toml
from ..errors import SpecError
from .likelihood import (CONFIDENCE, ess, log_evidence, log_likelihood, normalized, predict, remaining_life,
                         summary)
from .observations import Observations, load_observations
from .settings import SMCSettings
from .smc import InputSpace, refine

PAYLOAD = ["life_cycles", "life_hours", "censored", "status", "failure_mode"]


def particles_from(samples: pd.DataFrame, stages: pd.DataFrame, obs: Observations, inputs: list[str],
                   source: str) -> pd.DataFrame:
    """One row per sample: its inputs, life, log-likelihood, predictions and provenance."""
    pred = predict(stages, samples["sample_id"].to_numpy(), obs)
    df = samples[inputs + PAYLOAD].reset_index(drop=True).copy()
    df["log_likelihood"] = log_likelihood(pred, obs, samples["life_cycles"], samples["censored"], samples["status"])
    df = pd.concat([df, pd.DataFrame(pred, columns=[f"predicted_{j}" for j in range(pred.shape[1])])], axis=1)
    df["source"] = pd.array([source] * len(df), dtype="string")
    df["source_sample_id"] = samples["sample_id"].to_numpy(dtype=np.int64)
    return df


class Update:
    """A prepared update whose posterior result set this process holds the lock of."""

    def __init__(self, prior_dir: Path, spec: CampaignSpec, prior: pd.DataFrame, obs: Observations, obs_text: str,
                 settings: SMCSettings, batch_size: int, rs: ResultSet, record: dict, hours_per_cycle: float):
        self.prior_dir, self.spec, self.prior, self.obs, self.obs_text = prior_dir, spec, prior, obs, obs_text
        self.settings, self.batch_size, self.rs, self.record = settings, batch_size, rs, record
        self.hours_per_cycle = hours_per_cycle
        self.space = InputSpace(spec)

    def round_spec(self, rnd: int, proposals: pd.DataFrame) -> tuple[dict, str]:
        """The campaign of one move round: the prior's spec with the proposals listed."""
        d = json.loads(json.dumps(self.spec.model_dump(mode="json")))
        d["name"] = f"round-{rnd:03d}"
        d["description"] = f"resample-move round {rnd} of the update {self.rs.dir.name}"
        d["samples"] = int(len(proposals))
        d["sampling"] = "random"
        for k in self.spec.inputs:
            if self.spec.inputs[k].distribution != "fixed":
                d["inputs"][k] = {"distribution": "listed", "values": [float(v) for v in proposals[k]]}
        d["outputs"] |= {"stages": True, "profiles": False}
        d["execution"]["batch_size"] = self.batch_size
        return d, to_toml(d)

    def evaluate(self, arch: str, progress=None):
        rounds = self.rs.dir / "rounds"

        def run(rnd: int, proposals: pd.DataFrame) -> pd.DataFrame:
            from ..io import atomic_path

            data, text = self.round_spec(rnd, proposals)
            spec = parse_spec(data)
            with atomic_path(rounds / f"{spec.name}.toml") as tmp:
                tmp.write_text(text)
            with open_campaign(spec, text, rounds, resume=True) as c:
                if not _complete(c.rs.dir, c.res):  # a round finished before a --resume is read back
                    c.execute(arch, progress=progress)
            samples, stages, _ = load_result_set(rounds / spec.name)
            return particles_from(samples, stages, self.obs, list(self.spec.inputs), spec.name)[self.prior.columns]

        return run

    def execute(self, arch: str = "cpu", progress=None, report=None) -> dict:
        """Refine (running rounds, or reading those already finished), then write the
        posterior and the manifest."""
        from ..backend import init
        from ..io import atomic_path, json_safe, write_parquet

        init(arch)
        t0 = time.perf_counter()
        ref = refine(self.prior, self.space, self.evaluate(arch, progress), self.settings, report)
        post = ref.particles.copy()
        w = normalized(ref.log_weights)
        post.insert(0, "particle", np.arange(len(post), dtype=np.int64))
        post["weight"] = w
        resampled = any(s.get("resampled") for s in ref.steps)
        n_eff = min(ess(ref.log_weights), self.space.distinct(post[w > 0])) if resampled else ess(ref.log_weights)
        prior_ll = self.prior["log_likelihood"].to_numpy()
        pw = self.prior[["source_sample_id", *self.spec.inputs, *PAYLOAD, "log_likelihood"]
                        + [c for c in self.prior if c.startswith("predicted_")]]
        pw = pw.rename(columns={"source_sample_id": "sample_id"}).assign(weight=normalized(prior_ll))
        limit = self.spec.life.cycle_limit
        hpc = self.hours_per_cycle
        eq = np.full(len(self.prior), 1.0 / len(self.prior))
        alive = self.obs.alive_at_cycles
        prior_alive = ((self.prior["life_cycles"] > alive) | self.prior["censored"]).to_numpy() & (
            self.prior["status"] == "ok").to_numpy()
        result = {
            "inputs": {k: {"prior": summary(self.prior[k], eq), "posterior": summary(post[k], w)}
                       for k in self.space.moved},
            "remaining_life": {
                "prior": remaining_life(self.prior["life_cycles"], self.prior["censored"],
                                        np.where(prior_alive, 1.0, 0.0), alive, limit, hpc, float(prior_alive.sum())),
                "posterior": remaining_life(post["life_cycles"], post["censored"], w, alive, limit, hpc, n_eff)},
            "effective_sample_size": n_eff,
            "prior_effective_sample_size": ess(prior_ll),
            "log_evidence": log_evidence(prior_ll),
        }
        write_parquet(pw, self.rs.dir / "prior_weights.parquet", {"taichi_wear_update": self.record})
        write_parquet(post, self.rs.dir / "posterior.parquet", {"taichi_wear_update": self.record})
        manifest = {"kind": "posterior", "name": self.rs.dir.name, "status": "complete", **self.record,
                    "versions": versions(), "arch": arch, "wall_s": time.perf_counter() - t0,
                    "confidence": CONFIDENCE, "hours_per_cycle": hpc, "cycle_limit": limit,
                    "particles": int(len(post)), "temperature": ref.temperature, "steps": ref.steps,
                    "warnings": ref.warnings + _warnings(result, self.settings), **result}
        manifest = json_safe(manifest)
        with atomic_path(self.rs.dir / "manifest.json") as tmp:
            tmp.write_text(json.dumps(manifest, indent=2, allow_nan=False))
        return manifest | {"directory": str(self.rs.dir)}


def _complete(directory: Path, res: dict) -> bool:
    from ..campaign.run import spec_hash

    try:
        m = json.loads((directory / "manifest.json").read_text())
    except (OSError, ValueError):
        return False
    return m.get("status") == "complete" and m.get("spec_hash") == spec_hash(res)


def _warnings(result: dict, st: SMCSettings) -> list[str]:
    out = []
    if result["effective_sample_size"] < st.min_ess:
        out.append(f"effective sample size {result['effective_sample_size']:.0f} is below min_ess = {st.min_ess}")
    return out


def default_name(prior_dir: Path, obs_path: Path) -> str:
    return f"{prior_dir.name}.{Path(obs_path).stem}"


@contextlib.contextmanager
def open_update(prior_dir, obs_path, out_root=None, name: str | None = None, settings: SMCSettings = SMCSettings(),
                batch_size: int | None = None, resume: bool = False, overwrite: bool = False):
    """Check the prior result set and the observations, lock and prepare the posterior
    result set ``out_root/<name>/`` (default: beside the prior, named
    ``<prior>.<observation file stem>``), and yield an :class:`Update` to execute.
    Every refusal comes before anything is written."""
    prior_dir = Path(prior_dir).resolve()
    samples, stages, manifest = load_result_set(prior_dir)
    if manifest.get("kind") == "posterior":
        raise SpecError("directory", str(prior_dir), "a posterior result set; update the campaign it came from")
    if stages is None:
        raise SpecError("directory", str(prior_dir), "has no stages/: the campaign needs [outputs] stages = true")
    spec = parse_spec(manifest["spec_resolved"])
    n_bins = spec.duty.cycle().n_bins if spec.duty is not None else 1
    obs, obs_text = load_observations(obs_path, stages.columns, spec.life.cycle_limit, n_bins)
    if resume and overwrite:
        raise SpecError("resume", True, "cannot be combined with --overwrite")
    if settings.min_ess > settings.particles:
        raise SpecError("min_ess", settings.min_ess, f"cannot exceed the particles of a refinement round "
                        f"({settings.particles}): that many effective samples could never be reached")
    name = name or default_name(prior_dir, obs_path)
    if not NAME_RE.match(name):
        raise SpecError("name", name, "letters, digits, '_', '.', '-' only, not starting with '.'")
    root = Path(out_root) if out_root is not None else prior_dir.parent
    rs = ResultSet(root, name)
    if rs.dir == prior_dir:
        raise SpecError("name", name, "would overwrite the prior result set")
    inputs = list(spec.inputs)
    indep = independent_draws(samples, spec).sort_values("sample_id").reset_index(drop=True)
    prior = particles_from(indep, stages, obs, inputs, "prior")
    if not np.isfinite(prior["log_likelihood"]).any():
        raise SpecError("observations", str(obs_path), "no sample of the campaign is consistent with them (each "
                        f"diverged or reached end of life before {obs.alive_at_cycles:g} cycles)")
    ok = indep[indep["status"] == "ok"]
    hpc = float((ok["life_hours"] / ok["life_cycles"]).iloc[0])
    batch = batch_size or spec.execution.batch_size
    record = {"prior": {"directory": str(prior_dir), "name": manifest["name"], "spec_hash": manifest["spec_hash"],
                        "samples_used": int(len(prior))},
              "observations_given": obs_text, "observations": obs.as_records(),
              "alive_at_cycles": obs.alive_at_cycles, "settings": asdict(settings) | {"batch_size": batch}}
    record["update_hash"] = hashlib.sha256(json.dumps(
        {k: v for k, v in record.items() if k != "observations_given"}, sort_keys=True).encode()).hexdigest()[:16]
    with ResultSetLock(rs, "update"):
        start_or_resume(rs, "update.json", record, "update_hash", resume, overwrite, "posterior")
        yield Update(prior_dir, spec, prior, obs, obs_text, settings, batch, rs, record, hpc)
