"""The derived live channels: what the eye wants during a session, published live only.

None of these is recorded: each is computed from what the session file records (the profiles
in its metadata, the telemetry, the phase events), so a recorded file holds everything they
show; docs/foxglove.md says which layout panels use them.

- ``/prefex/live/profile``: the profile in force (sent at every phase start and again every
  second, so a viewer that connects late has it): its id, label, six features and its lobe
  curve, ``torque_nm`` at ``phase_pct`` = 0, 1, ..., 100 %GC (the protocol's lobe shape and
  torque limit; zeros while assistance is off).
- ``/prefex/live/stride/right`` and ``/prefex/live/stride/left``: that leg's last complete
  stride (heel strike to heel strike), commanded and measured torque resampled on the same
  101 phases, beside the lobe curve of the profile that was on: one Plot panel with the phase
  as its x axis overlays them.
- ``/prefex/live/status``: the phase now, its comparison and the countdown (5 times a second
  and at every change); the countdown stands still while the session is paused.

Everything runs on the session's thread, in the pump (every 50 ms or less), never on the
500 Hz controller's: a stride is resampled once per heel strike (about 550 samples, a few
tens of microseconds).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..log.channels import ChannelSpec
from ..profiles import TorqueProfile
from ..protocol import ProtocolSpec
from ..records.events import EventData, PhaseStart
from ..records.features import FEATURE_NAMES
from ..records.session import SessionMetadata
from ..records.telemetry import TelemetryBlock

PROFILE_TOPIC = "/prefex/live/profile"
STRIDE_TOPICS = {"right": "/prefex/live/stride/right", "left": "/prefex/live/stride/left"}
STATUS_TOPIC = "/prefex/live/status"
#: The phases the curves are given at, %GC.
PHASE_GRID = np.arange(101, dtype=float)
STATUS_PERIOD_S = 0.2
PROFILE_REPEAT_S = 1.0
#: A stride longer than this (standing, a lost heel strike) is not shown.
MAX_STRIDE_S = 4.0
_MIN_STRIDE_SAMPLES = 20


def _num(text: str) -> dict[str, Any]:
    return {"type": "number", "description": text}


def _numbers(text: str) -> dict[str, Any]:
    return {"type": "array", "items": {"type": "number"}, "description": text}


def _int(text: str) -> dict[str, Any]:
    return {"type": "integer", "description": text}


def _str(text: str) -> dict[str, Any]:
    return {"type": "string", "description": text}


_GRID_TEXT = "gait phase, %GC: 0, 1, ..., 100"

PROFILE_SCHEMA: dict[str, Any] = {
    "title": "prefex.LiveProfile",
    "description": "The profile in force and its lobe curve (live only, not recorded).",
    "type": "object",
    "properties": {
        "profile_id": _int("profile id (-1: assistance off)"),
        "label": _str("#id, familiarization or the validation perturbation"),
        "phase": _str("the session phase it is on for"),
        "comparison": _int("1-based comparison (0 for familiarization)"),
        "assisting": {"type": "boolean", "description": "assistance is on in this phase"},
        "features": {
            "type": "object",
            "description": "the six features (Nm and %GC); absent while assistance is off",
            "properties": {name: _num(name) for name in FEATURE_NAMES},
        },
        "phase_pct": _numbers(_GRID_TEXT),
        "torque_nm": _numbers("the profile's torque at each phase, Nm, flexion positive"),
    },
    "required": ["profile_id", "label", "phase", "comparison", "assisting", "phase_pct"],
}

STRIDE_SCHEMA: dict[str, Any] = {
    "title": "prefex.LiveStride",
    "description": "One leg's last complete stride on the gait phase (live only).",
    "type": "object",
    "properties": {
        "leg": _str("right or left"),
        "stride_s": _num("the stride's duration, heel strike to heel strike, s"),
        "ended_s": _num("device time of the heel strike that ended it, s"),
        "profile_id": _int("profile on at the end of the stride (-1 none)"),
        "assistance": _num("the lowest assistance gain during the stride, 0 to 1"),
        "phase_pct": _numbers(_GRID_TEXT),
        "profile_nm": _numbers("the lobe curve of that profile at each phase, Nm"),
        "command_nm": _numbers("commanded torque at each phase, Nm (resampled)"),
        "measured_nm": _numbers("measured torque at each phase, Nm (resampled)"),
        "hip_angle_deg": _numbers("hip angle at each phase, degrees (resampled)"),
    },
    "required": list(("leg", "stride_s", "profile_id", "phase_pct", "command_nm")),
}

STATUS_SCHEMA: dict[str, Any] = {
    "title": "prefex.LiveStatus",
    "description": "The phase now and its countdown (live only).",
    "type": "object",
    "properties": {
        "title": _str("e.g. 'Comparison 3 of 12'"),
        "phase": _str("familiarization, trial_a, gap, trial_b, answer or rest"),
        "comparison": _int("1-based comparison (0 for familiarization)"),
        "total": _int("comparisons planned"),
        "attempt": _int("0, +1 per repeat"),
        "profile": _str("the profile on ('#17', 'off', ...)"),
        "elapsed_s": _num("seconds since the phase started"),
        "remaining_s": _num("seconds left in the phase (0 while waiting for the answer)"),
        "session_remaining_s": _num("estimated seconds left in the session, when known"),
        "paused": {"type": "boolean", "description": "the session clock is stopped"},
        "prompt": _str("what is expected of the people now, when anything"),
    },
    "required": ["title", "phase", "comparison", "total", "remaining_s", "paused"],
}

DERIVED_CHANNELS: tuple[ChannelSpec, ...] = (
    ChannelSpec(PROFILE_TOPIC, "prefex.LiveProfile", PROFILE_SCHEMA),
    *(ChannelSpec(topic, "prefex.LiveStride", STRIDE_SCHEMA) for topic in STRIDE_TOPICS.values()),
    ChannelSpec(STATUS_TOPIC, "prefex.LiveStatus", STATUS_SCHEMA),
)

Publish = Callable[[str, dict[str, Any], int], None]


class _Leg:
    """The samples of one leg since its last heel strike."""

    def __init__(self) -> None:
        # rows: time, phase, command, measured, hip angle, assistance
        self.parts: list[NDArray[np.float64]] = []
        self.count = 0
        self.strike_s: float | None = None

    def add(self, rows: NDArray[np.float64]) -> None:
        if rows.shape[0]:
            self.parts.append(rows)
            self.count += rows.shape[0]

    def take(self) -> NDArray[np.float64]:
        rows = np.concatenate(self.parts) if self.parts else np.zeros((0, 6))
        self.parts, self.count = [], 0
        return rows


class LiveChannels:
    """Computes and publishes the derived channels; a session Publisher (event, telemetry)
    that also hears the phase, the countdown ticks and pauses (session/live_view.py)."""

    def __init__(
        self,
        publish: Publish,
        protocol: ProtocolSpec,
        metadata: SessionMetadata,
        origin_ns: int,
    ) -> None:
        self._publish = publish
        self._protocol = protocol
        self._metadata = metadata
        self._origin_ns = int(origin_ns)
        self._curves: dict[int, NDArray[np.float64]] = {}
        self._legs = {"right": _Leg(), "left": _Leg()}
        self._profile: dict[str, Any] | None = None
        self._profile_sent_s = -np.inf
        self._status: dict[str, Any] | None = None
        self._ends_s = 0.0
        self._starts_s = 0.0
        self._after_s: float | None = None  # the session's time after this phase
        self._status_sent_s = -np.inf
        self._paused_at: float | None = None
        self.failure: str | None = None  # the sink keeps the failure (foxglove.py)
        self.strides_sent = 0

    # -- the Publisher seam (session/phases.py) -------------------------------------------

    def event(self, data: EventData, time_ns: int, device_time_s: float | None) -> None:
        if isinstance(data, PhaseStart):
            self._profile = self._profile_message(data)
            self._send_profile(time_ns)

    def telemetry(self, block: TelemetryBlock, clock_offset_ns: int) -> None:
        if not len(block):
            return
        for side, name in enumerate(self._legs):
            self._leg_telemetry(name, side, block, int(clock_offset_ns))

    # -- what the display hears too (session/live_view.py) ------------------------------------

    def phase(
        self,
        *,
        title: str,
        phase: str,
        comparison: int,
        total: int,
        attempt: int,
        profile: str,
        starts_s: float,
        ends_s: float,
        after_s: float | None,
        prompt: str | None,
    ) -> None:
        self._status = {
            "title": title,
            "phase": phase,
            "comparison": comparison,
            "total": total,
            "attempt": attempt,
            "profile": profile,
        }
        if prompt is not None:
            self._status["prompt"] = prompt
        self._starts_s, self._ends_s, self._after_s = starts_s, ends_s, after_s
        self._paused_at = None
        self._send_status(starts_s)

    def prompt(self, text: str, now_s: float) -> None:
        if self._status is not None:
            self._status["prompt"] = text
            self._send_status(now_s)

    def paused(self, paused: bool, now_s: float) -> None:
        self._paused_at = now_s if paused else None
        self._send_status(now_s)

    def tick(self, now_s: float) -> None:
        if now_s - self._status_sent_s >= STATUS_PERIOD_S:
            self._send_status(now_s)
        if self._profile is not None and now_s - self._profile_sent_s >= PROFILE_REPEAT_S:
            self._send_profile(self._origin_ns + round(now_s * 1e9))

    # -- internals ------------------------------------------------------------------------

    def curve(self, profile_id: int) -> NDArray[np.float64]:
        """The lobe curve of a profile on PHASE_GRID (zeros for an unknown id or none)."""
        if profile_id not in self._curves:
            record = self._metadata.profile(profile_id) if profile_id >= 0 else None
            if record is None:
                curve = np.zeros_like(PHASE_GRID)
            else:
                profile = TorqueProfile(record.features, profile_id)
                limit = self._protocol.safety.limit
                curve = profile.torque_nm(PHASE_GRID, self._protocol.shape, limit)
            self._curves[profile_id] = np.round(curve, 3).astype(np.float64)
        return self._curves[profile_id]

    def _profile_message(self, start: PhaseStart) -> dict[str, Any]:
        profile_id = -1 if start.profile_id is None else int(start.profile_id)
        record = self._metadata.profile(profile_id) if profile_id >= 0 else None
        message: dict[str, Any] = {
            "profile_id": profile_id,
            "label": (record.label or f"#{profile_id}") if record is not None else "off",
            "phase": str(start.phase),
            "comparison": int(start.comparison),
            "assisting": start.profile_id is not None,
            "phase_pct": PHASE_GRID,
            "torque_nm": self.curve(profile_id),
        }
        if record is not None:
            message["features"] = record.feature_map()
        return message

    def _send_profile(self, time_ns: int) -> None:
        if self._profile is not None:
            self._publish(PROFILE_TOPIC, self._profile, int(time_ns))
            self._profile_sent_s = (int(time_ns) - self._origin_ns) / 1e9

    def _send_status(self, now_s: float) -> None:
        if self._status is None:
            return
        at = self._paused_at if self._paused_at is not None else now_s
        message = dict(self._status)
        message["elapsed_s"] = round(max(0.0, at - self._starts_s), 2)
        remaining = max(0.0, self._ends_s - at)
        message["remaining_s"] = round(remaining, 2)
        if self._after_s is not None:  # as the screen counts it (session/frontend.py)
            message["session_remaining_s"] = round(remaining + self._after_s, 1)
        message["paused"] = self._paused_at is not None
        self._publish(STATUS_TOPIC, message, self._origin_ns + round(now_s * 1e9))
        self._status_sent_s = now_s

    def _leg_telemetry(self, name: str, side: int, block: TelemetryBlock, offset_ns: int) -> None:
        leg = self._legs[name]
        rows = np.column_stack(
            [
                block.time_s,
                block.phase_pct[:, side],
                block.torque_command_nm[:, side],
                block.torque_measured_nm[:, side],
                block.hip_angle_deg[:, side],
                block.assistance,
            ]
        )
        start = 0
        for strike in np.flatnonzero(block.heel_strike[:, side]):
            leg.add(rows[start:strike])
            stride = leg.take()
            strike_s = float(block.time_s[strike])
            if leg.strike_s is not None:
                gap_s = strike_s - leg.strike_s
                self._send_stride(name, stride, gap_s, block, int(strike), offset_ns)
            leg.strike_s = strike_s
            start = int(strike)
        leg.add(rows[start:])
        limit = int(MAX_STRIDE_S * self._protocol.control_rate_hz)
        if leg.count > limit:  # no heel strike for long (standing): forget the stride
            leg.take()
            leg.strike_s = None

    def _send_stride(
        self,
        name: str,
        rows: NDArray[np.float64],
        stride_s: float,
        block: TelemetryBlock,
        at: int,
        offset_ns: int,
    ) -> None:
        phase = rows[:, 1]
        keep = np.isfinite(phase) & np.all(np.isfinite(rows[:, 2:5]), axis=1)
        if int(keep.sum()) < _MIN_STRIDE_SAMPLES or stride_s > MAX_STRIDE_S:
            return
        rows = rows[keep]
        phase = np.maximum.accumulate(rows[:, 1])  # the estimate only grows within a stride

        def on_grid(column: int) -> NDArray[np.float64]:
            return np.round(np.interp(PHASE_GRID, phase, rows[:, column]), 3)

        profile_id = int(block.profile_id[at - 1]) if at > 0 else int(block.profile_id[0])
        ended_s = round(float(block.time_s[at]), 4)
        message = {
            "leg": name,
            "stride_s": round(stride_s, 4),
            "ended_s": ended_s,
            "profile_id": profile_id,
            "assistance": round(float(np.min(rows[:, 5])), 3),
            "phase_pct": PHASE_GRID,
            "profile_nm": self.curve(profile_id),
            "command_nm": on_grid(2),
            "measured_nm": on_grid(3),
            "hip_angle_deg": on_grid(4),
        }
        self._publish(STRIDE_TOPICS[name], message, round(ended_s * 1e9) + offset_ns)
        self.strides_sent += 1
