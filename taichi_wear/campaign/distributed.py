"""Campaign shards on a Dask cluster (optional extra: ``pip install '.[dask]'``).

Shards are pure functions of (resolved spec, shard index), so they map onto Dask tasks as
they are.  Each worker initialises Taichi once (a worker plugin) with its thread count set
to the threads Dask gave it -- Taichi ignores OMP_NUM_THREADS -- in worker processes that
Dask starts with the spawn method (forking after ``ti.init`` hangs).  Results stream back as
shards finish and only the client writes the result set, so a worker lost mid-shard loses
nothing: Dask re-runs its task elsewhere and no partial shard is ever kept.
"""

from __future__ import annotations

import threading

# One shard at a time per worker process: a shard's kernel already uses all the threads
# the worker was given, and Taichi kernels are not launched concurrently.
_SHARD_LOCK = threading.Lock()


def _require():
    try:
        import distributed  # noqa: F401
    except ImportError:  # pragma: no cover - exercised only without the extra
        from ..errors import SpecError

        raise SpecError("scheduler", "dask", "needs the dask extra: pip install '.[dask]'") from None


try:
    from distributed import WorkerPlugin as _WorkerPlugin
except ImportError:  # pragma: no cover - without the extra the class is never used
    _WorkerPlugin = object


class TaichiWorkerPlugin(_WorkerPlugin):
    """Initialise Taichi once per worker, with the worker's thread count."""

    name = "taichi-wear-init"

    def __init__(self, arch: str = "cpu"):
        self.arch = arch

    def setup(self, worker):
        from ..backend import init, materialize

        init(self.arch, threads=worker.state.nthreads)
        materialize()  # on this thread, not the task threads (backend.materialize)

    def teardown(self, worker):  # pragma: no cover
        pass


def _task(res: dict, shard: int, arch: str):
    from ..backend import ensure_init
    from .shard import run_shard

    with _SHARD_LOCK:
        ensure_init()  # the plugin did it; a no-op then
        return run_shard(res, shard, arch)


def dask_executor(scheduler: str | None = None, workers: int | None = None):
    """An executor for :func:`run_campaign`: a running scheduler (``tcp://host:port``) or a
    local cluster of ``workers`` processes with one thread each."""
    _require()

    def execute(res, todo, arch, on_stage):
        from distributed import Client, LocalCluster, as_completed

        cluster = None
        if scheduler:
            client = Client(scheduler)
        else:
            cluster = LocalCluster(n_workers=workers or 1, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
        try:
            client.register_plugin(TaichiWorkerPlugin(arch))
            futures = {client.submit(_task, res, i, arch, key=f"taichi-wear-shard-{res['name']}-{i}", pure=False,
                                     retries=3): i for i in todo}
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()

    return execute
