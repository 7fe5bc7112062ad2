"""An XDF recording's motion capture on a session's clock (``prefex analyze --xdf``).

With prefex's markers in the recording (the ``prefex-markers`` stream of ``--lsl``) the
alignment is exact, with no cross-correlation: each marker is an event of the session file
(matched by kind and log time ``time_ns``, from a stream of the same subject), so for every
matched marker ``session time = (time_ns - origin_ns) / 1e9`` is known, and its XDF time stamp
is on the same clock as the motion capture's (pyxdf synchronized both onto the recording
computer's clock). Session time is then a line in XDF time, fitted by least squares over the
matched markers: the offset, and the rate of the session clock against the recording
computer's (two computers' clocks drift apart by tens of ppm: 45 ms over 15 minutes at 50 ppm;
markers spanning less than MIN_FIT_SPAN_S give the offset only). The largest deviation from
the line (``residual``) is reported. prefex markers none of which is this session's (another
subject, another session) refuse the file.

Without prefex's markers the MVNX rules apply (alignment.py): a coarse offset from the file
header's start time (the recording computer's wall clock, whole seconds, taken as the time of
the file's earliest sample), or the first heel strikes, then the cross-correlation of hip
flexion with the exoskeleton's encoder angle.

Either way the refusal rules of recording_fit.py decide whether the recording may be joined
(overlap, gait events, correlation, heel strikes against the exoskeleton's): with markers, at
the markers' alignment (``check_placed``); without, as for MVNX (``fit_recording``). A refused
recording raises SessionFileError, one line: "not joined to subject S1's session: <why>; the
report uses <what instead>".
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import SessionFileError
from ..lsl.layout import MARKER_STREAM, MARKER_TYPE, Marker, is_prefex_stream, parse_marker
from ..records.events import EventKind
from ..records.session import SessionData
from ..records.telemetry import MocapBlock
from .alignment import shifted
from .recording_fit import Refused, check_placed, fit_recording, instead_of
from .trials import origin_ns
from .xdf import XdfRecording, read_xdf
from .xdf_mocap import XdfOptions, find_mocap

#: Markers that disagree with the fit by more than this are worth a warning, s.
RESIDUAL_WARNING_S = 0.002
#: Markers spanning less than this give the offset only (no clock rate), s.
MIN_FIT_SPAN_S = 10.0


@dataclass(frozen=True, eq=False)
class XdfImport:
    mocap: MocapBlock  # on the session clock
    source: str  # one line for the report: file, stream, how it was aligned
    warnings: tuple[str, ...]


def import_xdf(path: Path | str, session: SessionData, options: XdfOptions) -> XdfImport:
    """:func:`align_xdf` of the file at ``path``, its reading notes among the warnings."""
    recording = read_xdf(path)
    imported = align_xdf(recording, session, options)
    return XdfImport(imported.mocap, imported.source, (*recording.notes, *imported.warnings))


def align_xdf(recording: XdfRecording, session: SessionData, options: XdfOptions) -> XdfImport:
    """The recording's motion capture on ``session``'s clock; SessionFileError (one line)
    when the recording holds none that can be used. ``warnings`` leave out reading notes."""
    channels = find_mocap(recording, options)
    mocap = channels.block()
    warnings: list[str] = []
    contacts = any(channels.contacts)
    if not contacts:
        warnings.append(
            f"{recording.path}: {channels.describe()} has no foot contacts; "
            "no motion-capture cycles"
        )
    name = Path(recording.path).name
    markers = prefex_markers(recording)
    if markers:
        fit = marker_fit(recording.path, markers, session)
        if fit.residual_s > RESIDUAL_WARNING_S:
            warnings.append(
                f"{recording.path}: prefex markers disagree by up to "
                f"{fit.residual_s * 1e3:.1f} ms after clock synchronization"
            )
        placed = replace(mocap, time_s=fit.session_s(mocap.time_s))
        refused = check_placed(placed, session, f"{fit.matched} prefex markers", contacts)
        if refused is not None:
            raise _refusal(recording.path, session, refused)
        source = f"XDF {name}, {channels.describe()}, aligned by {fit.describe()}"
        return XdfImport(placed, source, tuple(warnings))
    first_s = float(mocap.time_s[0]) if len(mocap) else 0.0
    relative = shifted(mocap, -first_s)
    fitted = fit_recording(relative, _start_unix_ms(recording, first_s), session, contacts)
    if isinstance(fitted, Refused):
        raise _refusal(recording.path, session, fitted)
    alignment = fitted.alignment
    source = (
        f"XDF {name}, {channels.describe()}, no prefex markers: aligned by {alignment.method} "
        f"(offset {alignment.offset_s - first_s:.3f} s, r = {alignment.correlation:.2f})"
    )
    return XdfImport(fitted.mocap, source, tuple(warnings))


def _refusal(path: str, session: SessionData, refused: Refused) -> SessionFileError:
    return SessionFileError(
        path,
        f"not joined to subject {session.subject}'s session: {refused.reason}; "
        f"the report uses {instead_of(session)}",
    )


@dataclass(frozen=True)
class MarkerFit:
    """``session time = intercept_s + rate * (xdf time - reference_s)``, from the markers."""

    reference_s: float
    intercept_s: float
    rate: float
    matched: int
    residual_s: float  # the largest |session time - fit| over the matched markers

    def session_s(self, xdf_s: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.intercept_s + self.rate * (xdf_s - self.reference_s)

    def describe(self) -> str:
        offset = self.intercept_s - self.reference_s
        return (
            f"{self.matched} prefex markers (offset {offset:.4f} s, clock rate "
            f"{(self.rate - 1) * 1e6:+.1f} ppm, residual {self.residual_s * 1e3:.2f} ms)"
        )


class Stamped(NamedTuple):
    """A prefex marker as recorded: its XDF time and the subject its stream names."""

    xdf_s: float
    marker: Marker
    subject: str  # the stream's desc/subject ("" when it names none)


def prefex_markers(recording: XdfRecording) -> list[Stamped]:
    """Every prefex marker in the recording, in time order."""
    found: list[Stamped] = []
    for stream in recording.streams:
        if stream.numeric or not is_prefex_stream(stream.name, stream.source_id):
            continue
        if stream.name != MARKER_STREAM and stream.type != MARKER_TYPE:
            continue
        subject = stream.desc.get("subject", "")
        for stamp, sample in zip(stream.time_stamps, stream.values, strict=True):
            marker = parse_marker(sample[0]) if sample else None
            if marker is not None and np.isfinite(stamp):
                found.append(Stamped(float(stamp), marker, subject))
    return sorted(found, key=lambda stamped: stamped.xdf_s)


def marker_fit(path: str, markers: list[Stamped], session: SessionData) -> MarkerFit:
    """The line through (XDF time, session time) of the markers that are ``session``'s events
    (same kind and log time, from a stream of the same subject; module docstring);
    SessionFileError when none is."""
    events = {(e.kind, e.time_ns) for e in session.events}
    origin = origin_ns(session)
    pairs = np.array(
        [
            (s.xdf_s, (s.marker.time_ns - origin) / 1e9)
            for s in markers
            if (s.marker.kind, s.marker.time_ns) in events and s.subject in ("", session.subject)
        ]
    ).reshape(-1, 2)
    if not len(pairs):
        raise SessionFileError(
            path, f"its prefex markers are of {_other(markers)}, not of {session.path}"
        )
    xdf_s, session_s = pairs[:, 0], pairs[:, 1]
    reference = float(np.mean(xdf_s))
    if len(pairs) >= 2 and np.ptp(xdf_s) >= MIN_FIT_SPAN_S:
        rate, intercept = np.polyfit(xdf_s - reference, session_s, 1)
    else:  # too short to see a clock rate: the offset alone
        rate, intercept = 1.0, float(np.median(session_s - (xdf_s - reference)))
    fit = MarkerFit(reference, float(intercept), float(rate), len(pairs), 0.0)
    residual = float(np.max(np.abs(session_s - fit.session_s(xdf_s))))
    return replace(fit, residual_s=residual)


def _other(markers: list[Stamped]) -> str:
    """Which session the markers are of: its subject and start, from its first markers."""
    subjects = sorted({s.subject for s in markers if s.subject}) or sorted(
        {
            str(s.marker.data["subject"])
            for s in markers
            if s.marker.kind == EventKind.SESSION_START and "subject" in s.marker.data
        }
    )
    first = datetime.fromtimestamp(markers[0].marker.time_ns / 1e9, UTC)
    who = f"subject {', '.join(subjects)}" if subjects else "another session"
    return f"{who}, from {first:%Y-%m-%d %H:%M:%S} UTC"


def _start_unix_ms(recording: XdfRecording, first_s: float) -> float | None:
    """Unix ms of the motion capture's first frame, from the header's start time."""
    starts = [float(s.time_stamps.min()) for s in recording.streams if len(s)]
    if recording.start_unix_s is None or not starts:
        return None
    return (recording.start_unix_s + (first_s - min(starts))) * 1e3
