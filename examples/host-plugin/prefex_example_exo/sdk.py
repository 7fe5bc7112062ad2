"""A stand-in for a vendor's exoskeleton SDK: the device's firmware plays lobe tables.

What a typical vendor SDK offers: ``set_profile(table_r, table_l, fade_s, tag)`` (torque in Nm
at 0, 1, ..., 100 %GC per leg, crossfaded over ``fade_s``), ``set_gain(gain, ramp_s)``,
``read_sensors()`` (every 500 Hz sample since the last call) and ``stop()``. The firmware
estimates the gait phase from its hip encoders and clamps torque to its limit. Here the
"firmware" is simulated: prefex's walker wears it and prefex's phase estimator runs in it, on
the clock ``now`` gives (so it also runs on prefex's virtual clock).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from prefex_cli.exo.sim.phase import PhaseEstimator, PhaseEstimatorConfig
from prefex_cli.exo.sim.walker import Walker, WalkerParams

RATE_HZ = 500.0
LIMIT_NM = 12.0
PHASES = np.linspace(0.0, 100.0, 101)
Array = NDArray[np.float64]


class SDKError(Exception):
    """The device refused a command."""


def _smooth(t: Array, start_s: float, duration_s: float) -> Array:
    x = np.clip((t - start_s) / max(duration_s, 1e-9), 0.0, 1.0)
    return 3 * x**2 - 2 * x**3


class ExoDevice:
    """One exoskeleton on ``port`` (the stand-in opens nothing)."""

    name = "Example Exo (stand-in SDK)"

    def __init__(self, port: str, now: Callable[[], float], seed: int = 0, stride_s: float = 1.1):
        self.port, self.now = port, now
        params = WalkerParams.random(np.random.default_rng([seed, 7]), stride_time_s=stride_s)
        self._walker = Walker(params, np.random.default_rng(seed))
        self._phase = PhaseEstimator(PhaseEstimatorConfig(RATE_HZ, stride_s))
        self._tick = int(np.ceil(now() * RATE_HZ - 1e-9))
        self._old = self._new = np.zeros((2, 101))
        self._fade = (0.0, 0.0)  # start_s, duration_s
        self._tag = -1
        self._gain = (0.0, 0.0, 0.0, 0.0)  # start_s, from, to, duration_s
        self._last_hip: Array | None = None

    def _tables(self, t: Array) -> tuple[Array, Array]:
        c = _smooth(t, *self._fade)
        return c, 1.0 - c

    def _gain_at(self, t: Array) -> Array:
        start_s, start, end, duration_s = self._gain
        return start + (end - start) * _smooth(t, start_s, duration_s)

    def set_profile(self, table_r: Array, table_l: Array, fade_s: float, tag: int) -> None:
        tables = np.array([table_r, table_l], dtype=float)
        if tables.shape != (2, 101) or not np.all(np.abs(tables) <= LIMIT_NM):
            raise SDKError(f"profile tables must be 2 x 101 torques within +-{LIMIT_NM:g} Nm")
        t = self.now()
        new_weight, old_weight = self._tables(np.array([t]))
        self._old = old_weight[0] * self._old + new_weight[0] * self._new  # the blend now
        self._new, self._fade, self._tag = tables, (t, fade_s), tag

    def set_gain(self, gain: float, ramp_s: float) -> None:
        t = self.now()
        self._gain = (t, float(self._gain_at(np.array([t]))[0]), gain, ramp_s)

    def read_sensors(self) -> dict[str, Any]:
        stop = max(self._tick, int(np.floor(self.now() * RATE_HZ + 1e-9)) + 1)
        t = np.arange(self._tick, stop) / RATE_HZ
        self._tick = stop
        hip = self._walker.hip_flexion_deg(t)
        previous = hip[:1] if self._last_hip is None or not len(t) else self._last_hip
        velocity = np.diff(hip, axis=0, prepend=previous) * RATE_HZ
        self._last_hip = hip[-1:] if len(t) else self._last_hip
        estimate = self._phase.step(t, hip)
        known = np.isfinite(estimate.phase_pct)
        phase = np.where(known, estimate.phase_pct, 0.0)
        new_weight, old_weight = self._tables(t)
        torque = np.stack(
            [
                old_weight * np.interp(phase[:, k], PHASES, self._old[k])
                + new_weight * np.interp(phase[:, k], PHASES, self._new[k])
                for k in (0, 1)
            ],
            axis=1,
        )
        gain = self._gain_at(t)
        torque = np.clip(np.where(known, gain[:, None] * torque, 0.0), -LIMIT_NM, LIMIT_NM)
        return {
            "t": t,
            "hip_deg": hip,
            "hip_vel_deg_s": velocity,
            "torque_nm": torque,
            "phase_pct": estimate.phase_pct,
            "heel_strike": estimate.heel_strike,
            "gain": gain,
            "tag": np.full(len(t), self._tag, dtype=np.int32),
        }

    def stop(self) -> None:
        self.set_gain(0.0, 0.08)

    def close(self) -> None:
        self.stop()
