"""Campaign shards on a Dask cluster: same result set as one process, even when a worker
dies mid-campaign."""

import os
import signal
import threading
import time

import pandas as pd
import pytest

distributed = pytest.importorskip("distributed")

from taichi_wear.campaign.distributed import dask_executor  # noqa: E402
from taichi_wear.campaign.run import run_campaign  # noqa: E402
from taichi_wear.campaign.spec import load_spec  # noqa: E402

from .test_campaign import one_error_line, write_spec  # noqa: E402


@pytest.fixture(scope="module")
def single(tmp_path_factory):
    d = tmp_path_factory.mktemp("single")
    spec, text = load_spec(write_spec(d, batch=2))
    run_campaign(spec, text, d / "out")
    return pd.read_parquet(d / "out" / "small" / "samples.parquet")


@pytest.mark.slow  # a Dask cluster of worker processes
def test_local_cluster_equals_single_process(tmp_path, single):
    spec, text = load_spec(write_spec(tmp_path, batch=2))
    m = run_campaign(spec, text, tmp_path / "out", executor=dask_executor(workers=2))
    assert m["status"] == "complete"
    got = pd.read_parquet(tmp_path / "out" / "small" / "samples.parquet")
    pd.testing.assert_frame_equal(single, got, check_exact=True)


def _running_shards(dask_worker):
    """(pid, keys of the shard tasks this worker is executing right now)."""
    return os.getpid(), [str(ts.key) for ts in dask_worker.state.executing if "taichi-wear-shard" in str(ts.key)]


@pytest.mark.slow  # a Dask cluster of worker processes
def test_worker_killed_mid_campaign(tmp_path, single):
    """A worker killed while it runs a shard: the shard is run again elsewhere and the
    result set equals a single-process run."""
    from distributed import Client, LocalCluster

    spec, text = load_spec(write_spec(tmp_path, batch=2))
    shards = tmp_path / "out" / "small" / "shards"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        result = {}

        def go():
            result["m"] = run_campaign(spec, text, tmp_path / "out",
                                       executor=dask_executor(scheduler=cluster.scheduler_address))

        th = threading.Thread(target=go)
        th.start()
        victim = None
        deadline = time.time() + 120
        while victim is None and time.time() < deadline and th.is_alive():
            for pid, keys in client.run(_running_shards).values():
                if keys:
                    victim = pid, keys[0]
                    os.kill(pid, signal.SIGKILL)  # while it executes that shard
                    break
            else:
                time.sleep(0.01)
        assert victim is not None, "no worker was seen running a shard"
        shard = int(victim[1].rsplit("-", 1)[1])
        assert not (shards / f"samples-{shard:05d}.parquet").exists()  # it had not delivered it
        th.join(timeout=300)
        assert not th.is_alive()
    assert result["m"]["status"] == "complete"
    assert (shards / f"samples-{shard:05d}.parquet").exists()  # run again on the surviving worker
    got = pd.read_parquet(tmp_path / "out" / "small" / "samples.parquet")
    pd.testing.assert_frame_equal(single, got, check_exact=True)


@pytest.mark.slow  # a Dask cluster of worker processes
def test_first_kernel_of_a_worker_compiles_in_its_task_thread():
    """Taichi 1.7 builds its runtime with a process's first kernel and asserts that this
    happens on the thread that called ti.init; a Dask worker runs tasks on other threads.
    The worker plugin completes the set-up on its own thread, so a task's first kernel
    works at the first try (without it, every worker's first shard failed and was retried)."""
    from distributed import Client, LocalCluster

    from taichi_wear.campaign.distributed import TaichiWorkerPlugin
    from taichi_wear.dynamics.simulate import mesh_tables
    from taichi_wear.gearset import load_gearset
    from taichi_wear.stage import Stage

    gs = load_gearset("chen2023")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        client.register_plugin(TaichiWorkerPlugin("cpu"))
        tables = client.submit(mesh_tables, Stage.build(gs), retries=0, pure=False).result(timeout=300)
    assert tables.k_N_per_m.shape[0] == 1 and (tables.k_N_per_m > 0).any()


def test_no_cluster_before_the_run_and_workers_exclude_a_scheduler(tmp_path):
    """The quick check of this module: the executor starts nothing until a campaign runs it,
    and the command line refuses --workers beside --scheduler before any work."""
    import inspect

    from typer.testing import CliRunner

    from taichi_wear.cli import app

    # a generator: the cluster starts when the campaign first asks for a shard, not here
    assert inspect.isgeneratorfunction(dask_executor(workers=2))
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["campaign", str(write_spec(tmp_path)), "--out", str(out), "--workers", "2",
                                 "--scheduler", "tcp://127.0.0.1:1"])
    assert r.exit_code == 2 and "--workers" in one_error_line(r.output) and "--scheduler" in r.output
    assert not out.exists()
