"""prefex's own exoskeleton plug-ins (``prefex.exoskeletons`` in pyproject.toml): ``sim``,
``tcp`` and ``hardware``, opened exactly as a lab's plug-in is (``exo/plugins.py``)."""

from __future__ import annotations

import numpy as np

from ..errors import UsageError
from .device import Exoskeleton
from .plugins import ExoContext, open_hardware_backend


def open_simulator(arg: str | None, context: ExoContext) -> Exoskeleton:
    """``--exo sim``: the simulated walker in the simulated eWalk, on the session's clock (a
    thread drives it every tick on the wall clock)."""
    from .sim.simulated import RealTimeDriver, SimulatedExo
    from .sim.walker import WalkerParams

    if arg:
        raise UsageError(f"--exo sim takes no argument, got {arg!r}")
    walker = WalkerParams.random(
        np.random.default_rng([context.walker_seed, 7]),
        stride_time_s=context.device.stride_time_s,
    )
    if context.clock.is_virtual:
        return SimulatedExo(context.device, context.clock, walker=walker, seed=context.walker_seed)

    class DrivenSimulatedExo(SimulatedExo):
        """The simulator with its real-time driver, stopped on close."""

        def close(self) -> None:
            try:
                super().close()
            finally:
                driver.stop()

    exo = DrivenSimulatedExo(context.device, context.clock, walker=walker, seed=context.walker_seed)
    driver = RealTimeDriver(exo).start()
    return exo


def open_network(arg: str | None, context: ExoContext) -> Exoskeleton:
    """``--exo tcp://HOST:PORT``: a device speaking the wire protocol (docs/wire-protocol.md)."""
    from .link.auth import load_key
    from .link.client import NetworkExo

    if not arg:
        raise UsageError("--exo tcp: expected tcp://HOST:PORT")
    if context.clock.is_virtual:
        raise UsageError(
            "--fast runs on the virtual clock, which a networked device does not have; "
            "drop --fast to drive a device in real time"
        )
    if context.key_file is None:
        raise UsageError(
            "--key-file: a networked exoskeleton needs the pre-shared key file "
            "(make one with `prefex exo keygen --out F`)"
        )
    key = load_key(context.key_file)
    return NetworkExo(f"tcp://{arg}", key, context.device, context.clock)


def open_hardware(arg: str | None, context: ExoContext) -> Exoskeleton:
    """``--exo hardware:BACKEND[:CONFIG]``: the device kit in this process over a hardware
    backend (``prefex.hardware``): no link, so no heartbeat watchdog; the backend's motor
    driver must stop on its own if this process dies (else run ``prefex exo serve
    --hardware`` on the device's computer and connect with ``tcp://``)."""
    from .hardware.backend import HardwareContext
    from .hardware.kit import HardwareExo

    if not arg:
        raise UsageError("--exo hardware: expected hardware:BACKEND[:CONFIG]")
    device = context.device
    backend = open_hardware_backend(
        arg, HardwareContext(device, context.clock, context.walker_seed)
    )
    try:
        return HardwareExo(device, context.clock, backend).start()
    except BaseException:
        backend.close()
        raise
