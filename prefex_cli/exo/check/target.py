"""What ``prefex exo check TARGET`` checks: TARGET resolved to a device address and its key.

``tcp://HOST:PORT`` is a device on the network (its key from ``--key-file``); ``sim`` is
prefex's own reference device (``prefex exo serve``), started in this process on loopback
with a fresh key, so ``prefex exo check sim`` shows what a passing device looks like. A new kind
of target is one more branch in ``open_target``, the one place a TARGET is interpreted.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ...errors import UsageError
from ...protocol import ProtocolSpec
from ..link.endpoint import parse_address


@dataclass(frozen=True)
class CheckTarget:
    """A device to check: ``address`` (``tcp://HOST:PORT``), its ``key``, and ``close``
    releasing whatever opening it started."""

    name: str
    address: str
    key: bytes
    close: Callable[[], None] = lambda: None


def open_target(target: str, key: bytes | None, protocol: ProtocolSpec) -> CheckTarget:
    """Resolve TARGET; UsageError naming what was expected otherwise."""
    if target == "sim":
        from ..link.auth import generate_key
        from ..server.server import DeviceServer

        fresh = generate_key()
        server = DeviceServer(protocol, fresh).start()
        return CheckTarget("sim", server.address, fresh, server.stop)
    if target.startswith("tcp://"):
        parse_address(target)
        if key is None:
            raise UsageError(
                "--key-file: checking a networked device needs its pre-shared key file"
            )
        return CheckTarget(target, target, key)
    raise UsageError(f"TARGET: expected tcp://HOST:PORT or sim, got {target!r}")
