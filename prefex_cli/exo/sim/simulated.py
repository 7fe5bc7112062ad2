"""SimulatedExo: the walker, the device's sensors, phase estimation and the controller, on a Clock.

Every control tick i (time i / control_rate_hz, 500 Hz) and leg:

    encoder angle  q_i  = round((hip_i + n_i) / r) r,  n_i ~ N(0, encoder_noise_deg^2),
                          r = encoder_resolution_deg (14 bit per turn by default)
    velocity       w_i  = 2nd-order Butterworth (velocity_cutoff_hz) of (q_i - q_{i-1}) f_s
    phase, heel strike  = PhaseEstimator(q)            (hip encoder angle only)
    commanded      u_i  = Controller.command(t_i, phase)
    measured       m_i  = l_i + e_i,  l_i = a l_{i-1} + (1 - a) u_i  (first-order actuator lag),
                          a = exp(-dt / actuator_time_constant_s),  e_i ~ N(0, torque_noise_nm^2)

plus a 100 Hz motion-capture stream of the walker's true angles (with IMU noise) and foot
contacts. The filters (:mod:`filters`: numpy only, their output bit-identical for any split)
carry their state and every random draw is made in tick order from its own stream of ``seed``,
so a run is bit for bit the same for any split into blocks, and the same seed gives the same
telemetry.

Lazy catch-up: ``advance_to(t_s)`` simulates every tick up to ``t_s`` in vectorized blocks
(at most ``max_block_s`` each); every interface method first advances to ``clock.now_s()``, so a
session on the VirtualClock just sleeps on the clock and the device keeps up. On the RealClock a
:class:`RealTimeDriver` advances the device every tick; both take the same lock and code path,
and every tick's lateness on the wall clock is recorded (``lateness``).

The sensor side (walker, encoder, velocity, phase estimation, mocap) does not depend on the
torque (the walker's kinematics are fixed), so it is computed ahead in chunks of
``sensor_block_s`` (default 2 s on a virtual clock, 20 ms on the wall clock) and only the
controller and actuator run block by block up to the asked time; the result is the same.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import threading
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...clock import Clock
from ...errors import DeviceError, UsageError
from ...records.telemetry import MocapBlock, TelemetryBlock
from ..device import DeviceInfo, DeviceSpec
from .controlled import ControlledExoskeleton
from .controller import Controller
from .filters import RecursiveFilter, butterworth_lowpass, first_order_lag
from .phase import PhaseEstimator, PhaseEstimatorConfig
from .walker import GroundTruth, SimulatedMocap, Walker, WalkerParams

DEVICE_PROTOCOL_VERSION = 1
_SWITCH_INTERVAL_S = 0.0005
_REALTIME_PRIORITY = 10


@dataclass(frozen=True)
class SensorSpec:
    """The simulated device's sensors and actuator."""

    encoder_noise_deg: float = 0.05
    encoder_resolution_deg: float = 360.0 / 2**14
    velocity_cutoff_hz: float = 20.0
    actuator_time_constant_s: float = 0.008
    torque_noise_nm: float = 0.05
    mocap_noise_deg: float = 0.3

    def __post_init__(self) -> None:
        if min(self.encoder_noise_deg, self.torque_noise_nm, self.mocap_noise_deg) < 0:
            raise UsageError("sensor noise levels must not be negative")
        if self.encoder_resolution_deg <= 0 or self.actuator_time_constant_s <= 0:
            raise UsageError("encoder resolution and actuator time constant must be positive")


