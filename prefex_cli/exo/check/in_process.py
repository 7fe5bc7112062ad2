"""The check's end of an in-process device: any ``Exoskeleton`` (the simulator, a plug-in).

The same face as the wire probe (probe.py), so the run drives both alike: ``command`` calls
the interface (set_profile, set_assistance, rearm, safe_stop; a refusal, any exception, is an
ERROR reply), a thread reads the telemetry every 10 ms and keeps it with its read time. A
profile the check sends to be refused is handed over as it is, unvalidated: the device must
validate it itself (docs/wire-protocol.md, section 4.4). What an interface object has no part
in (a key, heartbeats, a link to drop) the run marks not applicable.
"""

from __future__ import annotations

import math
import threading

from ...errors import PrefexError
from ...profiles import Smoothing, TorqueProfile
from ..device import DeviceSpec, Exoskeleton
from ..link.capabilities import FAULT_RAMP_MS, HEARTBEAT_TIMEOUT_MS
from ..link.messages import (
    Assist,
    DeviceHello,
    Error,
    Message,
    SetProfile,
    SmoothingCode,
)
from ..link.wire import MAX_PAYLOAD_BYTES, NO_SEQUENCE, ErrorCode, MessageType
from ..server.reference_device import wire_samples
from .probe import Reply, SampleRecord, now_s

POLL_S = 0.01


def unchecked_profile(profile_id: int, features: tuple[float, ...]) -> TorqueProfile:
    """A TorqueProfile with these features even if prefex would refuse them (for the device
    to refuse)."""
    try:
        return TorqueProfile(tuple(features), profile_id)
    except PrefexError:
        profile = object.__new__(TorqueProfile)
        object.__setattr__(profile, "features", tuple(features))
        object.__setattr__(profile, "id", profile_id)
        object.__setattr__(profile, "label", "")
        return profile


class ExoskeletonProbe(SampleRecord):
    """Drive and record an ``Exoskeleton`` (see module doc)."""

    def __init__(self, exo: Exoskeleton, spec: DeviceSpec) -> None:
        super().__init__()
        self.exo = exo
        info = exo.info
        shape = spec.shape
        smoothing = SmoothingCode.C2 if shape.smoothing is Smoothing.C2 else SmoothingCode.C1
        # what the interface does not say (rate limit, ramp, shape) is the protocol's
        self.device = DeviceHello(
            nonce=bytes(32),
            device_name=info.name,
            device_time_s=math.nan,
            torque_limit_nm=info.torque_limit_nm,
            control_rate_hz=info.control_rate_hz,
            rate_limit_nm_per_s=spec.safety.rate_limit_nm_per_s,
            ramp_s=spec.safety.ramp_s,
            extension_fall_pct=shape.extension_fall_pct,
            flexion_fall_pct=shape.flexion_fall_pct,
            plateau_pct=shape.plateau_pct,
            smoothing=int(smoothing),
            telemetry_rates_hz=tuple(info.telemetry_rates_hz),
            heartbeat_timeout_ms=HEARTBEAT_TIMEOUT_MS,
            fault_ramp_ms=FAULT_RAMP_MS,
            max_payload_bytes=MAX_PAYLOAD_BYTES,
        )
        self.handshake_s = 0.0
        self._rate_hz = float(info.control_rate_hz)
        self._offset_s = -math.inf  # device - host: the largest (device time - read time)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="prefex-check-exo", daemon=True)
        self._thread.start()

    @property
    def offset_s(self) -> float:
        with self._lock:
            return self._offset_s if math.isfinite(self._offset_s) else 0.0

    def to_device_s(self, host_s: float) -> float:
        return host_s + self.offset_s

    def command(
        self, message: Message, empty_type: MessageType | None = None, timeout_s: float = 1.0
    ) -> Reply:
        sent = now_s()
        try:
            if isinstance(message, SetProfile):
                self.exo.set_profile(unchecked_profile(message.profile_id, message.features))
            elif isinstance(message, Assist):
                self.exo.set_assistance(message.on)
            elif empty_type is MessageType.REARM:
                self.exo.rearm()
            elif empty_type is MessageType.SAFE_STOP:
                self.exo.safe_stop()
            else:
                raise ValueError(f"not a command: {message!r}")
        except Exception as exc:  # any refusal, a plug-in's own exception too
            refused = isinstance(message, SetProfile)
            code = ErrorCode.INVALID_PROFILE if refused else ErrorCode.SAFE_STATE
            return Reply(sent, now_s(), Error(NO_SEQUENCE, 0, code, str(exc)))
        return Reply(sent, now_s())

    def close(self, abort: bool = False) -> None:
        self._stop.set()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
        with self._lock:
            self.lost = self.lost or "closed by the check"

    def _run(self) -> None:
        next_s = now_s()
        while not self._stop.is_set():
            try:
                block = self.exo.read_telemetry()
            except Exception as exc:  # the device failed: the run sees the link as lost
                with self._lock:
                    self.lost = f"read_telemetry failed: {exc}"
                return
            read_s = now_s()
            if len(block):
                samples = wire_samples(block, self._rate_hz)
                with self._lock:
                    self.record(read_s, samples)
                    self._offset_s = max(self._offset_s, float(block.time_s[-1]) - read_s)
            next_s = max(next_s + POLL_S, now_s())
            self._stop.wait(max(0.0, next_s - now_s()))
