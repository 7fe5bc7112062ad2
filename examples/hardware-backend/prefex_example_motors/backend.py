"""``--hardware example-motors[:PORT]``: the example SDK's two motors as prefex's hardware I/O.

prefex's device kit does everything else (controller, lobes, limits, ramps, watchdog, phase
and heel strikes from these encoders, telemetry); this supplies only the physical I/O.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from prefex_cli.exo.hardware.backend import HardwareContext, HipReading

from .sdk import TORQUE_CONSTANT_NM_PER_A, MotorBus

RIGHT, LEFT = 1, 2  # motor ids on the bus
DIRECTION = (1.0, -1.0)  # the left motor is mounted mirrored: flexion turns it backwards


class ExampleMotors:
    simulated = True  # the stand-in's walker runs on prefex's clock (a real SDK: False)

    def __init__(self, port: str, context: HardwareContext) -> None:
        self.name = f"Example motors on {port}"
        self._time_s = 0.0
        self.bus = MotorBus(
            port, lambda: self._time_s, context.walker_seed, context.device.stride_time_s
        )
        self.motors = [self.bus.motor(RIGHT), self.bus.motor(LEFT)]

    def start(self) -> None:
        for motor in self.motors:
            motor.enable()

    def read(self, time_s: float) -> HipReading:
        self._time_s = time_s  # a real bus reads now; the stand-in needs the tick's time
        legs = list(zip(DIRECTION, self.motors, strict=True))
        angle = [d * math.degrees(m.position_rad()) for d, m in legs]
        torque = [d * m.current_a() * TORQUE_CONSTANT_NM_PER_A for d, m in legs]
        return HipReading(np.array(angle), np.array(torque))

    def command(self, torque_nm: NDArray[np.float64]) -> None:
        for d, motor, torque in zip(DIRECTION, self.motors, torque_nm, strict=True):
            motor.set_current_a(d * float(torque) / TORQUE_CONSTANT_NM_PER_A)

    def safe_stop(self) -> None:
        for motor in self.motors:
            motor.disable()

    def close(self) -> None:
        self.safe_stop()


def open_backend(arg: str | None, context: HardwareContext) -> ExampleMotors:
    return ExampleMotors(arg or "/dev/example-can0", context)
