"""SimulatedExo: the walker, the device's sensors, phase estimation and the controller, on a Clock.

Every control tick i (time i / control_rate_hz, 500 Hz) and leg:

    encoder angle  q_i  = round((hip_i + n_i) / r) r,  n_i ~ N(0, encoder_noise_deg^2),
                          r = encoder_resolution_deg (14 bit per turn by default)
    velocity       w_i  = 2nd-order Butterworth (velocity_cutoff_hz) of (q_i - q_{i-1}) f_s
    phase, heel strike  = PhaseEstimator(q)            (hip encoder angle only)
    commanded      u_i  = Controller.command(t_i, phase)
    measured       m_i  = a m_{i-1} + (1 - a) u_i + e_i,  a = exp(-dt / actuator_time_constant_s),
                          e_i ~ N(0, torque_noise_nm^2)

plus a 100 Hz motion-capture stream of the walker's true angles (with IMU noise) and foot
contacts. All filters carry their state and every random draw is made in tick order from its
own stream of ``seed``, so a run is bit for bit the same for any split into blocks, and the same
seed gives the same telemetry.

Lazy catch-up: ``advance_to(t_s)`` simulates every tick up to ``t_s`` in vectorized blocks
(at most ``max_block_s`` each); every interface method first advances to ``clock.now_s()``, so a
session on the VirtualClock just sleeps on the clock and the device keeps up. On the RealClock a
:class:`RealTimeDriver` advances the device every tick; both take the same lock and code path.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from ..errors import DeviceError, UsageError
from ..profiles import TorqueProfile
from ..protocol import ProtocolSpec
from ..session.clock import Clock
from .base import DeviceInfo, LinkState, MocapBlock, TelemetryBlock
from .controller import Controller, ControllerState
from .phase import PhaseEstimator, PhaseEstimatorConfig
from .walker import GroundTruth, SimulatedMocap, Walker, WalkerParams

DEVICE_PROTOCOL_VERSION = 1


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


class SimulatedExo:
    """An eWalk-like hip exoskeleton on a simulated walker (implements ``Exoskeleton``).

    ``walker`` None: the normative subject (WalkerParams defaults) at the protocol's stride time.
    """

    def __init__(self, protocol: ProtocolSpec, clock: Clock, walker: WalkerParams | None = None,
                 seed: int = 0, sensors: SensorSpec = SensorSpec(),
                 max_block_s: float = 1.0) -> None:
        self.protocol = protocol
        self.clock = clock
        self.sensors = sensors
        self.rate_hz = float(protocol.control_rate_hz)
        self._max_block_ticks = max(1, round(max_block_s * self.rate_hz))
        params = walker if walker is not None else WalkerParams(
            stride_time_s=protocol.stride_time_s)
        walker_seed, encoder_seed, torque_seed, mocap_seed = np.random.SeedSequence(seed).spawn(4)
        self.walker = Walker(params, np.random.default_rng(walker_seed))
        self._mocap = SimulatedMocap(self.walker, np.random.default_rng(mocap_seed),
                                     protocol.mocap_rate_hz, sensors.mocap_noise_deg)
        self._encoder_rng = np.random.default_rng(encoder_seed)
        self._torque_rng = np.random.default_rng(torque_seed)
        self.controller = Controller(protocol.safety, protocol.shape, self.rate_hz)
        self.estimator = PhaseEstimator(PhaseEstimatorConfig(
            rate_hz=self.rate_hz, prior_stride_s=protocol.stride_time_s))
        self._velocity_b, self._velocity_a = signal.butter(2, sensors.velocity_cutoff_hz,
                                                           fs=self.rate_hz)
        self._velocity_zi = np.zeros((2, 2))
        self._lag = math.exp(-1.0 / (self.rate_hz * sensors.actuator_time_constant_s))
        self._actuator_zi = np.zeros((1, 2))
        self._previous_angle: NDArray[np.float64] | None = None
        self._next_tick = 0
        self._telemetry: list[TelemetryBlock] = []
        self._frames: list[MocapBlock] = []
        self._closed = False
        self.lock = threading.RLock()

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
                self._next_tick = stop
            return self._next_tick - start

    def _simulate(self, first: int, stop: int) -> None:
        times = np.arange(first, stop) / self.rate_hz
        n = times.shape[0]
        s = self.sensors
        hip = self.walker.hip_flexion_deg(times)
        noisy = hip + s.encoder_noise_deg * self._encoder_rng.standard_normal((n, 2))
        angle = np.round(noisy / s.encoder_resolution_deg) * s.encoder_resolution_deg
        previous = angle[0] if self._previous_angle is None else self._previous_angle
        difference = np.diff(angle, axis=0, prepend=previous[None, :]) * self.rate_hz
        velocity, self._velocity_zi = signal.lfilter(self._velocity_b, self._velocity_a,
                                                     difference, axis=0, zi=self._velocity_zi)
        self._previous_angle = angle[-1].copy()
        estimate = self.estimator.step(times, angle)
        command = self.controller.command(times, estimate.phase_pct)
        lagged, self._actuator_zi = signal.lfilter([1.0 - self._lag], [1.0, -self._lag],
                                                   command.torque_nm, axis=0,
                                                   zi=self._actuator_zi)
        measured = lagged + s.torque_noise_nm * self._torque_rng.standard_normal((n, 2))
        self._telemetry.append(TelemetryBlock(
            time_s=times, hip_angle_deg=angle, hip_velocity_deg_s=np.asarray(velocity),
            torque_command_nm=command.torque_nm, torque_measured_nm=np.asarray(measured),
            phase_pct=estimate.phase_pct, heel_strike=estimate.heel_strike,
            assistance=command.gain, profile_id=command.profile_id))
        frames = self._mocap.frames_until(float(times[-1]))
        if len(frames):
            self._frames.append(frames)

    def _catch_up(self) -> float:
        if self._closed:
            raise DeviceError("the simulated exoskeleton is closed")
        now_s = self.clock.now_s()
        self.advance_to(now_s)
        return now_s

    # --- the Exoskeleton interface ---------------------------------------------------------

    @property
    def info(self) -> DeviceInfo:
        return DeviceInfo(name="prefex simulated eWalk", protocol_version=DEVICE_PROTOCOL_VERSION,
                          torque_limit_nm=self.protocol.safety.torque_limit_nm,
                          control_rate_hz=self.rate_hz, telemetry_rates_hz=(self.rate_hz,))

    def set_profile(self, profile: TorqueProfile) -> None:
        """Crossfade to ``profile``; DeviceError (nothing moves) if the device refuses it."""
        with self.lock:
            self.controller.set_profile(profile, self._catch_up())

    def set_assistance(self, on: bool) -> None:
        """Ramp assistance on or off; DeviceError for on while in the safe state."""
        with self.lock:
            if not self.controller.set_assistance(on, self._catch_up()):
                raise DeviceError("the exoskeleton is in its safe state: rearm it before "
                                  "switching assistance on")

    def read_telemetry(self) -> TelemetryBlock:
        with self.lock:
            self._catch_up()
            block = TelemetryBlock.concat(self._telemetry)
            self._telemetry = []
            return block

    def link_state(self) -> LinkState:
        with self.lock:
            self._catch_up()
            return (LinkState.SAFE if self.controller.state is ControllerState.SAFE
                    else LinkState.OK)

    def rearm(self) -> None:
        with self.lock:
            self._catch_up()
            self.controller.rearm()

    def safe_stop(self) -> None:
        with self.lock:
            self.controller.fault_stop(self._catch_up())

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
            block = MocapBlock.concat(self._frames)
            self._frames = []
            return block

    @property
    def mocap(self) -> MocapAcquisition:
        """The motion-capture stream as an ``Acquisition``."""
        return MocapAcquisition(self)

    def ground_truth(self) -> GroundTruth:
        """Heel strikes and toe-offs of both legs up to the last simulated tick."""
        with self.lock:
            return self.walker.ground_truth(self.time_s)


class MocapAcquisition:
    """``Acquisition`` over a SimulatedExo's motion-capture stream."""

    def __init__(self, exo: SimulatedExo) -> None:
        self._exo = exo

    def read_frames(self) -> MocapBlock:
        return self._exo.read_mocap()


