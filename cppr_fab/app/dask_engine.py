"""The Dask engine ``explore`` and ``fea`` share, below the command layer: the extra's presence,
the client (a ``LocalCluster`` the command starts and closes, or a running scheduler), and tasks
run in their given order's results (docs/explore.md "Engine", docs/fea-check.md).

Only the standard library at import time: ``dask.distributed`` is imported inside the functions,
so a command that is not asked for a cluster never loads it (tests/test_cli.py holds this).
"""

from __future__ import annotations

import contextlib
import os
from typing import Callable, Iterable, Sequence

#: seconds a ``--scheduler`` address has to answer before it is refused (exit 2 naming it)
CONNECT_TIMEOUT_S = 10
#: most local worker processes ``--workers`` takes
MAX_WORKERS = 256


def missing_extra(what: str, modules: Sequence[str] = ("dask.distributed",)) -> str | None:
    """None when ``modules`` import; else the message naming the extra ``explore`` to install."""
    import importlib

    for name in modules:
        try:
            importlib.import_module(name)
        except ImportError as e:
            return f"{what} needs the optional extra 'explore' ({e.name} is missing): pip install -e '.[explore]'"
    return None


def workers_problem(workers: int | None, scheduler: str | None) -> str | None:
    """Why ``--workers`` / ``--scheduler`` cannot be taken together or as given (None when they can)."""
    if workers is not None and not 0 <= workers <= MAX_WORKERS:
        return f"--workers: expected 0 ... {MAX_WORKERS}, got {workers}"
    if workers is not None and scheduler:
        return "--workers sizes the local cluster; a --scheduler cluster has its own workers"
    return None


def open_client(scheduler: str | None, workers: int | None):
    """(ExitStack, client): a client of the running scheduler at ``scheduler``, else of a
    ``LocalCluster`` of ``workers`` processes (default one per core), one thread each, their
    statistical profiler off (a running cluster keeps its own settings). Leaving the
    stack closes the client and the cluster (its worker processes end with it), whatever happens.
    Raises ConnectionError naming the address when ``scheduler`` does not answer within
    :data:`CONNECT_TIMEOUT_S`."""
    from dask.distributed import Client, LocalCluster

    stack = contextlib.ExitStack()
    if scheduler:
        try:
            client = stack.enter_context(Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s"))
        except (OSError, TimeoutError, ValueError) as e:
            stack.close()
            raise ConnectionError(f"--scheduler {scheduler}: no Dask scheduler answered within "
                                  f"{CONNECT_TIMEOUT_S} s ({type(e).__name__})") from None
        return stack, client
    import dask

    n = workers or os.cpu_count() or 1
    # one BLAS thread per worker (as the CLI runs itself): the arrays are small, the cores few
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    # No dashboard, so nothing reads the workers' statistical profiler; it samples the running
    # task's stack every 10 ms under the GIL and made a worker's evaluation 7-10 % slower than
    # the same loop in process (bench/bench_explore.py). The workers take the config they start with.
    with dask.config.set({"distributed.worker.profile.enabled": False}):
        cluster = stack.enter_context(LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                                   dashboard_address=None, silence_logs=50))
    client = stack.enter_context(Client(cluster))
    return stack, client


def is_cluster_failure(e: BaseException) -> bool:
    """True for the cluster's own failures (every worker lost, a task that killed its workers)."""
    return type(e).__module__.split(".")[0] == "distributed"


def map_ordered(client, fn: Callable, items: Iterable, done: Callable[[int], None] | None = None) -> list:
    """``[fn(x) for x in items]`` with each call a Dask task on ``client``; ``done(k)`` as the k-th
    item's task finishes (in finishing order). The results come back in the items' order whatever
    order the tasks finish in, so the caller's output does not depend on the cluster."""
    from dask.distributed import as_completed

    items = list(items)
    futures = [client.submit(fn, x, pure=False) for x in items]
    where = {f.key: k for k, f in enumerate(futures)}
    out: list = [None] * len(items)
    for fut in as_completed(futures):
        k = where[fut.key]
        out[k] = fut.result()
        fut.release()
        if done is not None:
            done(k)
    return out
