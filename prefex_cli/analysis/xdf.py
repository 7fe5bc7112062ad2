"""Reading an XDF recording (LabRecorder's file) with pyxdf, into plain stream records.

``pyxdf.load_xdf`` reads every chunk, synchronizes each stream's clock onto the recording
computer's from its ClockOffset chunks (handling clock resets: a stream whose clock jumped is
synchronized segment by segment), and dejitters regular streams (a linear fit of the time
stamps per segment). What it says while reading (damaged chunks skipped, ...) and what the
file holds that the analysis should know (a stream without samples, a clock reset) become
one-line ``notes``.

Stream metadata comes from the stream header: ``name``, ``type``, ``source_id``,
``channel_format``, ``nominal_srate`` and ``desc/channels/channel`` (``label``, ``unit``); the
other text children of ``desc`` (prefex puts ``subject``, ``session_file``, ... there) are kept
in ``desc``.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import SessionFileError, UsageError
from ..files import input_problem

INSTALL_HINT = "pip install 'prefex[lsl]'"
_QUIET_MESSAGES = ("Segments and clock-segments differ",)  # clock resets get their own note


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
            raw, header = pyxdf.load_xdf(name)
        except Exception as exc:  # pyxdf raises what its parsers raise
            raise SessionFileError(name, f"not a readable XDF file ({exc})") from None
    streams = tuple(_stream(entry) for entry in raw)
    notes = [f"{name}: pyxdf: {text}" for text in dict.fromkeys(messages)]
    for stream in streams:
        if not len(stream):
            notes.append(f"{name}: stream {stream.describe()} holds no samples")
        if stream.clock_segments > 1:
            notes.append(
                f"{name}: stream {stream.describe()}: its clock was reset during the recording "
                f"({stream.clock_segments} clock segments, each synchronized on its own)"
            )
    return XdfRecording(name, streams, _header_start_s(header), tuple(notes))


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
    )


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
