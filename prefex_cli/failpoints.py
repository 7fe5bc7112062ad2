"""Fault injection: interrupt this process at a named moment, for the acceptance suite.

A crash test that kills a fast session "at some moment" by a timer hits a random phase; these
points make the moment exact. ``PREFEX_FAILPOINT=NAME[@N][=ACTION]`` in the environment of a
prefex process makes the N-th time (default 1) the code reaches the point NAME deliver ACTION to
the process itself: ``kill`` (SIGKILL, the default: a crash, nothing runs after it), ``term``
(SIGTERM) or ``hup`` (SIGHUP, a closed terminal); those two take the session's Ctrl-C path;
or, instead of a signal, the OSError a full disk (``enospc``), a file-size limit (``efbig``)
or a read-only file system (``erofs``) raises, from that point and every later one of that
name (a full disk stays full), for machines where no small file system can be mounted.
Without the variable every point is one dictionary lookup.

Points (``<phase>`` as files name it, ``<k>`` the 1-based comparison):

- ``phase:<phase>:<k>``: right after the phase started (its phase_start event written);
- ``mid:<phase>:<k>``: half way through the phase;
- ``update:<k>``: answer k taken, before the learner records it;
- ``learned:<k>``: right after answer k's learning record was written and synced;
- ``close``: the file's last write (its summary and index) is about to start;
- ``resume:salvaged``: a resume has salvaged the crashed segments, before the new segment;
- ``sweep:chunk``: prefex sweep has written a chunk of results (the N-th to arrive);
- ``write``: the session writer is about to write (a record, a flush, the summary).
"""

from __future__ import annotations

import errno
import os
import signal

_SIGNALS = {"kill": signal.SIGKILL, "term": signal.SIGTERM, "hup": signal.SIGHUP}
_ERRORS = {"enospc": errno.ENOSPC, "efbig": errno.EFBIG, "erofs": errno.EROFS}


def _parse(spec: str | None) -> tuple[str, int, signal.Signals | int] | None:
    if not spec:
        return None
    point, _, action = spec.partition("=")
    name, _, count = point.partition("@")
    deliver: signal.Signals | int = _ERRORS.get(action, 0) or _SIGNALS.get(
        action or "kill", signal.SIGKILL
    )
    return (name, int(count) if count.isdigit() else 1, deliver)


_TARGET = _parse(os.environ.get("PREFEX_FAILPOINT"))
_hits = {"count": 0}


def failpoint(name: str) -> None:
    """Reached the point ``name``: interrupt the process if PREFEX_FAILPOINT names it."""
    if _TARGET is None or name != _TARGET[0]:
        return
    _hits["count"] += 1
    deliver = _TARGET[2]
    if not isinstance(deliver, signal.Signals):
        if _hits["count"] >= _TARGET[1]:
            raise OSError(deliver, os.strerror(deliver))
        return
    if _hits["count"] == _TARGET[1]:
        os.kill(os.getpid(), deliver)
