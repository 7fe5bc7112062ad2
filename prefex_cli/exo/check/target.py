"""What ``prefex exo check TARGET`` checks: TARGET resolved to a device, the one place a TARGET
is interpreted.

``tcp://HOST:PORT`` is a device speaking the wire protocol (its key from ``--key-file``),
checked over the network. ``sim`` is prefex's simulated exoskeleton in this process, driven
through the ``Exoskeleton`` interface as a session drives it: the route of any in-process
device (a host plug-in is one more branch here, returning its ``Exoskeleton``), where the items
of the wire itself (key, heartbeats, reconnection) do not apply.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...clock import RealClock
from ...errors import UsageError
from ...protocol import ProtocolSpec
from ..device import Exoskeleton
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
    target: str, key: bytes | None, protocol: ProtocolSpec, walker_seed: int = 0
) -> CheckTarget:
    """Resolve TARGET; UsageError naming what was expected otherwise."""
    if target.startswith("tcp://"):
        parse_address(target)
        if key is None:
            raise UsageError(
                "--key-file: checking a networked device needs its pre-shared key file"
            )
        return CheckTarget(target, address=target, key=key)
    if target == "sim":
        return in_process("sim", _simulated(protocol, walker_seed))
    raise UsageError(f"TARGET: expected tcp://HOST:PORT or sim, got {target!r}")


def in_process(name: str, opened: tuple[Exoskeleton, Callable[[], None]]) -> CheckTarget:
    """An opened in-process device and what releases it (after its ``close``)."""
    exo, release = opened

    def close() -> None:
        try:
            exo.close()
        finally:
            release()

    return CheckTarget(name, exoskeleton=exo, close=close)


def _simulated(protocol: ProtocolSpec, walker_seed: int) -> tuple[Exoskeleton, Callable[[], None]]:
    """The simulator ticking in real time, as ``--exo sim`` opens it for a session."""
    from ..sim.simulated import RealTimeDriver, SimulatedExo
    from ..sim.walker import WalkerParams

    walker = WalkerParams.random(
        np.random.default_rng([walker_seed, 7]), stride_time_s=protocol.stride_time_s
    )
    exo = SimulatedExo(protocol, RealClock(), walker=walker, seed=walker_seed)
    driver = RealTimeDriver(exo).start()
    return exo, driver.stop