class _Sensed(NamedTuple):
    """The sensor side of consecutive ticks: (n,) times, (n, 2) the rest."""

    time_s: NDArray[np.float64]
    hip_angle_deg: NDArray[np.float64]
    hip_velocity_deg_s: NDArray[np.float64]
    phase_pct: NDArray[np.float64]
    heel_strike: NDArray[np.bool_]

    def part(self, start: int, stop: int) -> _Sensed:
        return _Sensed(
            self.time_s[start:stop],
            self.hip_angle_deg[start:stop],
            self.hip_velocity_deg_s[start:stop],
            self.phase_pct[start:stop],
            self.heel_strike[start:stop],
        )

    def after(self, start: int) -> _Sensed:
        return self.part(start, len(self.time_s))

    def join(self, other: _Sensed) -> _Sensed:
        if not len(self.time_s):
            return other
        return _Sensed(
            np.concatenate([self.time_s, other.time_s]),
            np.concatenate([self.hip_angle_deg, other.hip_angle_deg]),
            np.concatenate([self.hip_velocity_deg_s, other.hip_velocity_deg_s]),
            np.concatenate([self.phase_pct, other.phase_pct]),
            np.concatenate([self.heel_strike, other.heel_strike]),
        )


class SimulatedExo(ControlledExoskeleton):
    """An eWalk-like hip exoskeleton on a simulated walker (implements ``Exoskeleton``).

    ``device``: the protocol's safety, lobe shape, rates and prior stride (a DeviceSpec).
    ``walker`` None: the normative subject (WalkerParams defaults) at the device's prior
    stride time.
    """

    def __init__(
        self,
        device: DeviceSpec,
        clock: Clock,
        walker: WalkerParams | None = None,
        seed: int = 0,
        sensors: SensorSpec = SensorSpec(),
        max_block_s: float = 1.0,
        sensor_block_s: float | None = None,
    ) -> None:
        self.device = device
        self.clock = clock
        self.sensors = sensors
        self.rate_hz = float(device.control_rate_hz)
        self._max_block_ticks = max(1, round(max_block_s * self.rate_hz))
        params = walker if walker is not None else WalkerParams(stride_time_s=device.stride_time_s)
        walker_seed, encoder_seed, torque_seed, mocap_seed = np.random.SeedSequence(seed).spawn(4)
        self.walker = Walker(params, np.random.default_rng(walker_seed))
        self._mocap = SimulatedMocap(
            self.walker,
            np.random.default_rng(mocap_seed),
            device.mocap_rate_hz,
            sensors.mocap_noise_deg,
        )
        self._encoder_rng = np.random.default_rng(encoder_seed)
        self._torque_rng = np.random.default_rng(torque_seed)
        self.controller = Controller(device.safety, device.shape, self.rate_hz)
        self.estimator = PhaseEstimator(
            PhaseEstimatorConfig(rate_hz=self.rate_hz, prior_stride_s=device.stride_time_s)
        )
        self._velocity_filter = RecursiveFilter(
            *butterworth_lowpass(sensors.velocity_cutoff_hz, self.rate_hz), channels=(2,)
        )
        self._actuator = RecursiveFilter(
            *first_order_lag(sensors.actuator_time_constant_s, self.rate_hz), channels=(2,)
        )
        self._previous_angle: NDArray[np.float64] | None = None
        self._next_tick = 0
        if sensor_block_s is None:  # small chunks on the wall clock keep every tick short
            sensor_block_s = 2.0 if clock.is_virtual else 0.02
        self._sensor_block_ticks = max(1, round(sensor_block_s * self.rate_hz))
        self._buffer: _Sensed | None = None
        self._sensed_stop = 0
        self._telemetry: list[TelemetryBlock] = []
        self._frames: list[MocapBlock] = []
        self._pending_frames: list[MocapBlock] = []
        self._closed = False
        self.lock = threading.RLock()
        #: Tick lateness on the wall clock (None on a virtual clock): computed minus nominal.
        self.lateness: LatenessRecord | None = None if clock.is_virtual else LatenessRecord()

    # --- simulation ------------------------------------------------------------------------

    @property
    def time_s(self) -> float:
        """Time of the last simulated tick (-1 tick before the first)."""
        return (self._next_tick - 1) / self.rate_hz

    def advance_to(self, t_s: float) -> int:
        """Simulate every tick with time <= ``t_s``; returns how many ticks were simulated."""
        with self.lock:
            last = math.floor(t_s * self.rate_hz + 1e-9)
            start = self._next_tick
            while self._next_tick <= last:
                stop = min(last + 1, self._next_tick + self._max_block_ticks)
                self._simulate(self._next_tick, stop)
                if self.lateness is not None:
                    self.lateness.record(
                        self.clock.now_s() - np.arange(self._next_tick, stop) / self.rate_hz
                    )
                self._next_tick = stop
            return self._next_tick - start

    def _simulate(self, first: int, stop: int) -> None:
        """Controller and actuator for ticks [first, stop), on the sensors' precomputed output."""
        sensed = self._sensed(first, stop)
        command = self.controller.command(sensed.time_s, sensed.phase_pct)
        lagged = self._actuator.step(command.torque_nm)
        noise = self.sensors.torque_noise_nm * self._torque_rng.standard_normal((stop - first, 2))
        self._telemetry.append(
            TelemetryBlock(
                time_s=sensed.time_s,
                hip_angle_deg=sensed.hip_angle_deg,
                hip_velocity_deg_s=sensed.hip_velocity_deg_s,
                torque_command_nm=command.torque_nm,
                torque_measured_nm=lagged + noise,
                phase_pct=sensed.phase_pct,
                heel_strike=sensed.heel_strike,
                assistance=command.gain,
                profile_id=command.profile_id,
            )
        )
        self._release_frames(float(sensed.time_s[-1]))

    def _sensed(self, first: int, stop: int) -> _Sensed:
        """The sensor side of ticks [first, stop): it does not depend on the torque (the
        walker's kinematics are fixed), so it is computed ahead in chunks of ``sensor_block_s``,
        which changes nothing in the result but the cost."""
        while self._sensed_stop < stop:  # the buffer holds ticks [first, _sensed_stop)
            chunk = self._sense(self._sensed_stop, self._sensed_stop + self._sensor_block_ticks)
            self._buffer = chunk if self._buffer is None else self._buffer.join(chunk)
            self._sensed_stop += self._sensor_block_ticks
        if self._buffer is None:
            raise DeviceError("internal: no sensor data buffered")
        taken = self._buffer.part(0, stop - first)
        self._buffer = self._buffer.after(stop - first)
        return taken

    def _sense(self, first: int, stop: int) -> _Sensed:
        times = np.arange(first, stop) / self.rate_hz
        n = times.shape[0]
        s = self.sensors
        hip = self.walker.hip_flexion_deg(times)
        noisy = hip + s.encoder_noise_deg * self._encoder_rng.standard_normal((n, 2))
        angle = np.round(noisy / s.encoder_resolution_deg) * s.encoder_resolution_deg
        previous = angle[0] if self._previous_angle is None else self._previous_angle
        difference = np.diff(angle, axis=0, prepend=previous[None, :]) * self.rate_hz
        velocity = self._velocity_filter.step(difference)
        self._previous_angle = angle[-1].copy()
        estimate = self.estimator.step(times, angle)
        frames = self._mocap.frames_until(float(times[-1]))
        if len(frames):
            self._pending_frames.append(frames)
        return _Sensed(times, angle, velocity, estimate.phase_pct, estimate.heel_strike)

    def _release_frames(self, until_s: float) -> None:
        """Move the precomputed mocap frames with time <= ``until_s`` to the readable list."""
        while self._pending_frames:
            block = self._pending_frames[0]
            count = int(np.searchsorted(block.time_s, until_s + 1e-9, side="right"))
            if count == 0:
                return
            self._frames.append(block.slice(0, count))
            if count < len(block):
                self._pending_frames[0] = block.slice(count, len(block))
                return
            self._pending_frames.pop(0)

    def _catch_up(self) -> float:
        if self._closed:
            raise DeviceError("the simulated exoskeleton is closed")
        now_s = self.clock.now_s()
        self.advance_to(now_s)
        return now_s

    # --- the Exoskeleton interface ---------------------------------------------------------

    @property
    def info(self) -> DeviceInfo:
        return DeviceInfo(
            name="prefex simulated eWalk",
            protocol_version=DEVICE_PROTOCOL_VERSION,
            torque_limit_nm=self.device.safety.torque_limit_nm,
            control_rate_hz=self.rate_hz,
            telemetry_rates_hz=(self.rate_hz,),
        )

    def close(self) -> None:
        with self.lock:
            if not self._closed:
                self.controller.fault_stop(self._catch_up())
                self._closed = True

    # --- for tests, benchmarks and the reference server ------------------------------------

    def read_mocap(self) -> MocapBlock:
        """Every motion-capture frame since the previous read."""
        with self.lock:
            self._catch_up()
            block = self._frames[0] if len(self._frames) == 1 else MocapBlock.concat(self._frames)
            self._frames = []
            return block

    @property
    def mocap(self) -> MocapAcquisition:
        """The motion-capture stream as an ``Acquisition``."""
        return MocapAcquisition(self)

    def ground_truth(self) -> GroundTruth:
        """Heel strikes and toe-offs of both legs up to now (the device catches up first)."""
        with self.lock:
            self._catch_up()
            return self.walker.ground_truth(self.time_s)


