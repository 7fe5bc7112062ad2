"""Reading an XDF recording (LabRecorder's file) with pyxdf, into plain stream records.

``pyxdf.load_xdf`` reads every chunk, synchronizes each stream's clock onto the recording
computer's from its ClockOffset chunks (handling clock resets: a stream whose clock jumped is
synchronized segment by segment), and dejitters regular streams (a linear fit of the time
stamps per segment). A segment ends where two consecutive stamps are further apart than
``max(JITTER_BREAK_S, JITTER_BREAK_SAMPLES sample intervals)``. pyxdf's defaults (1 s, 500
samples: 5 s at 100 Hz) fit one line across any shorter dropout, and since the line counts
samples, not time, the stamps around a dropout move by up to its length (a 2 s dropout of a
100 Hz motion capture moved stamps by up to 1.1 s). For gait data the break is 50 ms (5 frames
at 100 Hz, a tenth of a step), so a dropout starts a new segment and moves nothing; each
dropout is noted. What pyxdf says while reading (damaged chunks skipped, ...) and what the
file holds that the analysis should know (a stream without samples, a clock reset, dropouts)
become one-line ``notes``.

Stream metadata comes from the stream header: ``name``, ``type``, ``source_id``,
``channel_format``, ``nominal_srate`` and ``desc/channels/channel`` (``label``, ``unit``); the
other text children of ``desc`` (prefex puts ``subject``, ``session_file``, ... there) are kept
in ``desc``.
"""

from __future__ import annotations

import itertools
import logging
import struct
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from types import ModuleType
from typing import Any
from xml.etree import ElementTree

import numpy as np
from numpy.typing import NDArray

from ..errors import SessionFileError, UsageError
from ..files import input_problem

INSTALL_HINT = "pip install 'prefex[lsl]'"
_QUIET_MESSAGES = ("Segments and clock-segments differ",)  # clock resets get their own note
#: pyxdf's jitter break thresholds (module docstring): a gap longer than this ends a segment.
JITTER_BREAK_S = 0.05
JITTER_BREAK_SAMPLES = 5


@dataclass(frozen=True, eq=False)
class XdfStream:
    """One stream: ``values`` is ``(n, channels)`` (numeric), or n lists of strings."""

    stream_id: int
    name: str
    type: str
    source_id: str
    channel_format: str
    nominal_srate_hz: float
    labels: tuple[str, ...]  # one per channel, "" where the header names none
    units: tuple[str, ...]
    desc: dict[str, str]
    time_stamps: NDArray[np.float64]  # (n,) on the recording computer's clock, s
    values: Any
    clock_segments: int  # more than 1: the stream's clock was reset during the recording
    gaps_s: tuple[float, ...] = ()  # the dropouts between its dejittered segments, s

    def __len__(self) -> int:
        return int(self.time_stamps.shape[0])

    @property
    def numeric(self) -> bool:
        return self.channel_format != "string"

    def describe(self) -> str:
        return f"'{self.name}' ({self.type or 'no type'}, {len(self.labels)} ch)"


@dataclass(frozen=True, eq=False)
class XdfRecording:
    path: str
    streams: tuple[XdfStream, ...]
    start_unix_s: float | None  # the file header's datetime (whole seconds), when present
    notes: tuple[str, ...]


def require_pyxdf(option: str = "--xdf") -> ModuleType:
    """pyxdf (the ``lsl`` extra); UsageError naming ``option`` if it is not installed."""
    try:
        import pyxdf
    except ImportError:
        raise UsageError(
            f"{option}: reading XDF needs the pyxdf package ({INSTALL_HINT})"
        ) from None
    return pyxdf


def read_xdf(path: Path | str) -> XdfRecording:
    """Read one XDF file; SessionFileError naming the file if it cannot be read."""
    name = str(path)
    problem = input_problem(path)
    if problem is not None:
        raise SessionFileError(name, problem)
    with open(path, "rb") as probe:
        if probe.read(4) != b"XDF:":
            raise SessionFileError(name, "not an XDF file (it does not start with 'XDF:')")
    pyxdf = require_pyxdf()
    with _captured_log() as messages:
        try:
            raw, header = pyxdf.load_xdf(
                name,
                jitter_break_threshold_seconds=JITTER_BREAK_S,
                jitter_break_threshold_samples=JITTER_BREAK_SAMPLES,
            )
            streams = tuple(_stream(entry) for entry in raw)
        except Exception as exc:  # pyxdf raises what its parsers raise
            raise SessionFileError(name, damaged(exc)) from None
    notes = [f"{name}: pyxdf: {text}" for text in dict.fromkeys(messages)]
    for stream in streams:
        if not len(stream):
            notes.append(f"{name}: stream {stream.describe()} holds no samples")
        if stream.clock_segments > 1:
            notes.append(
                f"{name}: stream {stream.describe()}: its clock was reset during the recording "
                f"({stream.clock_segments} clock segments, each synchronized on its own)"
            )
        if stream.gaps_s:
            notes.append(
                f"{name}: stream {stream.describe()}: {_count(len(stream.gaps_s), 'dropout')} "
                f"(the longest {max(stream.gaps_s):.2f} s); its time stamps are fitted part by "
                "part, none across a dropout"
            )
    return XdfRecording(name, streams, _header_start_s(header), tuple(notes))


