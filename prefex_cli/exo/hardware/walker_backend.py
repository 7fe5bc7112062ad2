"""``walker``: a simulated pair of hip motors worn by the simulated walker (``prefex.hardware``).

The stand-in for hardware that the tests, the bench and a first ``prefex exo serve --hardware
walker`` use: ``read(t)`` gives the walker's hip flexion at ``t`` (the same subject as ``--exo
sim`` with the same seed) through a 14-bit encoder with 0.05 deg noise, and the torque measured
by a first-order actuator lag (8 ms) of the commands; ``command`` records the torque. It runs
on any clock (``simulated``), so a ``--fast`` session can run the device kit through it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...errors import UsageError
from ..sim.walker import Walker, WalkerParams
from .backend import HardwareContext, HipReading

ENCODER_RESOLUTION_DEG = 360.0 / 2**14
ENCODER_NOISE_DEG = 0.05
ACTUATOR_TIME_CONSTANT_S = 0.008


class WalkerBackend:
    """Hip angles from a simulated walker, an ideal motor with a first-order lag."""

    simulated = True

    def __init__(self, context: HardwareContext, name: str = "prefex walker motors") -> None:
        rate_hz = context.device.control_rate_hz
        params = WalkerParams.random(
            np.random.default_rng([context.walker_seed, 7]),
            stride_time_s=context.device.stride_time_s,
        )
        walker_seed, noise_seed = np.random.SeedSequence(context.walker_seed).spawn(2)
        self.walker = Walker(params, np.random.default_rng(walker_seed))
        self._noise = np.random.default_rng(noise_seed)
        self._pole = math.exp(-1.0 / (rate_hz * ACTUATOR_TIME_CONSTANT_S))
        self._name = name
        self.torque_nm = np.zeros(2)  # the last command
        self._measured = np.zeros(2)
        self.started = False
        self.stopped = False
        self.closed = False

    @property
    def name(self) -> str:
        return self._name

    def start(self) -> None:
        self.started = True

    def read(self, time_s: float) -> HipReading:
        hip = self.walker.hip_flexion_deg(np.array([time_s]))[0]
        noisy = hip + ENCODER_NOISE_DEG * self._noise.standard_normal(2)
        angle = np.round(noisy / ENCODER_RESOLUTION_DEG) * ENCODER_RESOLUTION_DEG
        self._measured = self._pole * self._measured + (1.0 - self._pole) * self.torque_nm
        return HipReading(angle, self._measured.copy())

    def command(self, torque_nm: NDArray[np.float64]) -> None:
        self.torque_nm = np.array(torque_nm, dtype=float)

    def safe_stop(self) -> None:
        self.torque_nm = np.zeros(2)
        self.stopped = True

    def close(self) -> None:
        self.closed = True


def open_backend(arg: str | None, context: HardwareContext) -> WalkerBackend:
    """``--hardware walker`` (no argument)."""
    if arg:
        raise UsageError(f"--hardware walker takes no argument, got {arg!r}")
    return WalkerBackend(context)
