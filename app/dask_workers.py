"""What the dask engine sets up in, and asks of, every dask worker (imports ``distributed``:
only :mod:`tagcast.dask_engine` imports this module, once a client is connected).

* :class:`NumbaCacheGuard`: a worker plugin that makes numba's kernel cache in the worker as
  forgiving as in the ``tagcast`` command (``tagcast.cli.run_guard``): an entry that cannot be
  loaded (a damaged or truncated index, another tagcast's entry) is compiled again, a cache that
  cannot be written is a warning.  Without it a worker whose cache folder held one damaged
  index file failed every task that called that kernel (``UnpicklingError``), on a remote
  cluster as on a LocalCluster; the plugin also reaches workers that join later.
* :func:`uncached_here`: which kernels a worker's own cache lacks (run on each worker: a
  remote cluster's workers have caches of their own).
"""

from __future__ import annotations

from distributed.diagnostics.plugin import WorkerPlugin


class NumbaCacheGuard(WorkerPlugin):
    """Installs ``tagcast._numba_cache.guard_cache_loads`` / ``guard_cache_writes`` in a
    worker process (their warnings go to the worker's stderr)."""

    name = "tagcast-numba-cache-guard"

    def setup(self, worker=None):
        from tagcast._numba_cache import guard_cache_loads, guard_cache_writes

        guard_cache_writes()
        guard_cache_loads()


def register(client) -> None:
    """Register :class:`NumbaCacheGuard` on ``client``'s cluster (every worker, now and
    later).  A cluster that refuses it (workers with another tagcast, which cannot unpickle
    it) runs without it: the guard spares a damaged cache's failures, it is not needed to
    segment."""
    plugin = NumbaCacheGuard()
    try:
        if hasattr(client, "register_plugin"):   # distributed >= 2023.9.2
            client.register_plugin(plugin, name=plugin.name)
        else:
            client.register_worker_plugin(plugin, name=plugin.name)
    except Exception:  # noqa: BLE001 - any worker-side failure to set it up
        return


def uncached_here(kernels) -> list:
    """``tagcast._numba_cache.uncached(kernels)`` in this (worker) process."""
    from tagcast import _numba_cache

    return _numba_cache.uncached([tuple(k) for k in kernels])
