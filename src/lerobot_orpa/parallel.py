"""fn over items in worker processes, results in item order, a bounded number computed ahead."""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import multiprocessing
import os
import signal
import sys
import types
from collections import deque
from collections.abc import Callable, Iterable, Iterator

_DONE = object()
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _die_with_parent(parent: int) -> None:
    """Worker initializer: a SIGKILLed parent takes its workers along, instead of leaving them blocked on the
    pool's pipe (and the resource tracker waiting on theirs). The kernel signal comes when the thread that
    spawned the worker ends; ProcessPoolExecutor spawns in the thread that submits, the one iterating."""
    if sys.platform == "linux" and ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL):
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG) failed")
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)


class _SpawnWithoutMain(multiprocessing.context.SpawnProcess):
    """A spawned process that does not re-run the parent's __main__: multiprocessing imports the script (or
    `-m` module) in every child so that functions defined there unpickle, and the perturb CLI's imports
    lerobot and torch (about 10 s a worker on 2 cores) for a worker that needs neither."""

    def start(self) -> None:
        main = sys.modules["__main__"]
        sys.modules["__main__"] = types.ModuleType("__main__")  # no __file__ / __spec__: nothing to re-run
        try:
            super().start()
        finally:
            sys.modules["__main__"] = main


class _SpawnContextWithoutMain(multiprocessing.context.SpawnContext):
    Process = _SpawnWithoutMain


def ordered_map(fn: Callable, items: Iterable, num_workers: int, ahead: int = 2, import_main: bool = True) -> Iterator:
    """At most `ahead` per worker in flight (which also bounds what waits in memory or on scratch disk for
    the writer), so a consumer that stops early (enough demos, an error) waits only for those, and no worker
    is killed: a SIGTERMed multiprocessing.Pool can hang in its handler threads (seen here:
    lerobot-orpa-sim-record waiting forever on two exited workers). Spawned workers: no fork of a process
    holding torch threads or MuJoCo / EGL state. import_main=False: fn and the items use nothing defined in
    the script run as __main__, so the workers start without importing it (_SpawnWithoutMain)."""
    if num_workers == 0:
        yield from map(fn, items)
        return
    spawn = multiprocessing.get_context("spawn") if import_main else _SpawnContextWithoutMain()
    with cf.ProcessPoolExecutor(num_workers, spawn, initializer=_die_with_parent, initargs=(os.getpid(),)) as pool:
        items = iter(items)
        first = zip(range(ahead * num_workers), items, strict=False)  # at most that many of an endless input
        pending: deque = deque(pool.submit(fn, item) for _, item in first)
        try:
            while pending:
                yield pending.popleft().result()
                item = next(items, _DONE)
                if item is not _DONE:
                    pending.append(pool.submit(fn, item))
        finally:
            for future in pending:
                future.cancel()
