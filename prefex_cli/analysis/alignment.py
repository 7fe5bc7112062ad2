"""Aligning an external motion-capture recording (MVNX) to a session's clock.

The aligned time of a frame is ``time_s + offset_s`` on the session clock (timeline.py). Two
steps:

1. Coarse. If the recording has its Unix start (MVNX ``ms``) and the session its ``origin_ns``
   (host Unix ns at session time 0): ``offset = start_unix_s - origin_s``. This needs the two
   computers' clocks to agree (NTP) to within half a stride. Otherwise, or if the coarse guess
   leaves less than ten seconds of overlap with the telemetry: first heel strikes (the first
   right-leg strike of the recording is taken to be the first right-leg strike of the
   exoskeleton). Whether a recording may be aligned at all (it overlaps the session, has gait
   events, correlates) is decided by recording_fit.py, which callers go through.
2. Fine. Cross-correlation of hip flexion (motion capture) with the encoder hip angle, both
   legs, on a 100 Hz grid over the overlap, for lags within half a median stride of the coarse
   offset (a gait signal repeats every stride, so a wider search would be ambiguous). The lag
   with the highest mean Pearson correlation is kept.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..records.session import SessionData
from ..records.telemetry import RIGHT, MocapBlock, TelemetryBlock
from .gait import contact_edges, strikes_from_flags
from .timeline import on_session_clock

GRID_HZ = 100.0
MIN_OVERLAP_S = 10.0
MAX_FINE_SECONDS = 300.0  # correlate over at most this much overlap (enough, and bounded)


@dataclass(frozen=True)
class Alignment:
    offset_s: float  # session (device) time = recording time + offset_s
    method: str  # "unix time + cross-correlation" | "first heel strike + cross-correlation"
    correlation: float  # the best mean correlation (NaN if the fine step could not run)


def align_recording(
    mocap: MocapBlock, start_unix_ms: float | None, session: SessionData
) -> Alignment:
    """The offset that puts ``mocap`` on the session clock (module docstring)."""
    session = on_session_clock(session)
    telemetry = session.telemetry
    coarse, method = _coarse(mocap, start_unix_ms, session)
    stride_s = _median_stride_s(telemetry)
    offset, correlation = _fine(mocap, telemetry, coarse, 0.5 * stride_s)
    return Alignment(offset, f"{method} + cross-correlation", correlation)


def correlation_at(mocap: MocapBlock, session: SessionData, offset_s: float = 0.0) -> float:
    """The mean correlation of hip flexion with the encoder hip angle at ``offset_s``, no lag
    searched (NaN when the overlap is too short to correlate)."""
    return _fine(mocap, on_session_clock(session).telemetry, offset_s, 0.0)[1]


def best_offset(mocap: MocapBlock, session: SessionData, offset_s: float = 0.0) -> Alignment:
    """The fine step alone around ``offset_s`` (lags within half a median stride)."""
    telemetry = on_session_clock(session).telemetry
    offset, correlation = _fine(mocap, telemetry, offset_s, 0.5 * _median_stride_s(telemetry))
    return Alignment(offset, "cross-correlation", correlation)


def shifted(mocap: MocapBlock, offset_s: float) -> MocapBlock:
    return replace(mocap, time_s=mocap.time_s + offset_s)


def _coarse(
    mocap: MocapBlock, start_unix_ms: float | None, session: SessionData
) -> tuple[float, str]:
    telemetry = session.telemetry
    origin = session.metadata.origin_ns
    if start_unix_ms is not None and origin and len(telemetry):
        offset = start_unix_ms / 1e3 - origin / 1e9
        if overlap_s(mocap, telemetry, offset) >= MIN_OVERLAP_S:
            return offset, "unix time"
    exo = strikes_from_flags(telemetry.time_s, telemetry.heel_strike[:, RIGHT])
    capture, _ = contact_edges(mocap.time_s, mocap.foot_contact[:, RIGHT])
    if exo.size and capture.size:
        return float(exo[0] - capture[0]), "first heel strike"
    start = float(telemetry.time_s[0] - mocap.time_s[0]) if len(telemetry) and len(mocap) else 0.0
    return start, "recording starts"


def overlap_s(mocap: MocapBlock, telemetry: TelemetryBlock, offset_s: float) -> float:
    if not len(mocap) or not len(telemetry):
        return 0.0
    start = max(mocap.time_s[0] + offset_s, telemetry.time_s[0])
    stop = min(mocap.time_s[-1] + offset_s, telemetry.time_s[-1])
    return float(stop - start)


def _median_stride_s(telemetry: TelemetryBlock) -> float:
    strikes = strikes_from_flags(telemetry.time_s, telemetry.heel_strike[:, RIGHT])
    durations = np.diff(strikes)
    return float(np.median(durations)) if durations.size else 1.1


def _fine(
    mocap: MocapBlock, telemetry: TelemetryBlock, coarse_s: float, half_window_s: float
) -> tuple[float, float]:
    overlap_start = (
        max(mocap.time_s[0] + coarse_s, telemetry.time_s[0]) + half_window_s
        if len(mocap) and len(telemetry)
        else 0.0
    )
    overlap_stop = (
        min(mocap.time_s[-1] + coarse_s, telemetry.time_s[-1]) - half_window_s
        if len(mocap) and len(telemetry)
        else 0.0
    )
    overlap_stop = min(overlap_stop, overlap_start + MAX_FINE_SECONDS)
    if overlap_stop - overlap_start < 2 * half_window_s + 1.0:
        return coarse_s, float("nan")
    grid = np.arange(overlap_start, overlap_stop, 1.0 / GRID_HZ)
    lags = np.arange(-half_window_s, half_window_s + 0.5 / GRID_HZ, 1.0 / GRID_HZ)
    scores = np.zeros(lags.size)
    for leg in range(2):
        exo = _standardized(np.interp(grid, telemetry.time_s, telemetry.hip_angle_deg[:, leg]))
        for index, lag in enumerate(lags):
            capture = np.interp(grid - coarse_s - lag, mocap.time_s, mocap.hip_flexion_deg[:, leg])
            scores[index] += float(np.mean(exo * _standardized(capture))) / 2
    best = int(np.argmax(scores))
    return coarse_s + float(lags[best]), float(scores[best])


def _standardized(values: NDArray[np.float64]) -> NDArray[np.float64]:
    spread = float(np.std(values))
    return (values - np.mean(values)) / spread if spread > 0 else values * 0.0
