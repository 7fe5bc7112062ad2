"""How a host reaches a device: its ``tcp://`` address, the link's timing, the host's name,
the connection and handshake, and the events the link reports (docs/wire-protocol.md, 8)."""

from __future__ import annotations

import socket
from dataclasses import dataclass
from urllib.parse import urlsplit

from ...clock import Clock
from ...errors import DeviceError, UsageError
from ..device import DeviceSpec
from .capabilities import check_device
from .channel import HostHandshake, open_host_channel


@dataclass(frozen=True)
class LinkEvent:
    """Something the session log should record: kind in connected, lost, reconnected,
    device_state, device_error, telemetry_gap, device_restarted, refused, taken_over."""

    host_time_s: float
    kind: str
    message: str


@dataclass(frozen=True)
class LinkTiming:
    """Seconds: connect (and handshake) timeout, heartbeat period, silence before LOST, wait
    for a command's ACK, pause between reconnection attempts."""

    connect_timeout_s: float = 3.0
    heartbeat_interval_s: float = 0.1
    link_timeout_s: float = 0.3
    command_timeout_s: float = 1.0
    reconnect_interval_s: float = 0.2


def parse_address(address: str) -> tuple[str, int]:
    """``tcp://HOST:PORT`` -> (host, port); UsageError otherwise."""
    try:  # urlsplit itself refuses some (an unclosed IPv6 bracket: "tcp://[::1")
        parts = urlsplit(address)
        port = parts.port
        hostname = parts.hostname
    except ValueError:
        raise UsageError(f"--exo: expected tcp://HOST:PORT, got {address!r}") from None
    if parts.scheme != "tcp" or not hostname or port is None or parts.path:
        raise UsageError(f"--exo: expected tcp://HOST:PORT, got {address!r}")
    return hostname, port


def default_host_name() -> str:
    """``prefex@<this computer's name>``: how the device names this host to others."""
    return f"prefex@{socket.gethostname()}"


def connect(
    address: str,
    key: bytes,
    spec: DeviceSpec,
    host_name: str,
    clock: Clock,
    timeout_s: float,
) -> HostHandshake:
    """TCP connect, the host's handshake, and the device's capabilities checked against the
    protocol; DeviceError (AuthenticationError, DeviceBusy) naming the address otherwise."""
    host, port = parse_address(address)
    try:
        sock = socket.create_connection((host, port), timeout=timeout_s)
    except TimeoutError:
        raise DeviceError(
            f"cannot reach the exoskeleton at {address} (no answer within {timeout_s:g} s)"
        ) from None
    except OSError as exc:
        reason = (exc.strerror or str(exc)).lower()
        raise DeviceError(f"cannot reach the exoskeleton at {address} ({reason})") from None
    try:
        handshake = open_host_channel(sock, key, address, host_name, clock.now_s, timeout_s)
        check_device(handshake.device, spec, address)
    except BaseException:
        sock.close()
        raise
    return handshake
