"""The hardware backend: the only part of a device the device kit does not supply.

A backend (entry-point group ``prefex.hardware``, see ``exo/plugins.py``) is opened with
``open_backend(arg: str | None, context: HardwareContext) -> HardwareBackend`` and then driven
by the kit's control loop (``kit.py``), one call of each per tick at the control rate (500 Hz:
a 2 ms budget for the whole tick, so ``read`` and ``command`` should each take well under
0.5 ms):

    start()            once, before the first tick: connect, home, zero torque
    read(time_s)       both hip angles now (and the measured torque where there is a sensor;
                       NaN without one: the kit's telemetry then reports the commanded torque
                       as measured, so the session's joint power and the analysis still work)
    command(torque)    one joint torque per motor, already limited and ramped by the kit
    safe_stop()        motors passive (zero current) now; must work in any state
    close()            release the bus, the port, the threads

Legs are ordered (right, left); angles are degrees, flexion positive, at the hip joint (the
backend applies its gear ratio, direction and encoder offset); torque is Nm at the joint,
flexion positive. ``time_s`` is the tick's nominal time on the device clock: real hardware
reads its sensors now and ignores it; a simulated backend (the walker) uses it.

The kit never passes a torque above the protocol's limit nor a step above its rate limit; the
backend still owns its own current limits. On any exception from ``read`` or ``command`` the
kit commands zero, calls ``safe_stop`` and enters its safe state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from ...clock import Clock
from ..device import DeviceSpec


class HipReading(NamedTuple):
    """One tick's sensors: (2,) hip angles (deg) and (2,) measured torque (Nm, NaN: none)."""

    hip_angle_deg: NDArray[np.float64]
    torque_measured_nm: NDArray[np.float64]


NO_TORQUE_SENSOR = np.full(2, np.nan)


@dataclass(frozen=True)
class HardwareContext:
    """What a backend is opened with: the device spec it runs (rate, limits, shape, stride
    prior), the device clock, and the seed of a simulated walker (simulated backends only)."""

    device: DeviceSpec
    clock: Clock
    walker_seed: int = 0


class HardwareBackend(Protocol):
    """Physical I/O of a hip exoskeleton at the control rate (module doc)."""

    @property
    def name(self) -> str:
        """The device's name, as the host is told (DEVICE_HELLO, the session file)."""

    @property
    def simulated(self) -> bool:
        """True if the backend runs on the given clock's time (it may then run on a virtual
        clock, faster than real time); False for real hardware (the wall clock only)."""

    def start(self) -> None: ...

    def read(self, time_s: float) -> HipReading: ...

    def command(self, torque_nm: NDArray[np.float64]) -> None: ...

    def safe_stop(self) -> None: ...

    def close(self) -> None: ...
