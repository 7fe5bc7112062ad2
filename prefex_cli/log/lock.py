"""One writer per session: an advisory lock beside the session's first segment.

Every job that writes a session's segment holds ``FIRST.mcap.lock`` (FIRST the session's first
segment; a new session's own --out) from before it touches any file of the session (a
resume's salvage included) until its file is closed. The lock is ``flock(LOCK_EX)`` on that
file, which holds the holder's process id and since when; a second writer is refused at once,
in one line naming that process. The kernel releases a flock when its process dies, however it
dies (kill -9 included), so a lock file left by a killed prefex is *stale*: the next writer
takes it over (and says whose it was). The holder removes the file when it is done.

A folder where the lock file cannot be created (read-only) is locked through the segment file
itself, opened for reading: two writers still exclude each other, without a process id to
name.
"""

from __future__ import annotations

import errno
import fcntl
import os
import time
from contextlib import suppress
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from ..errors import SessionFileError

#: How many times a lock file replaced under a waiting writer is tried again.
_ATTEMPTS = 5


@dataclass
class SessionLock:
    """A held session lock; :meth:`release` (or the process's end) lets the next writer in."""

    path: Path  # the lock file (or the segment itself, in a read-only folder)
    descriptor: int
    owns_file: bool  # the lock file is ours to remove on release
    stale_pid: int | None = None  # the killed process whose stale lock was taken over

    def release(self) -> None:
        if self.descriptor < 0:
            return
        if self.owns_file:
            with suppress(OSError):
                os.unlink(self.path)  # while held: a writer waiting on it tries again
        os.close(self.descriptor)
        self.descriptor = -1

    def __del__(self) -> None:
        self.release()

    def __enter__(self) -> SessionLock:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.release()


def lock_path(first_segment: str | Path) -> Path:
    first = Path(first_segment)
    return first.with_name(first.name + ".lock")


def lock_new_session(out: str | Path) -> SessionLock | None:
    """The lock of a new session writing ``out``; None where none can be made (``out`` is a
    device such as /dev/full, or its folder is missing or read-only: the writer then says
    why it cannot create the file). Refused like :func:`lock_session` when held."""
    target = Path(out)
    if target.exists() and not target.is_file():
        return None
    return _lock(target, required=False)


def lock_session(first_segment: str | Path) -> SessionLock:
    """Hold the lock of the session whose first segment is ``first_segment``.
    SessionFileError naming the file and the holding process when another writer holds it."""
    lock = _lock(Path(first_segment), required=True)
    assert lock is not None
    return lock


def _lock(first: Path, required: bool) -> SessionLock | None:
    path = lock_path(first)
    for _ in range(_ATTEMPTS):
        try:
            descriptor = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            if exc.errno in (errno.EROFS, errno.EACCES, errno.EPERM) and first.is_file():
                return _lock_segment_itself(first)
            if not required:
                return None
            raise SessionFileError(
                str(path), f"the session's lock cannot be created ({exc.strerror})"
            ) from None
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            holder = _live_holder(descriptor)
            os.close(descriptor)
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise SessionFileError(str(path), f"cannot be locked ({exc.strerror})") from None
            raise _held(first, holder) from None
        if not _still_there(path, descriptor):  # removed by the holder as we waited: again
            os.close(descriptor)
            continue
        stale = _pid(_holder(descriptor))
        _write_holder(descriptor)
        return SessionLock(path, descriptor, owns_file=True, stale_pid=stale)
    raise SessionFileError(str(path), "the session's lock keeps changing; try again")


def _lock_segment_itself(first: Path) -> SessionLock:
    descriptor = os.open(first, os.O_RDONLY | os.O_CLOEXEC)
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(descriptor)
        raise _held(first, "") from None
    return SessionLock(first, descriptor, owns_file=False)


def _held(first: Path, holder: str) -> SessionFileError:
    pid = _pid(holder)
    lines = holder.splitlines()
    since = f", since {lines[1]}" if pid is not None and len(lines) > 1 else ""
    who = f"prefex process {pid}{since}" if pid is not None else "another prefex process"
    return SessionFileError(
        str(first),
        f"this session is being written by {who}; one writer per session: let it finish or "
        "stop it, then run the command again",
    )


def _holder(descriptor: int) -> str:
    try:
        return os.pread(descriptor, 200, 0).decode("utf-8", "replace")
    except OSError:
        return ""


def _live_holder(descriptor: int) -> str:
    """What the holding writer wrote, once it has: a writer that just took the lock over from
    a killed one writes its own pid over the dead one's a moment later ("" after 0.5 s)."""
    deadline = time.monotonic() + 0.5
    while True:
        holder = _holder(descriptor)
        pid = _pid(holder)
        if pid is not None and _alive(pid):
            return holder
        if time.monotonic() > deadline:
            return ""
        time.sleep(0.01)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's process
    return True


def _pid(holder: str) -> int | None:
    first = holder.split("\n", 1)[0].strip()
    return int(first) if first.isdigit() else None


def _write_holder(descriptor: int) -> None:
    since = datetime.now(UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    text = f"{os.getpid()}\n{since}\n".encode()
    with suppress(OSError):  # a full disk: the lock holds all the same, its holder unnamed
        os.ftruncate(descriptor, 0)
        os.pwrite(descriptor, text, 0)


def _still_there(path: Path, descriptor: int) -> bool:
    try:
        on_disk = os.stat(path)
    except FileNotFoundError:
        return False
    held = os.fstat(descriptor)
    return (on_disk.st_dev, on_disk.st_ino) == (held.st_dev, held.st_ino)
