"""LiveSink: what the session writer hands every message it writes to, as it writes it.

A sink sees the file's messages exactly: the same topic, log time and JSON bytes, in the
order they are written, each channel's messages in its sequence order. The writer calls it on
the session's thread right after the message went into the file's current chunk, so a sink
must return at once (queue, never wait on a consumer or the network) and must never raise:
a sink that fails stops publishing, never the session (it keeps its ``failure``, which the
session logs at its end).

With a sink attached, the writer also encodes the decimated per-sample telemetry and
motion-capture messages as their samples arrive (blocks.BlockEncoder ``prompt_samples``), and
full 50-sample blocks as soon as they are complete, so a live viewer sees a sample within a
pump step of its measurement rather than at the next flush. The file's messages stay the same.
``live/foxglove.py`` is the one implementation (``--foxglove``).
"""

from __future__ import annotations

from typing import Protocol


class LiveSink(Protocol):
    """Hears every message the session file records, as it is written."""

    failure: str | None

    def message(self, topic: str, log_time_ns: int, payload: bytes) -> None: ...
