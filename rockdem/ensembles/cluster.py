"""The Dask client an ensemble runs on: a LocalCluster by default, a remote scheduler on demand.

Local (default): ``dask.distributed.LocalCluster(n_workers=W, threads_per_worker=1,
processes=True)`` with W = the number of cores (``os.process_cpu_count``, which respects an
affinity mask). One thread per worker process, because a member is one single-threaded
compute loop and a second thread would only compete for the same core; processes, so that
each worker loads (or compiles) its own kernels and holds its own GIL. The compiled-kernel cache is
the shared on-disk folder of :mod:`rockdem._jit_cache` (``$NUMBA_CACHE_DIR`` or
``~/.cache/rockdem``): the first worker to compile writes it, the others load it.

Remote (``scheduler="tcp://host:port"``): ``Client(address)``; the workers must be able to
import the same rockdem version (docs/ensembles.md). Results come back to this process, which
writes them: the workers need no access to the output folder.
"""

from __future__ import annotations

import contextlib
import logging
import os

from rockdem.ensembles.distributions import EnsembleError

__all__ = ["dask_client", "default_workers"]


def default_workers() -> int:
    """Cores available to this process."""
    count = getattr(os, "process_cpu_count", None)
    return max(1, (count() if count else None) or os.cpu_count() or 1)


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None, timeout: float = 30.0):
    """Yield a ``dask.distributed.Client`` (module docstring); closes what it opened.

    Raises
    ------
    EnsembleError
        dask.distributed is missing, or the scheduler does not answer within ``timeout`` s.
    """
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise EnsembleError(
            "rockdem ensemble needs dask.distributed: pip install 'dask[distributed]'"
        ) from None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError) as err:
            raise EnsembleError(f"no Dask scheduler at {scheduler}: {err}") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or default_workers()
    if n < 1:
        raise EnsembleError(f"workers = {n}; expected >= 1")
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()
