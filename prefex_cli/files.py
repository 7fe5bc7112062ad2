"""Bounded input: every file prefex reads is checked before it is parsed.

A path given to prefex may be anything a file system holds: a named pipe (opening it waits for
a writer that never comes), a device (``/dev/zero`` never ends), a symlink loop, a directory,
a file of gigabytes. :func:`input_problem` says in a few words what is wrong with a path before
it is opened (None for a regular file within the size cap); :func:`read_text` reads a small
text file (a protocol, a sweep or study script) within its cap, refusing a NUL byte. Callers
turn the problem into their own one-line error naming the file (ProtocolError for YAML,
SessionFileError for a session file). docs/robustness.md states the limits.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

#: The largest protocol, sweep or study-script file read (the shipped ones are under 5 kB).
TEXT_FILE_CAP_BYTES = 1_000_000

_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a named pipe (FIFO)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def input_problem(path: str | Path, cap_bytes: int | None = None) -> str | None:
    """What makes ``path`` unfit to read, in a few words (None when it is a regular file of at
    most ``cap_bytes``): missing, a symlink loop, not a regular file, too large. Symlinks are
    followed (a link to a regular file is fine). Never opens the file."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        return "no such file"
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return "is a symlink loop, not a file"
        return f"cannot be read: {exc.strerror or exc}"
    if not stat.S_ISREG(info.st_mode):
        kind = next((name for test, name in _KINDS if test(info.st_mode)), "not a regular file")
        return f"is {kind}, not a regular file"
    if cap_bytes is not None and info.st_size > cap_bytes:
        return f"is {info.st_size:,} bytes; expected at most {cap_bytes:,}"
    return None


def is_regular_file(path: str | Path) -> bool:
    """``path`` is a regular file (or a link to one): what a folder search may open."""
    return input_problem(path) is None


def read_text(path: str | Path, cap_bytes: int = TEXT_FILE_CAP_BYTES) -> tuple[str | None, str]:
    """(problem, text) of a small UTF-8 text file: problem is None and text the content, or a
    few words saying why it cannot be read (checked before opening; the read stops at the cap
    even if the file grows meanwhile)."""
    problem = input_problem(path, cap_bytes)
    if problem is not None:
        return problem, ""
    try:
        with open(path, "rb") as handle:
            data = handle.read(cap_bytes + 1)
    except OSError as exc:
        return f"cannot be read: {exc.strerror or exc}", ""
    if len(data) > cap_bytes:
        return f"is more than {cap_bytes:,} bytes", ""
    if b"\x00" in data:
        line = data[: data.index(b"\x00")].count(b"\n") + 1
        return f"holds a NUL byte (line {line}); expected a text file", ""
    try:
        return None, data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        return f"is not UTF-8 text (line {line}); expected a UTF-8 text file", ""
