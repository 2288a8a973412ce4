"""Dask distributed back end of cfindi.sim.montecarlo (optional extra ``cfindi[dask]``).

Each chunk is one task (``client.submit(run_chunk, spec, i0, i1)``). The scheduler re-runs a
task whose worker dies (``retries``), so a lost worker costs only the chunks it held. Results
are per-vehicle arrays keyed by vehicle id: order of completion does not matter.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cfindi.errors import ConfigError


def _import():
    try:
        import distributed
    except ModuleNotFoundError as exc:  # pragma: no cover - depends on the install
        raise ConfigError("--dask needs Dask distributed: pip install 'cfindi[dask]' "
                          "(or pip install 'dask[distributed]')") from exc
    return distributed


def local_cluster(workers: int = 2):
    """A LocalCluster of ``workers`` worker processes with one thread each (and one numba
    thread each: the prange kernel would otherwise start one thread per core in every worker);
    the caller closes it."""
    distributed = _import()
    return distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                    dashboard_address=":0", silence_logs=40,
                                    env={"NUMBA_NUM_THREADS": "1"})


def run_chunks(spec, parts: list[tuple[int, int]], address: str | None, *,
               progress: Callable[[int, int], None] | None = None, retries: int = 2,
               workers: int = 2, info: dict | None = None, client=None) -> list[dict[str, np.ndarray]]:
    """Run the chunks ``parts`` of ``spec`` on the scheduler at ``address`` (None: a new local
    cluster of ``workers`` processes, or the given ``client``); returns the chunk results."""
    from cfindi.sim.montecarlo import run_chunk

    distributed = _import()
    cluster = None
    own_client = client is None
    if client is None:
        if address is None:
            cluster = local_cluster(workers)
            client = distributed.Client(cluster)
            client.wait_for_workers(workers, timeout=120)
        else:
            try:
                client = distributed.Client(address, timeout=10)
            except (OSError, TimeoutError) as exc:
                raise ConfigError(f"cannot reach the Dask scheduler at {address!r}: {exc}") from exc
    try:
        if info is not None:
            info["executor"] = "dask"
            info["scheduler"] = client.scheduler.address
            info["workers"] = len(client.scheduler_info().get("workers", {}))
        futures = [client.submit(run_chunk, spec, i0, i1, retries=retries, pure=False,
                                 key=f"cfindi-mc-{spec.seed}-{i0}-{i1}-{id(parts)}")
                   for i0, i1 in parts]
        out = []
        for fut in distributed.as_completed(futures):
            out.append(fut.result())
            fut.release()  # drop the worker's copy: a worker lost later costs no finished chunk
            if progress:
                progress(len(out), len(parts))
        return out
    finally:
        if own_client:
            client.close()
        if cluster is not None:
            cluster.close()
