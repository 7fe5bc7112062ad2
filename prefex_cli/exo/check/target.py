"""What ``prefex exo check TARGET`` checks: TARGET resolved to a device, the one place a TARGET
is interpreted.

``tcp://HOST:PORT`` is a device speaking the wire protocol (its key from ``--key-file``),
checked over the network. Any other TARGET is an exoskeleton plug-in (``sim``, ``hardware:
BACKEND[:CONFIG]``, a lab's ``NAME[:ARG]``: exo/plugins.py), opened as ``--exo`` opens it for a
session and driven through the ``Exoskeleton`` interface in this process, where the items of
the wire itself (key, heartbeats, reconnection) do not apply.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ...clock import RealClock
from ...errors import UsageError
from ..device import DeviceSpec, Exoskeleton
from ..link.endpoint import parse_address


@dataclass(frozen=True)
class CheckTarget:
    """A device to check: over the wire (``address``, ``key``) or in this process
    (``exoskeleton``); ``close`` releases whatever opening it started."""

    name: str
    address: str = ""
    key: bytes = b""
    exoskeleton: Exoskeleton | None = None
    close: Callable[[], None] = lambda: None

    @property
    def wire(self) -> bool:
        return self.exoskeleton is None


def open_target(
    target: str, key: bytes | None, spec: DeviceSpec, walker_seed: int = 0
) -> CheckTarget:
    """Resolve TARGET; UsageError naming what was expected otherwise."""
    if target.startswith("tcp://"):
        parse_address(target)
        if key is None:
            raise UsageError(
                "--key-file: checking a networked device needs its pre-shared key file"
            )
        return CheckTarget(target, address=target, key=key)
    from ..plugins import ExoContext, open_exoskeleton

    context = ExoContext(spec, RealClock(), None, walker_seed)
    try:
        exoskeleton = open_exoskeleton(target, context)
    except UsageError as exc:  # the registry names the spec as --exo gives it; here: TARGET
        raise UsageError(f"TARGET {str(exc).removeprefix('--exo ')}") from None
    return in_process(target, (exoskeleton, lambda: None))


def in_process(name: str, opened: tuple[Exoskeleton, Callable[[], None]]) -> CheckTarget:
    """An opened in-process device and what releases it (after its ``close``)."""
    exo, release = opened

    def close() -> None:
        try:
            exo.close()
        finally:
            release()

    return CheckTarget(name, exoskeleton=exo, close=close)