def damaged(exc: BaseException) -> str:
    """What is wrong with an XDF file pyxdf could not read, in the user's words (not Python's
    own text, e.g. 'read length must be non-negative or -1')."""
    if isinstance(exc, ElementTree.ParseError):
        line, column = getattr(exc, "position", (0, 0))
        return (
            "damaged: a stream header or the file header is not well-formed XML "
            f"(line {line}, column {column} of that header)"
        )
    if isinstance(exc, (ValueError, EOFError, OverflowError, MemoryError, struct.error)):
        return "damaged: a chunk's length does not fit the file (cut short or overwritten)"
    return f"damaged: its chunks cannot be read as XDF ({type(exc).__name__})"


def _stream(entry: dict[str, Any]) -> XdfStream:
    info = entry["info"]
    desc = _first(info.get("desc"))
    labels, units = _channels(desc, int(_text(info, "channel_count", "0") or 0))
    stamps = np.asarray(entry.get("time_stamps", ()), dtype=np.float64).reshape(-1)
    series = entry.get("time_series")
    fmt = _text(info, "channel_format", "float32")
    values: Any = (
        list(series or [])
        if fmt == "string"
        else np.asarray(series, dtype=np.float64).reshape(len(stamps), len(labels))
    )
    return XdfStream(
        stream_id=int(info.get("stream_id", 0)),
        name=_text(info, "name"),
        type=_text(info, "type"),
        source_id=_text(info, "source_id"),
        channel_format=fmt,
        nominal_srate_hz=float(_text(info, "nominal_srate", "0") or 0),
        labels=labels,
        units=units,
        desc=_desc_texts(desc),
        time_stamps=stamps,
        values=values,
        clock_segments=len(info.get("clock_segments") or ()) or 1,
        gaps_s=_gaps_s(stamps, info.get("segments") or (), info.get("clock_segments") or ()),
    )


def _gaps_s(stamps: NDArray[np.float64], segments: Any, resets: Any) -> tuple[float, ...]:
    """The time from each segment's last stamp to the next one's first (pyxdf's segments),
    leaving out the breaks at a clock reset (they have their own note)."""
    bounds = sorted((int(a), int(b)) for a, b in segments)
    reset_starts = {int(a) for a, _ in resets}
    return tuple(
        float(stamps[start] - stamps[stop])
        for (_, stop), (start, _) in itertools.pairwise(bounds)
        if 0 <= stop < start < len(stamps) and start not in reset_starts
    )


def _count(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def _first(value: Any) -> Any:
    """pyxdf keeps every XML child as a list of its occurrences: the first, or None."""
    if isinstance(value, list):
        return value[0] if value else None
    return value


def _text(mapping: Any, key: str, default: str = "") -> str:
    value = _first(mapping.get(key)) if isinstance(mapping, dict) else None
    return value.strip() if isinstance(value, str) else default


def _channels(desc: Any, count: int) -> tuple[tuple[str, ...], tuple[str, ...]]:
    listed = _first(desc.get("channels")) if isinstance(desc, dict) else None
    entries = listed.get("channel", []) if isinstance(listed, dict) else []
    labels = [_text(e, "label") for e in entries][:count]
    units = [_text(e, "unit") for e in entries][:count]
    missing = count - len(labels)
    return tuple(labels + [""] * missing), tuple(units + [""] * missing)


def _desc_texts(desc: Any) -> dict[str, str]:
    if not isinstance(desc, dict):
        return {}
    return {key: _text(desc, key) for key, value in desc.items() if isinstance(_first(value), str)}


def _header_start_s(header: Any) -> float | None:
    text = _text(header.get("info") if isinstance(header, dict) else None, "datetime")
    for pattern in ("%Y-%m-%dT%H:%M:%S%z", "%Y-%m-%dT%H:%M:%S.%f%z"):
        try:
            return datetime.strptime(text, pattern).timestamp()
        except ValueError:
            continue
    return None


class _Collect(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        text = " ".join(record.getMessage().split())
        if not any(quiet in text for quiet in _QUIET_MESSAGES):
            self.messages.append(text)


@contextmanager
def _captured_log() -> Iterator[list[str]]:
    """pyxdf's warnings and errors, kept (not printed) while the block runs."""
    logger = logging.getLogger("pyxdf")
    handler = _Collect()
    saved = logger.propagate, logger.level
    logger.addHandler(handler)
    logger.propagate = False
    logger.setLevel(logging.WARNING)
    try:
        yield handler.messages
    finally:
        logger.removeHandler(handler)
        logger.propagate, logger.level = saved[0], saved[1]
