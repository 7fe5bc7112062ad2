"""The reference device's behaviour behind the wire: commands, watchdog, faults, telemetry.

A SimulatedExo (walker, sensors, phase estimator and the one Controller) in real time, or the
device kit over a hardware backend (``hardware``: exo/hardware/kit.py, the same Controller and
estimator around the backend's physical I/O), with the
device-side rules of docs/wire-protocol.md, section 7: the device powers on SAFE; it validates
every profile itself (TorqueProfile's checks, then Controller.validate_profile: finite, within
its own limits; a refused profile leaves the motor unchanged); ASSIST on is refused while SAFE;
REARM is refused without a heartbeat in the last ``heartbeat_timeout_s``; a heartbeat timeout,
a closed link or a protocol violation calls ``fault`` (Controller.fault_stop: torque exactly 0
within 80 ms), which leaves the device SAFE until REARM. The server (server.py) owns sockets
and threads; this class owns the exoskeleton and is safe to call from several threads.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...clock import Clock
from ...errors import PrefexError
from ...profiles import TorqueProfile
from ...records.telemetry import TelemetryBlock
from ..device import DeviceSpec
from ..hardware.kit import HardwareExo
from ..link.capabilities import device_hello
from ..link.messages import (
    HEEL_STRIKE_LEFT,
    HEEL_STRIKE_RIGHT,
    SAMPLE_DTYPE,
    Ack,
    Assist,
    DeviceHello,
    DeviceState,
    Empty,
    Error,
    Heartbeat,
    HeartbeatEcho,
    Message,
    SetProfile,
    State,
    StateReason,
)
from ..link.wire import ErrorCode, Frame, MessageType, ProtocolViolation
from ..sim.controller import ControllerState
from ..sim.simulated import SimulatedExo
from ..sim.walker import WalkerParams


@dataclass(frozen=True)
class FaultRecord:
    """The device entered its safe state at ``device_time_s`` (s, device clock)."""

    device_time_s: float
    reason: StateReason
    detail: str


class ReferenceDevice:
    """The device side of the protocol over a SimulatedExo (see module doc)."""

    def __init__(
        self,
        device: DeviceSpec,
        clock: Clock,
        walker_seed: int = 0,
        name: str = "prefex reference eWalk",
        heartbeat_timeout_s: float = 0.3,
        history_s: float = 20.0,
        hardware: HardwareExo | None = None,
    ) -> None:
        self.device_spec = device
        self.clock = clock
        self.name = name
        self.heartbeat_timeout_s = heartbeat_timeout_s
        self.exo: SimulatedExo | HardwareExo
        if hardware is not None:  # prefex exo serve --hardware: the kit over a backend
            self.exo = hardware
        else:
            walker = WalkerParams.random(
                np.random.default_rng([walker_seed, 7]), stride_time_s=device.stride_time_s
            )
            self.exo = SimulatedExo(device, clock, walker=walker, seed=walker_seed)
        self.lock = self.exo.lock
        self.faults: list[FaultRecord] = []
        self.last_heartbeat_s = -math.inf
        self.largest_heartbeat_gap_s = 0.0  # since the current host authenticated
        self._reason = StateReason.POWER_ON
        self._history: deque[TelemetryBlock] = deque()
        self._history_s = history_s
        self._rate_hz = float(device.control_rate_hz)
        self.exo.safe_stop()

    @property
    def state(self) -> DeviceState:
        with self.lock:
            safe = self.exo.controller.state is ControllerState.SAFE
            return DeviceState.SAFE if safe else DeviceState.ARMED

    def hello(self, nonce: bytes) -> DeviceHello:
        return device_hello(self.device_spec, self.name, nonce, self.clock.now_s())

    def state_report(self, reason: StateReason | None = None) -> State:
        with self.lock:
            controller = self.exo.controller
            profile = controller.profile
            return State(
                self.state,
                self._reason if reason is None else reason,
                controller.assistance_on,
                profile.id if profile is not None else -1,
                self.clock.now_s(),
            )

    def session_started(self) -> State:
        """A host authenticated: give it one heartbeat timeout to send its first heartbeat."""
        with self.lock:
            self.last_heartbeat_s = self.clock.now_s()
            self.largest_heartbeat_gap_s = 0.0
            return self.state_report()

    def heartbeat(self, message: Heartbeat, received_s: float) -> HeartbeatEcho:
        with self.lock:
            gap_s = received_s - self.last_heartbeat_s
            self.largest_heartbeat_gap_s = max(self.largest_heartbeat_gap_s, gap_s)
            self.last_heartbeat_s = received_s
        return HeartbeatEcho(message.host_time_s, received_s, self.clock.now_s())

    def heartbeat_stale(self) -> bool:
        return self.clock.now_s() - self.last_heartbeat_s > self.heartbeat_timeout_s

    def apply(self, frame: Frame, message: Message) -> list[Message]:
        """The replies to one host command: STATE then ACK (so the host knows the new state
        when the ACK arrives), or ERROR alone."""
        kind = frame.message_type
        with self.lock:
            if kind is MessageType.SET_PROFILE and isinstance(message, SetProfile):
                return self._set_profile(frame, message)
            if kind is MessageType.ASSIST and isinstance(message, Assist):
                return self._assist(frame, message)
            if kind is MessageType.REARM and isinstance(message, Empty):
                if self.heartbeat_stale():
                    return [
                        _error(
                            frame,
                            ErrorCode.SAFE_STATE,
                            "no heartbeat in the last "
                            f"{self.heartbeat_timeout_s * 1000:.0f} ms: not re-armed",
                        )
                    ]
                self.exo.rearm()
                self._reason = StateReason.REARMED
                return [self.state_report(), Ack(frame.sequence, int(kind))]
            if kind is MessageType.SAFE_STOP and isinstance(message, Empty):
                self.fault(StateReason.HOST_SAFE_STOP, "safe stop asked by the host")
                return [self.state_report(), Ack(frame.sequence, int(kind))]
        raise ProtocolViolation(ErrorCode.UNEXPECTED_MESSAGE, f"{kind.name} is not a host command")

    def _set_profile(self, frame: Frame, message: SetProfile) -> list[Message]:
        try:
            profile = TorqueProfile(message.features, message.profile_id)
            self.exo.set_profile(profile)
        except PrefexError as exc:
            return [_error(frame, ErrorCode.INVALID_PROFILE, str(exc))]
        return [
            self.state_report(StateReason.COMMAND),
            Ack(frame.sequence, int(frame.message_type)),
        ]

    def _assist(self, frame: Frame, message: Assist) -> list[Message]:
        if message.on and self.state is DeviceState.SAFE:
            return [
                _error(
                    frame,
                    ErrorCode.SAFE_STATE,
                    "the device is in its safe state "
                    f"({self._reason.name.lower()}): send REARM first",
                )
            ]
        self.exo.set_assistance(message.on)
        return [
            self.state_report(StateReason.COMMAND),
            Ack(frame.sequence, int(frame.message_type)),
        ]

    def fault(self, reason: StateReason, detail: str, at_s: float | None = None) -> bool:
        """Ramp to zero and enter SAFE; True (and a FaultRecord) if the device was armed.

        ``at_s`` (device time, not after now) dates the fault where the device's 500 Hz loop
        would have seen it (the heartbeat watchdog's expiry), however late the thread calling
        this runs: ticks already simulated past it take it from the next one.
        """
        with self.lock:
            if self.state is DeviceState.SAFE:
                return False
            if at_s is None:
                self.exo.safe_stop()
                at_s = self.clock.now_s()
            else:
                at_s = min(at_s, self.clock.now_s())
                self.exo.controller.fault_stop(at_s)
            self._reason = reason
            self.faults.append(FaultRecord(at_s, reason, detail))
            return True

    def heartbeat_expired_at(self) -> float:
        """The device time the heartbeat watchdog expires (or expired)."""
        with self.lock:
            return self.last_heartbeat_s + self.heartbeat_timeout_s

    def hardware_fault(self) -> FaultRecord | None:
        """A fault the device kit raised on its own since the last call (a failed backend, a
        stalled loop: the motor is already ramping to zero), recorded as DEVICE_FAULT."""
        if not isinstance(self.exo, HardwareExo):
            return None
        detail = self.exo.take_fault()
        if detail is None:
            return None
        with self.lock:
            self._reason = StateReason.DEVICE_FAULT
            record = FaultRecord(self.clock.now_s(), StateReason.DEVICE_FAULT, detail)
            self.faults.append(record)
            return record

    def telemetry(self) -> NDArray[np.void]:
        """Every tick since the previous call, as wire samples (kept in the history too)."""
        with self.lock:
            block = self.exo.read_telemetry()
            if len(block):
                self._history.append(block)
                while self._history and (
                    block.time_s[-1] - self._history[0].time_s[-1] > self._history_s
                ):
                    self._history.popleft()
        return wire_samples(block, self._rate_hz)

    def recent_telemetry(self) -> TelemetryBlock:
        """The last ``history_s`` of telemetry, for tests and diagnostics."""
        with self.lock:
            return TelemetryBlock.concat(list(self._history))


def wire_samples(block: TelemetryBlock, rate_hz: float) -> NDArray[np.void]:
    """A TelemetryBlock as SAMPLE_DTYPE records; sample_index = tick number = t * rate."""
    samples = np.zeros(len(block), dtype=SAMPLE_DTYPE)
    samples["sample_index"] = np.rint(block.time_s * rate_hz).astype(np.int64) % 2**32
    samples["flags"] = (
        block.heel_strike[:, 0] * HEEL_STRIKE_RIGHT | block.heel_strike[:, 1] * HEEL_STRIKE_LEFT
    )
    samples["device_time_s"] = block.time_s
    for name in (
        "hip_angle_deg",
        "hip_velocity_deg_s",
        "torque_command_nm",
        "torque_measured_nm",
        "phase_pct",
        "assistance",
        "profile_id",
    ):
        samples[name] = getattr(block, name)
    return samples


def _error(frame: Frame, code: ErrorCode, text: str) -> Error:
    return Error(frame.sequence, int(frame.message_type), code, text)
