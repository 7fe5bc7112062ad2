"""The seam between a session and a device: the Exoskeleton and motion-capture interfaces.

This is the public interface a host plug-in implements (``prefex.exoskeletons``, see
``exo/plugins.py`` and docs/devices.md). prefex's simulator (exo/sim), its network client
(exo/link) and the device kit run in-process (exo/hardware) implement it; the session drives
every device through these methods alone, from one thread.

Timing, as the session uses it: ``set_profile`` and ``set_assistance`` are called at phase
boundaries (a few times a minute), ``read_telemetry`` about every 20-100 ms, ``link_state`` as
often. None of them may block for longer than a control period or two (say 5 ms): the device's
own loop, not the host's calls, keeps the rate. ``safe_stop`` and ``close`` may wait for the
torque to reach zero (at most the fault ramp, 100 ms).

Safety duties (the device's, whoever implements it): every torque command is within
``info.torque_limit_nm`` and changes by at most the protocol's ``safety.rate_limit_nm_per_s``;
a changed profile and assistance on or off are smooth ramps over ``safety.ramp_s`` (never a
torque step); on a lost link, a fault or ``safe_stop`` the torque reaches exactly zero within
100 ms and stays there until ``rearm``; the device validates every profile itself.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import DeviceError
from ..profiles import LobeShape, SafetySpec, TorqueProfile
from ..records.telemetry import MocapBlock, TelemetryBlock


class LinkState(enum.StrEnum):
    """What the host knows about the device."""

    OK = "ok"
    LOST = "lost"  # no heartbeat or data in time; the device ramps to zero on its own
    SAFE = "safe"  # the device is in its safe state and needs an explicit re-arm
    TAKEN_OVER = "taken_over"  # another host holds the device; this one waits to be told


@dataclass(frozen=True)
class DeviceInfo:
    """What a device says it is: recorded in the session file (``exo.device``)."""

    name: str
    protocol_version: int
    torque_limit_nm: float
    control_rate_hz: float
    telemetry_rates_hz: tuple[float, ...]


@dataclass(frozen=True)
class DeviceSpec:
    """The part of a protocol a device runs: its safety, rate, lobe shape and gait prior.

    ``control_rate_hz`` the controller's rate (Hz), ``stride_time_s`` the phase estimator's
    prior stride (s), ``mocap_rate_hz`` the simulated motion capture's rate (Hz), ``safety``
    the torque limit (Nm), rate limit (Nm/s) and ramp (s), ``shape`` the lobe shape (%GC),
    ``protocol_name`` the protocol they come from (named in messages and the device check's
    report). The defaults are the paper protocol's. The device layer takes this, never the
    whole protocol: the session builds it (session/device_spec.py).
    """

    safety: SafetySpec = SafetySpec()
    shape: LobeShape = LobeShape()
    control_rate_hz: float = 500.0
    stride_time_s: float = 1.1
    mocap_rate_hz: float = 100.0
    protocol_name: str = "unnamed"


class Exoskeleton(Protocol):
    """A hip exoskeleton as a session sees it: implement this to add a device (module doc).

    Legs are ordered (right, left); torque is flexion-positive, in Nm; angles in degrees,
    flexion positive; phase in %GC from the leg's heel strike. Errors a session shows its
    operator are ``prefex_cli.errors.DeviceError`` (one line each).
    """

    @property
    def info(self) -> DeviceInfo:
        """What the device is; read once after opening (a session records it). Its torque
        limit must be at least the protocol's and its control rate the protocol's."""

    def set_profile(self, profile: TorqueProfile) -> None:
        """Make ``profile`` the active one. With assistance on, crossfade from the current
        blend to it over ``safety.ramp_s`` (no torque step); with assistance off it takes effect
        at once. The device validates it itself (finite features, peak torques within its
        limit, peak times in [0, 100] %GC, rise times in (0, 100] %GC) and raises DeviceError,
        leaving the motor as it was, for one it refuses. Returns within a few ms."""

    def set_assistance(self, on: bool) -> None:
        """Ramp the assistance gain to 1 (on) or 0 (off) over ``safety.ramp_s`` (smoothstep).
        DeviceError for on while in the safe state (``rearm`` first). Returns at once: the ramp
        runs on the device."""

    def read_telemetry(self) -> TelemetryBlock:
        """Every control tick since the previous read, in order, none dropped or repeated:
        device time, both hip angles and velocities, the torque commanded and measured (the
        commanded torque where there is no sensor: joint power, the power participant and the
        analysis use it; never NaN), the gait phase and heel strikes, the assistance gain and
        the active profile's id. Called every 20-100 ms; returns what is buffered without
        waiting."""

    def link_state(self) -> LinkState:
        """OK, LOST (the device is ramping to zero on its own), SAFE (needs ``rearm``) or
        TAKEN_OVER. Cheap: polled as often as telemetry."""

    def rearm(self) -> None:
        """Leave the safe state after a fault or a lost link; assistance stays off until
        ``set_assistance(True)``. DeviceError if the device cannot re-arm."""

    def safe_stop(self) -> None:
        """Assistance off at once: torque to exactly zero within 100 ms, and stay off (the safe
        state) until ``rearm``. Must work whatever state the device is in."""

    def close(self) -> None:
        """Safe stop, then release the device (threads, sockets, the bus). Idempotent."""


class Acquisition(Protocol):
    """A motion-capture stream (the simulated XSens, or later a live MVN stream)."""

    def read_frames(self) -> MocapBlock:
        """Every frame since the previous read."""


@runtime_checkable
class WithMotionCapture(Protocol):
    """An exoskeleton that also supplies motion capture (the simulator does)."""

    @property
    def mocap(self) -> Acquisition: ...


def check_profile(profile: TorqueProfile, torque_limit_nm: float) -> None:
    """Raise DeviceError (one line naming the feature) unless a device may run ``profile``:
    six finite features, peak torques in [0, limit] Nm, peak times in [0, 100] %GC, rise times
    in (0, 100] %GC. Part of the safety contract: every device refuses such a profile, whatever
    the host sent (the reference device, the device kit and the examples call this)."""
    features = np.asarray(profile.features, dtype=float)
    name = f"profile {profile.id}" if profile.id >= 0 else "profile"
    if features.shape != (6,) or not np.all(np.isfinite(features)):
        raise DeviceError(f"{name} refused: its six features must be finite numbers")
    limit = torque_limit_nm
    for index, label in ((0, "extension"), (3, "flexion")):
        if not 0.0 <= features[index] <= limit:
            raise DeviceError(
                f"{name} refused: {label} peak torque {features[index]:g} Nm "
                f"is outside [0, {limit:g}] Nm (the device's torque limit)"
            )
    for index, label in ((1, "extension"), (4, "flexion")):
        if not 0.0 <= features[index] <= 100.0:
            raise DeviceError(
                f"{name} refused: {label} peak time {features[index]:g} %GC is outside [0, 100] %GC"
            )
    for index, label in ((2, "extension"), (5, "flexion")):
        if not 0.0 < features[index] <= 100.0:
            raise DeviceError(
                f"{name} refused: {label} rise time {features[index]:g} %GC is outside (0, 100] %GC"
            )
