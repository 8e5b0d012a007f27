"""fn over items in worker processes, results in item order, a bounded number computed ahead."""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
from collections import deque
from collections.abc import Callable, Iterable, Iterator

_DONE = object()


def ordered_map(fn: Callable, items: Iterable, num_workers: int, ahead: int = 2) -> Iterator:
    """At most `ahead` per worker in flight (which also bounds what waits in memory or on scratch disk for
    the writer), so a consumer that stops early (enough demos, an error) waits only for those, and no worker
    is killed: a SIGTERMed multiprocessing.Pool can hang in its handler threads (seen here:
    lerobot-orpa-sim-record waiting forever on two exited workers). Spawned workers: no fork of a process
    holding torch threads or MuJoCo / EGL state."""
    if num_workers == 0:
        yield from map(fn, items)
        return
    with cf.ProcessPoolExecutor(num_workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        items = iter(items)
        pending: deque = deque(pool.submit(fn, item) for _, item in zip(range(ahead * num_workers), items))
        try:
            while pending:
                yield pending.popleft().result()
                item = next(items, _DONE)
                if item is not _DONE:
                    pending.append(pool.submit(fn, item))
        finally:
            for future in pending:
                future.cancel()