class RealTimeDriver:
    """Advances a SimulatedExo on the RealClock every tick, from a thread, measuring lateness.

    Lateness of a tick = wall time when its command was computed minus its nominal time
    (i / control_rate_hz). The last ``history`` ticks' lateness is kept.
    Use as a context manager, or ``start()`` / ``stop()``.
    """

    def __init__(self, exo: SimulatedExo, history: int = 1 << 17) -> None:
        if exo.clock.is_virtual:
            raise UsageError("RealTimeDriver needs a SimulatedExo on the RealClock")
        self.exo = exo
        self._lateness_s = np.zeros(history)
        self._count = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> RealTimeDriver:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="simulated-exo", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None

    def __enter__(self) -> RealTimeDriver:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _run(self) -> None:
        exo, clock = self.exo, self.exo.clock
        while not self._stop.is_set():
            clock.sleep_until(exo._next_tick / exo.rate_hz)
            with exo.lock:
                first = exo._next_tick
                exo.advance_to(clock.now_s())
                done_s = clock.now_s()
                self._record(done_s - np.arange(first, exo._next_tick) / exo.rate_hz)

    def _record(self, lateness_s: NDArray[np.float64]) -> None:
        size = self._lateness_s.shape[0]
        index = (self._count + np.arange(lateness_s.shape[0])) % size
        self._lateness_s[index] = lateness_s
        self._count += lateness_s.shape[0]

    @property
    def ticks(self) -> int:
        return self._count

    def lateness_s(self) -> NDArray[np.float64]:
        """Lateness of the retained ticks, oldest first, seconds."""
        size = self._lateness_s.shape[0]
        if self._count <= size:
            return self._lateness_s[:self._count].copy()
        return np.roll(self._lateness_s, -(self._count % size))
