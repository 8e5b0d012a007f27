"""ordered_map: results in item order, a consumer that stops early gets control back, workers die with it."""

from __future__ import annotations

import contextlib
import itertools
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lerobot_orpa.parallel import ordered_map


@pytest.mark.parametrize("num_workers", [0, 2])
def test_results_come_in_item_order(num_workers):
    assert list(ordered_map(math.sqrt, [16, 1, 9, 4], num_workers)) == [4.0, 1.0, 3.0, 2.0]


def test_stopping_early_on_an_endless_input_returns():
    results = ordered_map(math.sqrt, itertools.count(), num_workers=2)
    assert list(itertools.islice(results, 3)) == [0.0, 1.0, math.sqrt(2)]
    results.close()  # leaves the pool: cancels what is queued, waits only for what is running


def test_an_error_in_a_worker_reaches_the_consumer():
    with pytest.raises(ValueError, match="math domain error"):
        list(ordered_map(math.sqrt, [4, -1, 9], num_workers=2))


def test_workers_die_with_a_killed_parent(tmp_path):
    """A SIGKILLed consumer takes its busy worker along, and multiprocessing's resource tracker exits after."""
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    code = (
        "import pathlib; from lerobot_orpa.parallel import ordered_map; "
        f"list(ordered_map(pathlib.Path.read_bytes, [pathlib.Path({str(fifo)!r})], num_workers=1))"
    )
    parent = subprocess.Popen([sys.executable, "-c", code])
    writer, family = None, []
    try:
        writer = wait_for(lambda: _open_writer(fifo), "the worker to start reading the fifo")
        family = descendants(parent.pid)  # the worker (blocked reading) and the resource tracker
        parent.kill()
        parent.wait()
        wait_for(lambda: not any(alive(p) for p in family), f"the pool's processes {family} to exit", 60)
    finally:
        if writer is not None:
            os.close(writer)
        for pid in filter(alive, family):  # survivors of a failed run of this test
            os.kill(pid, signal.SIGKILL)
        if parent.poll() is None:
            parent.kill()
            parent.wait()


def _open_writer(fifo):
    """An open write end once a reader is there (a worker inside fn), else None."""
    try:
        return os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
    except OSError:
        return None


def children(pid):
    """pid's child processes, from every one of its threads (via /proc)."""
    kids = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        with contextlib.suppress(OSError):  # the thread or the process ended
            kids += [int(k) for k in (task / "children").read_text().split()]
    return kids


def descendants(pid):
    return [d for kid in children(pid) for d in (kid, *descendants(kid))]


def alive(pid):
    """Running (a zombie waiting for its reaper is not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def wait_for(condition, what, deadline_s=120.0):
    """Poll condition until it is truthy; fail naming what never happened (a bound on waiting, not a timing)."""
    end = time.monotonic() + deadline_s
    while not (value := condition()):
        if time.monotonic() > end:
            raise AssertionError(f"gave up waiting {deadline_s:.0f} s for {what}")
        time.sleep(0.05)
    return value