class MocapAcquisition:
    """``Acquisition`` over a SimulatedExo's motion-capture stream."""

    def __init__(self, exo: SimulatedExo) -> None:
        self._exo = exo

    def read_frames(self) -> MocapBlock:
        return self._exo.read_mocap()


class LatenessRecord:
    """The lateness of the last ``history`` ticks (s), in a ring buffer."""

    def __init__(self, history: int = 1 << 17) -> None:
        self._values = np.zeros(history)
        self.count = 0

    def record(self, lateness_s: NDArray[np.float64]) -> None:
        size = self._values.shape[0]
        index = (self.count + np.arange(lateness_s.shape[0])) % size
        self._values[index] = lateness_s
        self.count += lateness_s.shape[0]

    def values(self) -> NDArray[np.float64]:
        """The retained values, oldest first."""
        size = self._values.shape[0]
        if self.count <= size:
            return self._values[: self.count].copy()
        return np.roll(self._values, -(self.count % size))


class RealTimeDriver:
    """Advances a SimulatedExo on the RealClock every tick, from a thread.

    Every tick's lateness (wall time when its command was computed minus its nominal time
    i / control_rate_hz) is recorded by the exo, whichever thread computed it. For steady
    ticks the driver thread asks for real-time scheduling (SCHED_FIFO, where permitted; else it
    runs as a normal thread) and lowers the interpreter's thread switch interval to 0.5 ms while
    it runs (so a busy host thread hands over the GIL in time); both are restored on stop.
    Use as a context manager, or ``start()`` / ``stop()``.
    """

    def __init__(self, exo: SimulatedExo, realtime_priority: bool = True) -> None:
        if exo.clock.is_virtual:
            raise UsageError("RealTimeDriver needs a SimulatedExo on the RealClock")
        self.exo = exo
        self.realtime_priority = realtime_priority
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._switch_interval_s = sys.getswitchinterval()

    def start(self) -> RealTimeDriver:
        if self._thread is None:
            self._stop.clear()
            self._switch_interval_s = sys.getswitchinterval()
            sys.setswitchinterval(min(self._switch_interval_s, _SWITCH_INTERVAL_S))
            self._thread = threading.Thread(target=self._run, name="simulated-exo", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
            sys.setswitchinterval(self._switch_interval_s)

    def __enter__(self) -> RealTimeDriver:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _run(self) -> None:
        if self.realtime_priority:
            _ask_realtime_scheduling()
        exo, clock = self.exo, self.exo.clock
        while not self._stop.is_set():
            clock.sleep_until(exo._next_tick / exo.rate_hz)
            exo.advance_to(clock.now_s())

    @property
    def ticks(self) -> int:
        """Ticks simulated on the wall clock so far (by any thread)."""
        return self.exo.lateness.count if self.exo.lateness is not None else 0

    def lateness_s(self) -> NDArray[np.float64]:
        """Lateness of the retained ticks, oldest first, seconds."""
        return self.exo.lateness.values() if self.exo.lateness is not None else np.zeros(0)


def _ask_realtime_scheduling() -> None:
    """SCHED_FIFO at a low real-time priority for the calling thread, if the OS permits."""
    # Not permitted or not Linux: a normal thread still meets the bound on a quiet machine.
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(_REALTIME_PRIORITY))
