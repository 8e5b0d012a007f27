"""All-or-nothing dataset writing, and pushing a finished dataset to the Hub.

A dataset is written inside a hidden temp folder beside its root and moved into place only when the
writer finishes without error: a failed or killed run never leaves a dataset at root that loads as if
whole (at most a hidden `.<name>.*.tmp` folder, which nothing loads and the next run on that root removes).
A run holds an exclusive lock on `.<name>.lock` beside the root from start to end, so a second run on the
same root fails at once; the kernel releases the lock when the process dies, so a killed run leaves no
stale claim (only the empty file, which the next run takes over and removes). A recording session
(keep_failed) differs in one point: the episodes a person recorded before a failure are kept, in a visible
folder beside the root that the log names, since they cannot be made again by rerunning the command.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import re
import shutil
import tempfile
from pathlib import Path

from lerobot.datasets import LeRobotDataset

from lerobot_orpa.errors import OrpaError, OutputExistsError

logger = logging.getLogger(__name__)


class RootInUseError(OrpaError, RuntimeError):
    """Another run is writing the same root; nothing was touched."""


class OverlapError(OrpaError, ValueError):
    """The output root is, contains or lies inside a folder the run reads: replacing it would destroy its input."""


class PushError(OrpaError, RuntimeError):
    """The Hub push failed; the local dataset is whole."""


def check_apart(root: str | Path, flag: str, inputs: dict[str, str | Path]) -> None:
    """Refuse an output root that is, contains or is inside one of `inputs` ({flag: folder}): --overwrite=true
    would otherwise replace what the run reads."""
    out = Path(root).resolve()
    for name, folder in inputs.items():
        inside = Path(folder).resolve()
        if out == inside or out in inside.parents or inside in out.parents:
            raise OverlapError(
                f"{flag}={root} is, contains or is inside {name}={folder}, which this run reads; "
                f"pick a {flag} outside it"
            )


def _identity(path: Path) -> tuple[int, int] | None:
    """What path is now (device, inode), None when absent."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    return st.st_dev, st.st_ino


@contextlib.contextmanager
def _pinned(path: Path):
    """The identity of what path is now (None when absent), held open for the block so that its inode number
    cannot go to a folder made in its place later."""
    try:
        fd = os.open(path, getattr(os, "O_PATH", os.O_RDONLY) | os.O_NOFOLLOW)
    except FileNotFoundError:
        yield None
        return
    try:
        st = os.fstat(fd)
        yield st.st_dev, st.st_ino
    finally:
        os.close(fd)


@contextlib.contextmanager
def _claim(root: Path, flag: str):
    """Hold the root's lock for the block, or fail at once when another run holds it."""
    lock = root.parent / f".{root.name}.lock"
    while True:
        f = open(lock, "a")  # noqa: SIM115  held open past this function for the lock
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            raise RootInUseError(
                f"{flag}={root} is being written by another run (it holds {lock}); wait for it to finish or "
                f"pick another {flag}"
            ) from None
        st = os.fstat(f.fileno())
        if _identity(lock) == (st.st_dev, st.st_ino):
            break
        f.close()  # the file its last holder removed as it finished: claim the one at the path now
    try:
        yield
    finally:
        lock.unlink(missing_ok=True)  # still held: a run that opened this file before sees it gone and retries
        f.close()


def _remove_stale_temporaries(root: Path) -> None:
    """The temp folders of earlier runs on this root that were killed; only the lock holder makes them."""
    own = re.compile(rf"\.{re.escape(root.name)}\.[^.]+\.tmp")  # not those of a root named `<name>.<more>`
    for path in root.parent.iterdir():
        if own.fullmatch(path.name) and path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)


def _keep(dataset: Path, root: Path, state: str = "finished") -> Path:
    """Move a dataset to a new visible folder beside root (replacing the empty folder mkdtemp makes)."""
    kept = Path(tempfile.mkdtemp(prefix=f"{root.name}.{state}-", dir=root.parent))
    dataset.rename(kept)
    return kept


def saved_episodes(dataset: Path) -> int:
    """How many episodes a (finalized) LeRobotDataset folder holds; 0 when it was never created."""
    info = dataset / "meta" / "info.json"
    return json.loads(info.read_text())["total_episodes"] if info.is_file() else 0


@contextlib.contextmanager
def staged_root(root: Path, overwrite: bool | None, flag: str = "--root", keep_failed: bool = False):
    """Yield (dataset dir, scratch dir) beside root; the dataset replaces root when the block succeeds.

    Only the root that was there at the start, and only with overwrite, is replaced: a root that appears
    while the run writes (another program, a run of an older version) is left alone and the run fails,
    keeping its finished dataset beside it. overwrite=None: the command has no --overwrite (a recording
    session never replaces a dataset). flag names the root in messages. keep_failed: when the block fails,
    a dataset holding saved episodes is moved to a visible `<name>.failed-*` folder beside root, named in
    the log, instead of removed."""
    root = Path(root)
    root.parent.mkdir(parents=True, exist_ok=True)
    with _claim(root, flag), _pinned(root) as start:
        _remove_stale_temporaries(root)
        if start is not None and not overwrite:
            fix = "" if overwrite is None else "pass --overwrite=true to replace it or "
            raise OutputExistsError(f"{flag}={root} already exists; {fix}pick another {flag}")
        tmp = Path(tempfile.mkdtemp(prefix=f".{root.name}.", suffix=".tmp", dir=root.parent))
        scratch = tmp / "scratch"
        scratch.mkdir()
        try:
            try:
                yield tmp / "dataset", scratch
            except BaseException:
                if keep_failed and (saved := saved_episodes(tmp / "dataset")):
                    logger.error(
                        "the run failed; its %d saved episodes are kept at %s (not at %s)",
                        saved,
                        _keep(tmp / "dataset", root, "failed"),
                        root,
                    )
                raise
            now = _identity(root)
            appeared = now not in (None, start)
            if not appeared:
                try:
                    if now is not None:
                        root.rename(tmp / "replaced")
                    (tmp / "dataset").rename(root)
                except OSError:  # a root made (not empty) after the check
                    appeared = True
            if appeared:
                kept = _keep(tmp / "dataset", root)
                raise OutputExistsError(
                    f"{flag}={root} appeared while this run was writing it (it is not what was there at the "
                    f"start); it is left untouched, and this run's finished dataset is kept at {kept}: move one of "
                    "them aside, or use that folder as the dataset's root"
                )
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


def push(root: Path, repo_id: str, flag: str = "--push_to_hub=true", **kwargs) -> None:
    """LeRobotDataset's own push (kwargs: its tags, private, ...); a failure says so and leaves the complete
    local dataset alone."""
    try:
        LeRobotDataset(repo_id, root=root).push_to_hub(**kwargs)
    except Exception as e:  # offline, no token, or a Hub error: the local dataset is complete either way
        raise PushError(
            f"{flag} failed for {repo_id!r} ({type(e).__name__}: {e}); the local dataset at {root} is "
            "complete and loadable; check the network / `huggingface-cli login` and push it later"
        ) from e
