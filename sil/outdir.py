"""Results folders that are either complete or marked partial, never a mix of two runs.

A run writes into a hidden sibling work folder (.NAME.partial-PID) and renames it into place when
everything is written, with Ctrl-C and SIGTERM deferred for those last steps: an interrupt (a second
Ctrl-C while results are written) lets the writing finish, then takes effect. A non-empty target
folder is refused unless the caller forces it (then it is cleared first), so a rerun can never leave
an old run's files beside a new summary. A work folder left by a process that was killed (-9) is
removed by the next run into the same target.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import signal
import threading
from collections.abc import Iterator
from pathlib import Path

PARTIAL_TAG = ".partial-"


class OutDirError(ValueError):
    """The results folder cannot be used; the message names the path and why."""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove_stale_work(out_dir: Path) -> None:
    prefix = f".{out_dir.name}{PARTIAL_TAG}"
    for p in out_dir.parent.glob(prefix + "*"):
        pid = p.name[len(prefix):]
        if pid.isdigit() and int(pid) != os.getpid() and not _pid_alive(int(pid)) and p.is_dir():
            shutil.rmtree(p, ignore_errors=True)


def prepare(out_dir: Path | str, force: bool = False) -> Path:
    """Check the target, clear it if forced, and create the work folder; returns the work folder."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise OutDirError(f"{out_dir}: exists and is not a folder (give --out a folder path)")
    if out_dir.is_dir() and any(out_dir.iterdir()):
        if not force:
            raise OutDirError(f"{out_dir}: folder is not empty (results of an earlier run?); "
                              "choose another --out, or --force to clear it first")
        try:
            shutil.rmtree(out_dir)
        except OSError as e:
            raise OutDirError(f"{out_dir}: cannot clear it: {e.strerror or e}") from None
    parent = out_dir.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutDirError(f"{parent}: cannot create the folder for the results: {e.strerror or e}") from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutDirError(f"{parent}: not writable, results cannot be written there")
    _remove_stale_work(out_dir)
    work = parent / f".{out_dir.name}{PARTIAL_TAG}{os.getpid()}"
    if work.exists():
        shutil.rmtree(work)
    try:
        work.mkdir()
    except OSError as e:
        raise OutDirError(f"{work}: cannot create the work folder: {e.strerror or e}") from None
    return work


def commit(work: Path, out_dir: Path | str) -> None:
    """Move the finished work folder into place (an empty target folder is replaced)."""
    out_dir = Path(out_dir)
    if out_dir.is_dir():
        out_dir.rmdir()          # empty by prepare(); a file appearing meanwhile makes this fail loudly
    os.replace(work, out_dir)


@contextlib.contextmanager
def deferred_interrupts() -> Iterator[list[int]]:
    """SIGINT/SIGTERM are recorded, not acted on, inside the block; the first one is re-raised as
    KeyboardInterrupt after it. Only in the main thread (signal handlers live there)."""
    if threading.current_thread() is not threading.main_thread():
        yield []
        return
    got: list[int] = []
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def note(signum: int, frame: object) -> None:
        got.append(signum)

    for s in old:
        signal.signal(s, note)
    try:
        yield got
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    if got:
        raise KeyboardInterrupt(f"signal {got[0]} while the results were written (they were completed first)")
