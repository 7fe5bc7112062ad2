"""HardwareExo: prefex's device side around a hardware backend's physical I/O.

Every control tick i (nominal time t_i = i / control_rate_hz) the loop does, in this order:

    reading  = backend.read(t_i)                 both hip angles (deg), measured torque or NaN
                                                 (no sensor: telemetry then reports the command)
    velocity = 2nd-order Butterworth (20 Hz) of the angle's difference quotient
    phase, heel strike = PhaseEstimator(angle)   the simulator's estimator (exo/sim/phase.py)
    torque   = Controller.command(t_i, phase)    lobes, crossfades, gain ramps, torque limit,
                                                 rate limit, fault envelope (exo/sim/controller.py)
    backend.command(torque)
    lateness = clock.now_s() - t_i               recorded per tick (``lateness``)

so a backend supplies only ``read``, ``command`` and ``safe_stop`` and everything else is the
code the simulator and the reference device already run. On the wall clock a thread runs the
loop (``start``/``close``; SCHED_FIFO where the OS permits, as the simulator's driver); a tick
that starts more than ``stall_limit_s`` late, or any exception from the backend, faults the
device: zero torque commanded, ``backend.safe_stop()``, the safe state (a failed backend stays
failed). On a virtual clock (a simulated backend only) the ticks run lazily in blocks up to the
asked time, as SimulatedExo does, so a ``--fast`` session runs through the same code.

HardwareExo implements ``Exoskeleton`` (the in-process ``--exo hardware:NAME[:CONFIG]``) and the
device interface ReferenceDevice drives behind the wire protocol (``prefex exo serve
--hardware NAME[:CONFIG]``), where the server adds the heartbeat watchdog and the link.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import threading

import numpy as np
from numpy.typing import NDArray

from ...clock import Clock
from ...errors import DeviceError, UsageError
from ...records.telemetry import TelemetryBlock
from ..device import DeviceInfo, DeviceSpec
from ..sim.controlled import ControlledExoskeleton
from ..sim.controller import Controller, ControllerState
from ..sim.filters import RecursiveFilter, butterworth_lowpass
from ..sim.phase import PhaseEstimator, PhaseEstimatorConfig
from ..sim.simulated import DEVICE_PROTOCOL_VERSION, LatenessRecord
from .backend import HardwareBackend

VELOCITY_CUTOFF_HZ = 20.0
_SWITCH_INTERVAL_S = 0.0005
_REALTIME_PRIORITY = 10


class HardwareExo(ControlledExoskeleton):
    """The device kit over ``backend`` (module doc). Call ``start()`` on the wall clock."""

    def __init__(
        self,
        device: DeviceSpec,
        clock: Clock,
        backend: HardwareBackend,
        max_block_s: float = 0.5,
        stall_limit_s: float = 0.2,
        realtime_priority: bool = True,
    ) -> None:
        if clock.is_virtual and not backend.simulated:
            raise UsageError(
                f"the hardware backend {backend.name!r} drives real hardware, which runs on the "
                "wall clock only: drop --fast"
            )
        self.spec = device
        self.clock = clock
        self.backend = backend
        self.rate_hz = float(device.control_rate_hz)
        self.stall_limit_s = stall_limit_s
        self.realtime_priority = realtime_priority
        self._max_block_ticks = max(1, round(max_block_s * self.rate_hz))
        self.controller = Controller(device.safety, device.shape, self.rate_hz)
        self.estimator = PhaseEstimator(
            PhaseEstimatorConfig(rate_hz=self.rate_hz, prior_stride_s=device.stride_time_s)
        )
        self._velocity = RecursiveFilter(
            *butterworth_lowpass(VELOCITY_CUTOFF_HZ, self.rate_hz), channels=(2,)
        )
        self._previous_angle: NDArray[np.float64] | None = None
        self._next_tick = 0
        self._telemetry: list[TelemetryBlock] = []
        self.lock = threading.RLock()
        self.lateness: LatenessRecord | None = None if clock.is_virtual else LatenessRecord()
        self.failure: str | None = None  # the backend's fault, once it failed
        self.stalls = 0
        self._faults: list[str] = []  # faults the kit raised itself, for take_fault()
        self._closed = False
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._switch_interval_s = sys.getswitchinterval()
        backend.start()  # assistance off and no profile: zero torque until a session asks
        self._next_tick = max(0, math.ceil(clock.now_s() * self.rate_hz - 1e-9))

    # --- the loop ----------------------------------------------------------------------------

    def start(self) -> HardwareExo:
        """Run the loop on a thread (wall clock); a no-op on a virtual clock."""
        if self.clock.is_virtual or self._thread is not None:
            return self
        self._switch_interval_s = sys.getswitchinterval()
        sys.setswitchinterval(min(self._switch_interval_s, _SWITCH_INTERVAL_S))
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="hardware-exo", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        if self.realtime_priority:
            with contextlib.suppress(AttributeError, OSError):
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(_REALTIME_PRIORITY))
        while not self._stop.is_set():
            nominal_s = self._next_tick / self.rate_hz
            self.clock.sleep_until(nominal_s)
            with self.lock:
                if self._closed:
                    return
                late_s = self.clock.now_s() - nominal_s
                if late_s > self.stall_limit_s and self.controller.state is ControllerState.ACTIVE:
                    self.stalls += 1
                    self.controller.fault_stop(nominal_s)
                    self._faults.append(
                        f"control loop stalled: a tick started {late_s * 1000:.0f} ms late"
                    )
                self._ticks(self._next_tick, self._next_tick + 1)

    def advance_to(self, t_s: float) -> int:
        """Run every tick with time <= ``t_s`` (virtual clock; the loop thread otherwise)."""
        with self.lock:
            last = math.floor(t_s * self.rate_hz + 1e-9)
            start = self._next_tick
            while self._next_tick <= last:
                self._ticks(self._next_tick, min(last + 1, self._next_tick + self._max_block_ticks))
            return self._next_tick - start

    def _ticks(self, first: int, stop: int) -> None:
        """Ticks [first, stop): read all, estimate, command all (one tick on the wall clock)."""
        times = np.arange(first, stop) / self.rate_hz
        n = stop - first
        self._next_tick = stop
        if self.failure is not None:
            return
        angle = np.empty((n, 2))
        measured = np.empty((n, 2))
        try:
            for k in range(n):
                reading = self.backend.read(float(times[k]))
                angle[k] = reading.hip_angle_deg
                measured[k] = reading.torque_measured_nm
            if not np.all(np.isfinite(angle)):
                raise DeviceError("the backend read a hip angle that is not a finite number")
            previous = angle[0] if self._previous_angle is None else self._previous_angle
            velocity = self._velocity.step(
                np.diff(angle, axis=0, prepend=previous[None, :]) * self.rate_hz
            )
            self._previous_angle = angle[-1].copy()
            estimate = self.estimator.step(times, angle)
            command = self.controller.command(times, estimate.phase_pct)
            for k in range(n):
                self.backend.command(command.torque_nm[k])
        except Exception as exc:
            self._fail(f"{type(exc).__name__}: {exc}", float(times[0]))
            return
        if self.lateness is not None:
            self.lateness.record(self.clock.now_s() - times)
        # no torque sensor (NaN): the command stands in, so joint power can still be computed
        measured = np.where(np.isnan(measured), command.torque_nm, measured)
        self._telemetry.append(
            TelemetryBlock(
                time_s=times,
                hip_angle_deg=angle,
                hip_velocity_deg_s=velocity,
                torque_command_nm=command.torque_nm,
                torque_measured_nm=measured,
                phase_pct=estimate.phase_pct,
                heel_strike=estimate.heel_strike,
                assistance=command.gain,
                profile_id=command.profile_id,
            )
        )

    def _fail(self, detail: str, at_s: float) -> None:
        self.failure = detail
        self.controller.fault_stop(at_s)
        self._faults.append(f"hardware backend {self.backend.name!r} failed ({detail})")
        with contextlib.suppress(Exception):
            self.backend.command(np.zeros(2))
        with contextlib.suppress(Exception):
            self.backend.safe_stop()

    def take_fault(self) -> str | None:
        """The oldest fault the kit raised on its own (a failed backend, a stalled loop) not
        yet taken, or None: the server reports each to the host."""
        with self.lock:
            return self._faults.pop(0) if self._faults else None

    def _catch_up(self) -> float:
        if self._closed:
            raise DeviceError(f"the exoskeleton {self.backend.name!r} is closed")
        now_s = self.clock.now_s()
        if self.clock.is_virtual:
            self.advance_to(now_s)
        return now_s

    # --- the Exoskeleton interface -----------------------------------------------------------

    @property
    def info(self) -> DeviceInfo:
        return DeviceInfo(
            name=self.backend.name,
            protocol_version=DEVICE_PROTOCOL_VERSION,
            torque_limit_nm=self.spec.safety.torque_limit_nm,
            control_rate_hz=self.rate_hz,
            telemetry_rates_hz=(self.rate_hz,),
        )

    def rearm(self) -> None:
        with self.lock:
            self._catch_up()  # a failure found by the ticks due now refuses it too
            if self.failure is not None:
                raise DeviceError(
                    f"the hardware backend {self.backend.name!r} failed ({self.failure}): "
                    "not re-armed; restart the device"
                )
            super().rearm()

    def close(self) -> None:
        """Ramp to zero (the fault ramp, 80 ms), stop the loop, ``safe_stop`` and close the
        backend. Idempotent."""
        with self.lock:
            if self._closed:
                return
            now_s = self._catch_up()
            self.controller.fault_stop(now_s)
        if self._thread is not None:
            self.clock.sleep_until(now_s + 0.1)  # the loop commands the ramp to zero
            self._stop.set()
            self._thread.join(timeout=2.0)
            self._thread = None
            sys.setswitchinterval(self._switch_interval_s)
        elif self.clock.is_virtual:
            self.advance_to(now_s + 0.1)
        with self.lock:
            self._closed = True
            with contextlib.suppress(Exception):
                self.backend.command(np.zeros(2))
            try:
                self.backend.safe_stop()
            finally:
                self.backend.close()


def lateness_summary(kit: HardwareExo) -> str:
    """One line: ticks run, lateness p50 / p99 / max (ms), stalls, the backend's failure."""
    values = kit.lateness.values() if kit.lateness is not None else np.zeros(0)
    count = kit.lateness.count if kit.lateness is not None else 0
    if not len(values):
        text = f"control loop at {kit.rate_hz:g} Hz: no ticks on the wall clock"
    else:
        p50, p99 = np.percentile(values, [50, 99]) * 1000.0
        text = (
            f"control loop at {kit.rate_hz:g} Hz: {count} ticks, lateness p50 {p50:.3f} ms, "
            f"p99 {p99:.3f} ms, max {float(values.max()) * 1000.0:.3f} ms"
            f" (of the last {len(values)}); {kit.stalls} stalls"
        )
    return text + (f"; backend failed: {kit.failure}" if kit.failure else "")
