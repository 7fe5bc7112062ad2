"""The two LSL outlets of one session (or validation): their stream info and metadata.

Each stream's ``desc`` follows the XDF meta-data conventions: ``channels/channel`` with
``label``, ``unit``, ``type`` (and prefex's ``description``); ``acquisition`` with
``manufacturer`` and ``model`` (the device address); and prefex's own keys ``subject``,
``session_file``, ``kind``, ``protocol``, ``protocol_source``, ``software``. A recorder keeps
the header it saw first for a ``source_id``: after a resume or a validation, the ``lsl_clock``
marker names the file each stretch of markers belongs to.

liblsl pushes asynchronously: a push copies the samples into one queue per connected inlet and
returns; liblsl's own threads send them, and a queue that fills up (a slow or stalled
consumer) drops its oldest samples. Nothing a consumer or the network does blocks a push.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..errors import SessionAborted
from .layout import (
    MANUFACTURER,
    MARKER_CHANNEL,
    MARKER_STREAM,
    MARKER_TYPE,
    TELEMETRY_CHANNELS,
    TELEMETRY_STREAM,
    TELEMETRY_TYPE,
    Channel,
    source_id,
)
from .library import load_pylsl

#: Seconds of samples liblsl buffers per consumer before it drops the oldest (LSL's default).
MAX_BUFFERED_S = 360
POLL_S = 0.05
#: How long closed outlets stay up for a connected consumer to receive the last samples, s.
LINGER_S = 0.5


@dataclass(frozen=True)
class StreamsSpec:
    """What the outlets say about the session they publish."""

    subject: str
    device: str  # the exoskeleton address: "sim" or "tcp://HOST:PORT"
    session_file: str
    kind: str  # "session" or "validation"
    protocol: str
    protocol_source: str | None
    rate_hz: float  # the device's telemetry rate
    software: str

    @property
    def marker_source_id(self) -> str:
        return source_id(self.subject, self.device, "markers")

    @property
    def telemetry_source_id(self) -> str:
        return source_id(self.subject, self.device, "telemetry")


class LslStreams:
    """The marker and telemetry outlets, discoverable from construction until :meth:`close`."""

    def __init__(self, spec: StreamsSpec) -> None:
        pylsl = load_pylsl()
        self.spec = spec
        self.local_clock: Callable[[], float] = pylsl.local_clock
        markers = pylsl.StreamInfo(
            MARKER_STREAM, MARKER_TYPE, 1, 0.0, "string", spec.marker_source_id
        )
        _describe(markers.desc(), spec, (MARKER_CHANNEL,))
        telemetry = pylsl.StreamInfo(
            TELEMETRY_STREAM,
            TELEMETRY_TYPE,
            len(TELEMETRY_CHANNELS),
            spec.rate_hz,
            "float32",
            spec.telemetry_source_id,
        )
        _describe(telemetry.desc(), spec, TELEMETRY_CHANNELS)
        self.markers: Any = pylsl.StreamOutlet(markers, max_buffered=MAX_BUFFERED_S)
        self.telemetry: Any = pylsl.StreamOutlet(telemetry, max_buffered=MAX_BUFFERED_S)

    def recorder_connected(self) -> bool:
        """True once an inlet (a recorder) is connected to both streams."""
        if self.markers is None or self.telemetry is None:
            return False
        return bool(self.markers.have_consumers() and self.telemetry.have_consumers())

    def wait_for_recorder(self, timeout_s: float, keep_waiting: Callable[[], bool]) -> bool:
        """Wait until a recorder is connected (True), ``timeout_s`` passes or ``keep_waiting``
        says stop (False). ``keep_waiting`` is asked every POLL_S (it polls the keys)."""
        deadline = time.monotonic() + timeout_s
        while not self.recorder_connected():
            if time.monotonic() >= deadline or not keep_waiting():
                return False
            time.sleep(POLL_S)
        return True

    def close(self, linger_s: float = LINGER_S) -> None:
        """Destroy the outlets: the streams disappear from the network. With a consumer
        connected, first wait ``linger_s``: liblsl drops what its sending threads have not
        yet handed to the network when an outlet is destroyed (markers pushed right before
        a destroy are lost; a linger of LINGER_S lets them go out first)."""
        if self.markers is None and self.telemetry is None:
            return
        connected = any(
            o is not None and o.have_consumers() for o in (self.markers, self.telemetry)
        )
        if connected:
            time.sleep(linger_s)
        self.markers = None  # pylsl destroys an outlet when its last reference goes
        self.telemetry = None


def _describe(desc: Any, spec: StreamsSpec, channels: tuple[Channel, ...]) -> None:
    listed = desc.append_child("channels")
    for channel in channels:
        entry = listed.append_child("channel")
        entry.append_child_value("label", channel.label)
        entry.append_child_value("unit", channel.unit)
        entry.append_child_value("type", channel.type)
        entry.append_child_value("description", channel.description)
    acquisition = desc.append_child("acquisition")
    acquisition.append_child_value("manufacturer", MANUFACTURER)
    acquisition.append_child_value("model", spec.device)
    for key, value in (
        ("subject", spec.subject),
        ("session_file", spec.session_file),
        ("kind", spec.kind),
        ("protocol", spec.protocol),
        ("protocol_source", spec.protocol_source or ""),
        ("software", spec.software),
    ):
        desc.append_child_value(key, value)


def open_streams(
    spec: StreamsSpec,
    wait_s: float,
    notice: Callable[[str], None],
    poll_keys: Callable[[], list[str]],
) -> LslStreams:
    """The outlets, held until a recorder has connected to both streams or ``wait_s`` has
    passed (S starts at once, Q aborts): an inlet receives only what is pushed after it
    connects, so the recorder must be there before the session's first marker."""
    streams = LslStreams(spec)
    if wait_s <= 0:
        return streams

    def keep_waiting() -> bool:
        for key in (k.lower() for k in poll_keys()):
            if key == "q":
                raise SessionAborted(
                    "aborted by the experimenter (Q) while waiting for an LSL recorder; "
                    "nothing was recorded"
                )
            if key == "s":
                return False
        return True

    # short enough for one line of the live display; the stream names are in docs/lsl-streams.md
    notice(f"LSL: waiting {wait_s:g} s for a recorder (LabRecorder); S starts now, Q quits.")
    try:
        connected = streams.wait_for_recorder(wait_s, keep_waiting)
    except BaseException:
        streams.close()
        raise
    notice(
        "LSL: a recorder is connected to both streams."
        if connected
        else "LSL: no recorder connected to both streams; publishing anyway."
    )
    return streams
