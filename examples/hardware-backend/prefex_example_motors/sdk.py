"""A stand-in for a motor vendor's SDK: a bus of torque-controlled motors with encoders.

What a typical motor SDK offers: ``MotorBus(port)``, ``bus.motor(id)``, ``motor.enable()``,
``motor.position_rad()`` (the output shaft, after the gearbox), ``motor.current_a()``,
``motor.set_current_a(amps)`` and ``motor.disable()``. Here the "physics" is simulated:
prefex's walker moves the shafts. A real bus reads its sensors now; the stand-in reads them at
the time ``now()`` gives (the backend hands it the tick's time).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from prefex_cli.exo.sim.walker import Walker, WalkerParams

TORQUE_CONSTANT_NM_PER_A = 0.14  # at the output shaft, gearbox included
MAX_CURRENT_A = 100.0


class MotorBus:
    """The motors on ``port``; motor 1 is the right hip, motor 2 the left (the wiring)."""

    def __init__(self, port: str, now: Callable[[], float], seed: int = 0, stride_s: float = 1.1):
        self.port, self.now = port, now
        params = WalkerParams.random(np.random.default_rng([seed, 7]), stride_time_s=stride_s)
        self._walker = Walker(params, np.random.default_rng(seed))
        self.currents: dict[int, float] = {}

    def motor(self, motor_id: int) -> Motor:
        return Motor(self, motor_id)

    def hip_rad(self, motor_id: int) -> float:
        mirrored = 1.0 if motor_id == 1 else -1.0  # the left motor is mounted mirrored
        hip = self._walker.hip_flexion_deg(np.array([self.now()]))[0, motor_id - 1]
        return mirrored * math.radians(float(hip))


class Motor:
    def __init__(self, bus: MotorBus, motor_id: int) -> None:
        self.bus, self.id, self.enabled = bus, motor_id, False

    def enable(self) -> None:
        self.enabled = True
        self.bus.currents[self.id] = 0.0

    def position_rad(self) -> float:
        return self.bus.hip_rad(self.id)

    def current_a(self) -> float:
        return self.bus.currents.get(self.id, 0.0)

    def set_current_a(self, amps: float) -> None:
        if self.enabled:
            self.bus.currents[self.id] = max(-MAX_CURRENT_A, min(MAX_CURRENT_A, amps))

    def disable(self) -> None:
        self.enabled = False
        self.bus.currents[self.id] = 0.0
