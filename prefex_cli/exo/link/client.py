"""NetworkExo: the host side of the wire protocol, an ``Exoskeleton`` like the simulator.

One background thread owns the connection: it sends a HEARTBEAT every ``heartbeat_interval_s``,
receives every frame (telemetry kept in order for ``read_telemetry``, none dropped; gaps in the
device's sample index are counted and reported as events), estimates the clock offset, notices
a silent link (``link_timeout_s``, LOST well within 500 ms) and reconnects on its own. After a
reconnection the device is in its SAFE state: ``link_state()`` says SAFE until ``rearm()``.

Taken over: when the device reports that another host holds it (an ERROR BUSY during the
session, "taken over by another host: ...", or in answer to a reconnection's HELLO), the link
state is TAKEN_OVER, ``taken_over_by`` is the other host as the device names it, and the client
stops reconnecting: it never fights the new host. ``reconnect()`` (the experimenter's call)
starts trying again.

Times: ``read_telemetry().time_s`` is the device's clock, as sent; ``clock_offset_s`` is
device time - host time (host time = device time - clock_offset_s), estimated from heartbeat
round trips (clock_sync.py). Commands (``set_profile``, ``set_assistance``, ``rearm``,
``safe_stop``) wait up to ``command_timeout_s`` for the device's ACK; a refusal raises
DeviceError; while the link is down they are remembered (the last profile is sent again on
reconnection) and return without error, since the device is already ramping to zero.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ...clock import Clock
from ...errors import AuthenticationError, DeviceError, LinkLost, PrefexError, UsageError
from ...profiles import TorqueProfile
from ...records.telemetry import TelemetryBlock
from ..device import DeviceInfo, DeviceSpec, LinkState
from .channel import Channel, DeviceBusy, HostHandshake, busy_holder
from .clock_sync import ClockOffsetFilter, round_trip
from .endpoint import (
    LinkEvent,
    LinkTiming,
    connect,
    default_host_name,
    parse_address,
)
from .messages import (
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
    Telemetry,
)
from .telemetry_inbox import TelemetryInbox
from .wire import WIRE_VERSION, ErrorCode, MessageType, ProtocolViolation

TelemetryListener = Callable[[NDArray[np.void], float], None]
__all__ = ["LinkEvent", "LinkTiming", "NetworkExo", "default_host_name", "parse_address"]


class _Reply:
    def __init__(self) -> None:
        self.done = threading.Event()
        self.error: Error | None = None
        self.lost = False


class NetworkExo:
    """A hip exoskeleton over the prefex wire protocol (see module doc)."""

    def __init__(
        self,
        address: str,
        key: bytes,
        spec: DeviceSpec,
        clock: Clock,
        connect_timeout_s: float = 3.0,
        timing: LinkTiming | None = None,
        host_name: str | None = None,
        telemetry_listener: TelemetryListener | None = None,
    ) -> None:
        if clock.is_virtual:
            raise UsageError(
                "a networked exoskeleton runs in real time: it needs the real clock (drop --fast)"
            )
        self.address = address
        parse_address(address)  # a UsageError now, not on the first connection
        self._key, self._spec, self._clock = key, spec, clock
        base = timing or LinkTiming()
        self.timing = LinkTiming(
            connect_timeout_s,
            base.heartbeat_interval_s,
            base.link_timeout_s,
            base.command_timeout_s,
            base.reconnect_interval_s,
        )
        self._host_name = host_name if host_name is not None else default_host_name()
        self._listener = telemetry_listener
        self._lock = threading.Lock()
        self._channel: Channel | None = None
        self._pending: dict[int, _Reply] = {}
        self._inbox = TelemetryInbox()
        self._events: list[LinkEvent] = []
        self._offset = ClockOffsetFilter()
        self._device_state = DeviceState.SAFE
        self._last_receive_s = 0.0
        self._profile: TorqueProfile | None = None
        self._taken_over_by: str | None = None
        self._stop = threading.Event()
        self._heartbeats_paused = threading.Event()
        handshake = self._connect(self.timing.connect_timeout_s)
        self._device: DeviceHello = handshake.device
        self._adopt(handshake, "connected")
        self._thread = threading.Thread(target=self._run, name="prefex-exo-link", daemon=True)
        self._thread.start()
        try:
            self.rearm()  # opening a session is the explicit arm; reconnections are not
        except PrefexError:
            self.close()
            raise

    # --- the Exoskeleton interface ----------------------------------------------------------

    @property
    def info(self) -> DeviceInfo:
        device = self._device
        return DeviceInfo(
            name=device.device_name,
            protocol_version=WIRE_VERSION,
            torque_limit_nm=device.torque_limit_nm,
            control_rate_hz=device.control_rate_hz,
            telemetry_rates_hz=device.telemetry_rates_hz,
        )

    def set_profile(self, profile: TorqueProfile) -> None:
        self._profile = profile
        self._command(
            SetProfile(profile.id, tuple(float(v) for v in profile.features)),
            f"profile {profile.id}",
        )

    def set_assistance(self, on: bool) -> None:
        self._command(Assist(on), f"assistance {'on' if on else 'off'}")

    def read_telemetry(self) -> TelemetryBlock:
        with self._lock:
            return self._inbox.take()

    def link_state(self) -> LinkState:
        with self._lock:
            if self._taken_over_by is not None:
                return LinkState.TAKEN_OVER
            if self._channel is None or (
                self._clock.now_s() - self._last_receive_s > self.timing.link_timeout_s
            ):
                return LinkState.LOST
            return LinkState.SAFE if self._device_state is DeviceState.SAFE else LinkState.OK

    def rearm(self) -> None:
        state = self.link_state()
        if state is LinkState.TAKEN_OVER:
            raise LinkLost(
                f"cannot re-arm the exoskeleton at {self.address}: another host "
                f"({self.taken_over_by}) holds it"
            )
        if state is LinkState.LOST:
            raise LinkLost(f"cannot re-arm the exoskeleton at {self.address}: the link is lost")
        self._command(Empty(), "re-arm", MessageType.REARM)  # its STATE comes before the ACK

    def safe_stop(self) -> None:
        self._command(Empty(), "safe stop", MessageType.SAFE_STOP)

    def close(self) -> None:
        if self._stop.is_set():
            return
        with contextlib.suppress(PrefexError):
            self.safe_stop()
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
        with self._lock:
            channel, self._channel = self._channel, None
        if channel is not None:
            channel.close()

    # --- beyond the interface ---------------------------------------------------------------

    @property
    def lost_samples(self) -> int:
        """Samples the device sent that never arrived (index gaps, e.g. across a reconnect)."""
        with self._lock:
            return self._inbox.lost_samples

    @property
    def clock_offset_s(self) -> float:
        """Device time - host time, s (minimum-delay heartbeat estimate)."""
        with self._lock:
            return self._offset.best.offset_s

    @property
    def local_address(self) -> str | None:
        """This host's end of the connection, ``IP:PORT`` (how the device sees it), or None."""
        with self._lock:
            channel = self._channel
        if channel is None:
            return None
        try:
            host, port = channel.sock.getsockname()[:2]
        except OSError:
            return None
        return f"{host}:{port}"

    @property
    def taken_over_by(self) -> str | None:
        """The host that took the device over, as the device names it; None if none did."""
        with self._lock:
            return self._taken_over_by

    def reconnect(self) -> None:
        """After a takeover: try to connect again (the other host must have let go)."""
        with self._lock:
            self._taken_over_by = None

    def drain_events(self) -> list[LinkEvent]:
        """Every link event since the previous call, oldest first."""
        with self._lock:
            events, self._events = self._events, []
        return events

    def pause_heartbeats(self, paused: bool) -> None:
        """Stop (or resume) sending heartbeats: simulates a frozen host in safety tests."""
        if paused:
            self._heartbeats_paused.set()
        else:
            self._heartbeats_paused.clear()

    # --- commands ---------------------------------------------------------------------------

    def _command(self, message: Message, what: str, empty_type: MessageType | None = None) -> bool:
        """Send and wait for the ACK; True if applied, False if the link is down."""
        with self._lock:
            channel = self._channel
        if channel is None:
            return False
        reply = _Reply()

        def build() -> bytes:
            sequence, frame = channel.encode(message, empty_type)
            with self._lock:
                self._pending[sequence] = reply
            return frame

        try:
            channel.send_encoded(build)
        except OSError:
            return False
        if not reply.done.wait(self.timing.command_timeout_s):
            if self.link_state() is LinkState.LOST:
                return False
            raise DeviceError(
                f"the exoskeleton at {self.address} did not acknowledge {what} "
                f"within {self.timing.command_timeout_s:g} s"
            )
        if reply.error is not None:
            raise _refused(self.address, what, reply.error)
        return not reply.lost

    # --- the link thread ---------------------------------------------------------------------

    def _connect(self, timeout_s: float) -> HostHandshake:
        return connect(self.address, self._key, self._spec, self._host_name, self._clock, timeout_s)

    def _adopt(self, handshake: HostHandshake, kind: str) -> None:
        device = handshake.device
        with self._lock:
            for kind_, message in self._inbox.reconnected(device.device_time_s):
                self._event(kind_, message)
            self._offset.reset()
            self._offset.add(
                round_trip(
                    handshake.hello_sent_s,
                    device.device_time_s,
                    device.device_time_s,
                    handshake.hello_received_s,
                )
            )
            self._channel = handshake.channel
            self._device_state = DeviceState.SAFE
            self._last_receive_s = self._clock.now_s()
            self._event(
                kind,
                f"{kind} to {device.device_name!r} at {self.address}, clock "
                f"offset {self._offset.best.offset_s:+.6f} s",
            )

    def _run(self) -> None:
        next_heartbeat_s = 0.0
        while not self._stop.is_set():
            with self._lock:
                channel = self._channel
            if channel is None:
                if self.taken_over_by is not None:  # never fight the new host: wait to be told
                    self._stop.wait(0.05)
                    continue
                self._reconnect()
                next_heartbeat_s = 0.0
                continue
            now = self._clock.now_s()
            try:
                if now >= next_heartbeat_s:
                    next_heartbeat_s = now + self.timing.heartbeat_interval_s
                    if not self._heartbeats_paused.is_set():
                        channel.send(Heartbeat(now))
                received = channel.receive(min(0.05, max(0.0, next_heartbeat_s - now)))
                if received is not None:
                    self._handle(*received)
                elif self.link_state() is LinkState.LOST:
                    raise LinkLost(
                        f"no frame from {self.address} for "
                        f"{self.timing.link_timeout_s * 1000:.0f} ms"
                    )
            except (LinkLost, ProtocolViolation, AuthenticationError, OSError) as exc:
                self._drop(channel, str(exc))

    def _handle(self, frame: object, message: Message) -> None:
        now = self._clock.now_s()
        with self._lock:
            self._last_receive_s = now
        match message:
            case Telemetry():
                self._take_samples(message.samples, now)
            case HeartbeatEcho():
                sample = round_trip(
                    message.host_time_s, message.device_receive_s, message.device_send_s, now
                )
                with self._lock:
                    self._offset.add(sample)
            case State():
                with self._lock:
                    changed = message.state is not self._device_state
                    self._device_state = message.state
                    if changed:
                        self._event(
                            "device_state",
                            f"device {message.state.name} ({message.reason.name.lower()})",
                        )
            case Ack():
                self._resolve(message.sequence, None)
            case Error():
                if self._resolve(message.sequence, message):
                    return
                with self._lock:
                    self._event("device_error", f"{message.code.name}: {message.text}")
                if message.code is ErrorCode.BUSY:
                    self._taken_over(busy_holder(message.text))
            case _:
                raise ProtocolViolation(
                    ErrorCode.UNEXPECTED_MESSAGE,
                    f"unexpected {type(message).__name__} from the device",
                )

    def _resolve(self, sequence: int, error: Error | None) -> bool:
        with self._lock:
            reply = self._pending.pop(sequence, None)
        if reply is None:
            return False
        reply.error = error
        reply.done.set()
        return True

    def _take_samples(self, samples: NDArray[np.void], receipt_s: float) -> None:
        with self._lock:
            for kind, message in self._inbox.add(samples):
                self._event(kind, message)
        if self._listener is not None and len(samples):
            self._listener(samples, receipt_s)

    def _drop(self, channel: Channel, reason: str) -> None:
        with self._lock:
            if self._channel is channel:
                self._channel = None
                self._event("lost", f"link to {self.address} lost: {reason}")
            pending, self._pending = self._pending, {}
        channel.close()
        for reply in pending.values():
            reply.lost = True
            reply.done.set()

    def _reconnect(self) -> None:
        started = time.monotonic()
        try:
            handshake = self._connect(min(1.0, self.timing.connect_timeout_s))
        except DeviceBusy as exc:
            self._taken_over(exc.holder)
            return
        except PrefexError as exc:
            with self._lock:
                if not self._events or self._events[-1].message != str(exc):
                    self._event("refused", str(exc))
            self._stop.wait(
                max(0.0, self.timing.reconnect_interval_s - (time.monotonic() - started))
            )
            return
        self._device = handshake.device
        self._adopt(handshake, "reconnected")
        profile = self._profile
        if profile is not None:  # fire and forget: this thread is the one that reads ACKs
            try:
                handshake.channel.send(SetProfile(profile.id, tuple(profile.features)))
            except OSError as exc:
                self._drop(handshake.channel, str(exc))

    def _taken_over(self, holder: str) -> None:
        with self._lock:
            if self._taken_over_by is None:
                self._event(
                    "taken_over",
                    f"another host took over the exoskeleton at {self.address}: {holder}",
                )
            self._taken_over_by = holder

    def _event(self, kind: str, message: str) -> None:
        """Record an event; the caller holds ``_lock``."""
        self._events.append(LinkEvent(self._clock.now_s(), kind, message))


def _refused(address: str, what: str, error: Error) -> DeviceError:
    if error.code is ErrorCode.SAFE_STATE:
        return DeviceError(
            f"the exoskeleton at {address} is in its safe state: rearm it "
            f"before {what} ({error.text})"
        )
    return DeviceError(f"the exoskeleton at {address} refused {what}: {error.text}")
