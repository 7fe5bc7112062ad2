"""Whether an external motion-capture recording belongs to a session: the refusal rules.

One place for every recording joined to a session from outside its file (an MVNX export, an
XDF recording): :func:`fit_recording` aligns it (alignment.py) and either accepts it
(:class:`Fitted`, the frames on the session clock) or refuses it (:class:`Refused`, one line
saying why). An XDF recording aligned by prefex's markers is already on the session clock:
:func:`check_placed` applies the same rules to it (the correlation at the markers' alignment,
no lag searched), so a motion-capture stream whose time stamps are off (a capture computer that
stamps its frames late, a stream that is not motion capture at all) is refused, not "aligned
by markers". A refused recording is not used for anything; the subject keeps the session
file's own motion capture if it has one, else none (no synergies, stance/swing from the
exoskeleton), and the report says which (:func:`instead_of`).

The rules, in order:

1. Gait events: at least ``MIN_STRIKES`` heel strikes (foot-contact rising edges) on each leg.
   Without them there are no cycles to cut and nothing to align by.
2. Overlap in time: with the recording's Unix start (MVNX ``ms``) and the session's
   ``origin_ns`` both known, their clocks place the recording; it must overlap the
   session's telemetry by at least ``MIN_OVERLAP_S`` (alignment.MIN_OVERLAP_S, 10 s). A
   recording of another day or another hour is refused here, never moved onto the session
   by its first heel strike. Without Unix times the first heel strikes place it, and the same
   overlap is required.
3. Correlation: after the fine step, the mean Pearson correlation of motion-capture hip
   flexion with the encoder hip angle (both legs) must be at least ``MIN_CORRELATION`` (0.5).
   A recording of the same walk correlates at 0.9 or more; a walk of another session or
   another person drifts out of phase over the overlap and correlates near 0. No overlap long
   enough to correlate (NaN) is refused too.
4. Heel strikes: within the overlap, on each leg, the recording's heel strikes (foot-contact
   rising edges) and the exoskeleton's must pair up within ``STRIKE_TOLERANCE_S`` (150 ms,
   gait.match_strikes): at least ``MIN_MATCHED`` (half) of the exoskeleton's strikes matched,
   and at least half of the recording's. A recording shifted in time (a dropout bridged by one
   time-stamp line, stamps late) matches few of them; a stream that is not gait (an EEG
   channel read as foot contact "strikes" thousands of times) matches few of its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..records.session import SessionData
from ..records.telemetry import MocapBlock, TelemetryBlock
from .alignment import (
    MIN_OVERLAP_S,
    Alignment,
    align_recording,
    best_offset,
    correlation_at,
    overlap_s,
    shifted,
)
from .gait import contact_edges, match_strikes, strikes_from_flags
from .timeline import on_session_clock

MIN_STRIKES = 2
MIN_CORRELATION = 0.5
MIN_MATCHED = 0.5
STRIKE_TOLERANCE_S = 0.15


@dataclass(frozen=True, eq=False)
class Fitted:
    """An accepted recording: its frames on the session clock, and how it was aligned."""

    mocap: MocapBlock
    alignment: Alignment

    @property
    def source(self) -> str:
        """How the report names it (after the file's name)."""
        a = self.alignment
        return f"aligned by {a.method}: offset {a.offset_s:.3f} s, r = {a.correlation:.2f}"


@dataclass(frozen=True)
class Refused:
    """A refused recording: why, in one line without the file's name."""

    reason: str


def fit_recording(
    mocap: MocapBlock, start_unix_ms: float | None, session: SessionData, contacts: bool = True
) -> Fitted | Refused:
    """Apply the rules (module docstring) to ``mocap`` (times from the recording's start).
    ``contacts=False``: a recording with no foot-contact channel at all (an XDF stream of
    joint angles only), to which rules 1 and 4 cannot apply; it has no cycles of its own."""
    events = _gait_events(mocap) if contacts else None
    if events is not None:
        return Refused(events)
    on_clock = on_session_clock(session)
    telemetry = on_clock.telemetry
    if not len(telemetry):
        return Refused("the session has no telemetry to align the recording to")
    origin_ns = session.metadata.origin_ns
    if start_unix_ms is not None and origin_ns:
        offset = start_unix_ms / 1e3 - origin_ns / 1e9
        overlap = overlap_s(mocap, telemetry, offset)
        if overlap < MIN_OVERLAP_S:
            return Refused(_no_overlap(mocap, telemetry.time_s, offset, overlap))
    alignment = align_recording(mocap, start_unix_ms, session)
    overlap = overlap_s(mocap, telemetry, alignment.offset_s)
    if overlap < MIN_OVERLAP_S:
        return Refused(
            f"it overlaps the session by {max(overlap, 0.0):.1f} s once aligned by "
            f"{alignment.method} (at least {MIN_OVERLAP_S:g} s needed)"
        )
    if not math.isfinite(alignment.correlation) or alignment.correlation < MIN_CORRELATION:
        shown = (
            "nan" if not math.isfinite(alignment.correlation) else f"{alignment.correlation:.2f}"
        )
        return Refused(
            f"its hip flexion correlates with the exoskeleton's hip angle at r = {shown} at "
            f"best (aligned by {alignment.method}; at least {MIN_CORRELATION:g} needed): "
            "not a recording of this walk"
        )
    placed = shifted(mocap, alignment.offset_s)
    strikes = _strikes_disagree(placed, telemetry, alignment.method) if contacts else None
    return strikes if strikes is not None else Fitted(placed, alignment)


def check_placed(
    mocap: MocapBlock, session: SessionData, method: str, contacts: bool = True
) -> Refused | None:
    """The rules for a recording already on the session clock (aligned by ``method``, e.g.
    prefex's markers): gait events, overlap, the correlation where it is (no lag searched) and
    the heel strikes (``contacts`` as for :func:`fit_recording`). None when it passes."""
    events = _gait_events(mocap) if contacts else None
    if events is not None:
        return Refused(events)
    telemetry = on_session_clock(session).telemetry
    if not len(telemetry):
        return Refused("the session has no telemetry to align the recording to")
    overlap = overlap_s(mocap, telemetry, 0.0)
    if overlap < MIN_OVERLAP_S:
        return Refused(
            f"it overlaps the session by {max(overlap, 0.0):.1f} s once aligned by {method} "
            f"(at least {MIN_OVERLAP_S:g} s needed)"
        )
    correlation = correlation_at(mocap, session)
    if not math.isfinite(correlation) or correlation < MIN_CORRELATION:
        shown = "nan" if not math.isfinite(correlation) else f"{correlation:.2f}"
        return Refused(
            f"aligned by {method}, its hip flexion correlates with the exoskeleton's hip angle "
            f"at r = {shown} (at least {MIN_CORRELATION:g} needed){_moved(mocap, session)}"
        )
    return _strikes_disagree(mocap, telemetry, method) if contacts else None


def _moved(mocap: MocapBlock, session: SessionData) -> str:
    """Where the recording would fit, when a shift within half a stride makes it fit."""
    best = best_offset(mocap, session)
    if not math.isfinite(best.correlation) or best.correlation < MIN_CORRELATION:
        return ": not a recording of this walk"
    return (
        f"; moved by {best.offset_s:+.2f} s it would correlate at "
        f"r = {best.correlation:.2f}: its time stamps are off by that much"
    )


def _strikes_disagree(mocap: MocapBlock, telemetry: TelemetryBlock, method: str) -> Refused | None:
    """Rule 4 for ``mocap`` on the session clock: None when the heel strikes pair up."""
    start = max(float(mocap.time_s[0]), float(telemetry.time_s[0]))
    stop = min(float(mocap.time_s[-1]), float(telemetry.time_s[-1]))
    counts = []
    for leg in (0, 1):
        exo = strikes_from_flags(telemetry.time_s, telemetry.heel_strike[:, leg])
        own, _ = contact_edges(mocap.time_s, mocap.foot_contact[:, leg])
        exo = exo[(exo >= start) & (exo <= stop)]
        own = own[(own >= start) & (own <= stop)]
        agreement = match_strikes(exo, own, leg, STRIKE_TOLERANCE_S)
        counts.append((agreement.matched, exo.size, own.size))
    if all(
        matched >= MIN_MATCHED * exo and matched >= MIN_MATCHED * own
        for matched, exo, own in counts
    ):
        return None
    (m0, e0, o0), (m1, e1, o1) = counts
    return Refused(
        f"aligned by {method}, its heel strikes match the exoskeleton's within "
        f"{STRIKE_TOLERANCE_S * 1e3:.0f} ms for {m0} of {e0} right and {m1} of {e1} left "
        f"strikes, out of its own {o0} right and {o1} left (at least half of each needed)"
    )


def instead_of(session: SessionData) -> str:
    """What the subject's analysis uses when a recording is refused."""
    if len(session.mocap):
        return "the motion capture recorded in the session file"
    return "no motion capture (no synergies; stance/swing from the exoskeleton)"


def _gait_events(mocap: MocapBlock) -> str | None:
    """Why the recording has too few gait events, None when it has enough."""
    if not len(mocap):
        return "it holds no frames"
    counts = [contact_edges(mocap.time_s, mocap.foot_contact[:, leg])[0].size for leg in (0, 1)]
    if min(counts) < MIN_STRIKES:
        return (
            f"no gait events: {counts[0]} right and {counts[1]} left heel strikes (foot "
            f"contacts) in {_duration_s(mocap):.1f} s (at least {MIN_STRIKES} per leg needed)"
        )
    return None


def _no_overlap(mocap: MocapBlock, telemetry_s: np.ndarray, offset_s: float, overlap: float) -> str:
    start = float(mocap.time_s[0] + offset_s)
    session_s = float(telemetry_s[-1] - telemetry_s[0])
    return (
        f"by its Unix time it starts {_signed(start)} from the session's start and lasts "
        f"{_duration_s(mocap):.1f} s, overlapping the session's {session_s:.1f} s of "
        f"telemetry by {max(overlap, 0.0):.1f} s (at least {MIN_OVERLAP_S:g} s needed)"
    )


def _signed(seconds: float) -> str:
    if abs(seconds) >= 86_400:
        return f"{seconds / 86_400:+.1f} days"
    if abs(seconds) >= 3_600:
        return f"{seconds / 3_600:+.1f} h"
    return f"{seconds:+.1f} s"


def _duration_s(mocap: MocapBlock) -> float:
    return float(mocap.time_s[-1] - mocap.time_s[0]) if len(mocap) > 1 else 0.0
