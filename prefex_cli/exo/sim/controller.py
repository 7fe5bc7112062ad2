"""The device's 500 Hz torque controller: one copy, used by the simulator and the reference server.

Per tick and per leg (0 right, 1 left), with the estimated gait phase ``phi`` (%GC, NaN while
the phase is unknown):

    mix(t, phi) = (1 - c(t)) * sum_i w_i tau_i(phi) + c(t) * tau_target(phi)    crossfade
    x(t)        = clamp(g(t) * mix(t, phi), -L, L)                              gain, limit
    y(t)        = x(t)                       if |x(t) - y(t - dt)| <= R dt      rate limit
                  y(t - dt) + sign(...) R dt  otherwise
    y(t)        = clamp(y(t), -E(t), E(t))   during a fault stop               envelope

``tau_i`` are profiles' torques (``TorqueProfile.torque_nm`` with the protocol's LobeShape, no
torque when the phase is NaN), ``g`` the assistance gain and ``c`` the crossfade weight, both
smoothstep ramps s(x) = 3x^2 - 2x^3 over ``safety.ramp_s`` started whenever assistance switches
or the profile changes while assistance is on (a change with the gain at 0 takes effect at
once: nothing moves). ``L`` is ``safety.torque_limit_nm`` and ``R`` ``safety.rate_limit_nm_per_s``,
so the command never exceeds the limit and never steps by more than ``R dt`` per tick.

A fault stop ramps the gain to 0 and bounds |y| by an envelope E(t) = |y(t0)| (1 - s((t - t0) /
FAULT_RAMP_S)) per leg, so the torque is exactly 0 from ``FAULT_RAMP_S`` (80 ms, inside the
100 ms bound) after the fault on. Where the envelope falls faster than ``R`` allows, the
envelope wins: reaching zero in time matters more than the rate limit. The controller then
stays SAFE, ignoring assistance-on, until ``rearm()``.

The device never trusts the host: ``set_profile`` refuses (DeviceError, nothing moves) a profile
with non-finite features, a peak torque above the torque limit, peak times outside
[0, 100] %GC or rise times outside (0, 100] %GC.

Time: commands must be asked in increasing time; an event at ``at_s`` applies to ticks with
``time_s >= at_s`` (events dated before the last commanded tick apply from the next tick).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import DeviceError
from ...profiles import LobeShape, SafetySpec, Smoothing, TorqueProfile, smoothstep
from ...records.telemetry import NO_PROFILE
from ..device import check_profile

FAULT_RAMP_S = 0.08
_LEGS = 2
_PRUNE_WEIGHT = 1e-12


class ControllerState(enum.StrEnum):
    ACTIVE = "active"
    SAFE = "safe"  # after a fault stop: torque ramps to 0, assistance-on ignored until rearm()


class ControlOutput(NamedTuple):
    """What ``Controller.command`` returns for ``n`` ticks."""

    torque_nm: NDArray[np.float64]  # (n, 2) commanded torque, flexion positive
    gain: NDArray[np.float64]  # (n,) assistance gain in [0, 1]
    profile_id: NDArray[np.int32]  # (n,) id of the profile set, NO_PROFILE when none


@dataclass(frozen=True)
class _Ramp:
    """v(t) = start + (end - start) * s(clip((t - start_s) / duration_s, 0, 1))."""

    start_s: float
    start_value: float
    end_value: float
    duration_s: float

    def at(self, time_s: NDArray[np.float64]) -> NDArray[np.float64]:
        x = np.clip((time_s - self.start_s) / self.duration_s, 0.0, 1.0)
        return self.start_value + (self.end_value - self.start_value) * smoothstep(x, Smoothing.C1)

    def value(self, time_s: float) -> float:
        return float(self.at(np.array([time_s]))[0])

    def done(self, time_s: float) -> bool:
        return time_s >= self.start_s + self.duration_s


class Controller:
    """Phase -> torque with limit, rate limit, smooth ramps and a fault stop (see module doc)."""

    def __init__(
        self, safety: SafetySpec, shape: LobeShape = LobeShape(), rate_hz: float = 500.0
    ) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise DeviceError(f"controller rate must be a positive number of Hz, got {rate_hz}")
        self.safety = safety
        self.shape = shape
        self.rate_hz = float(rate_hz)
        self._limit = safety.limit
        self._step_nm = safety.rate_limit_nm_per_s / self.rate_hz
        self._state = ControllerState.ACTIVE
        self._assistance_on = False
        self._gain = _Ramp(0.0, 0.0, 0.0, safety.ramp_s)
        self._target: TorqueProfile | None = None
        self._sources: list[tuple[TorqueProfile | None, float]] = []
        self._fade = _Ramp(0.0, 1.0, 1.0, safety.ramp_s)
        self._envelope: tuple[float, NDArray[np.float64]] | None = None  # (t0, |y(t0)| per leg)
        self._last_time_s = -math.inf
        self._last_torque_nm = np.zeros(_LEGS)

    # --- state -----------------------------------------------------------------------------

    @property
    def state(self) -> ControllerState:
        return self._state

    @property
    def profile(self) -> TorqueProfile | None:
        """The profile most recently set (the one faded to)."""
        return self._target

    @property
    def assistance_on(self) -> bool:
        return self._assistance_on

    @property
    def last_torque_nm(self) -> NDArray[np.float64]:
        """(2,) the torque of the last commanded tick."""
        return self._last_torque_nm.copy()

    # --- events ----------------------------------------------------------------------------

    def validate_profile(self, profile: TorqueProfile) -> None:
        """Raise DeviceError unless the device may run ``profile`` (exo/device.py)."""
        check_profile(profile, self._limit.limit_nm)

    def set_profile(self, profile: TorqueProfile | None, at_s: float) -> None:
        """Fade to ``profile`` (None: no torque) over ramp_s from ``at_s``; at once if gain is 0."""
        if profile is not None:
            self.validate_profile(profile)
        at_s = self._event_time(at_s)
        if self._gain_is_zero(at_s):
            self._sources = []
            self._fade = _Ramp(at_s, 1.0, 1.0, self.safety.ramp_s)
        else:
            self._sources = self._mixture_at(at_s)
            self._fade = _Ramp(at_s, 0.0, 1.0, self.safety.ramp_s)
        self._target = profile

    def set_assistance(self, on: bool, at_s: float) -> bool:
        """Ramp the gain to 1 (on) or 0 (off) from ``at_s``; False (ignored) if on while SAFE."""
        if on and self._state is ControllerState.SAFE:
            return False
        at_s = self._event_time(at_s)
        if on != self._assistance_on:
            self._gain = _Ramp(at_s, self._gain.value(at_s), 1.0 if on else 0.0, self.safety.ramp_s)
        self._assistance_on = on
        return True

    def fault_stop(self, at_s: float) -> None:
        """Torque to exactly 0 within FAULT_RAMP_S of ``at_s``; SAFE until ``rearm()``."""
        at_s = self._event_time(at_s)
        if self._state is not ControllerState.SAFE:
            self._envelope = (at_s, np.abs(self._last_torque_nm))
            self._gain = _Ramp(at_s, self._gain.value(at_s), 0.0, FAULT_RAMP_S)
        self._state = ControllerState.SAFE
        self._assistance_on = False

    def rearm(self) -> None:
        """Leave SAFE; assistance stays off (a fault ramp under way still completes)."""
        self._state = ControllerState.ACTIVE

    # --- the tick --------------------------------------------------------------------------

    def command(self, time_s: ArrayLike, phase_pct: ArrayLike) -> ControlOutput:
        """Torque for ticks at ``time_s`` (n,) (increasing) with estimated ``phase_pct`` (n, 2)."""
        times = np.asarray(time_s, dtype=float).reshape(-1)
        phases = np.asarray(phase_pct, dtype=float).reshape(times.shape[0], _LEGS)
        n = times.shape[0]
        if n == 0:
            return ControlOutput(np.zeros((0, _LEGS)), np.zeros(0), np.zeros(0, np.int32))
        gain = self._gain.at(times)
        if gain.any():
            target = self._limit.apply(gain[:, None] * self._mix(times, phases))
        else:  # assistance off: the profiles' torque is not needed
            target = np.zeros((n, _LEGS))
        envelope = self._envelope_at(times)
        torque = _slew(target, self._last_torque_nm, self._step_nm, envelope)
        self._last_torque_nm = torque[-1].copy()
        self._last_time_s = float(times[-1])
        self._collapse(self._last_time_s)
        profile_id = self._target.id if self._target is not None else NO_PROFILE
        return ControlOutput(torque, gain, np.full(n, profile_id, dtype=np.int32))

    # --- internals -------------------------------------------------------------------------

    def _event_time(self, at_s: float) -> float:
        if not math.isfinite(at_s):
            raise DeviceError(f"event time must be a finite number of seconds, got {at_s}")
        return max(float(at_s), math.nextafter(self._last_time_s, math.inf))

    def _gain_is_zero(self, at_s: float) -> bool:
        return self._gain.done(at_s) and self._gain.end_value == 0.0

    def _mixture_at(self, at_s: float) -> list[tuple[TorqueProfile | None, float]]:
        """The current blend at ``at_s`` as (profile, weight) pairs, merged, tiny ones dropped."""
        faded = self._fade.value(at_s)
        pairs = [(p, w * (1.0 - faded)) for p, w in self._sources] + [(self._target, faded)]
        merged: list[tuple[TorqueProfile | None, float]] = []
        for profile, weight in pairs:
            for k, (known, known_weight) in enumerate(merged):
                if known == profile:
                    merged[k] = (known, known_weight + weight)
                    break
            else:
                merged.append((profile, weight))
        return [(p, w) for p, w in merged if w > _PRUNE_WEIGHT]

    def _collapse(self, time_s: float) -> None:
        if self._sources and self._fade.done(time_s):
            self._sources = []
        if (
            self._envelope is not None
            and time_s >= self._envelope[0] + FAULT_RAMP_S
            and not np.any(self._last_torque_nm)
        ):
            self._envelope = None

    def _profile_torque(
        self, profile: TorqueProfile | None, phases: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        if profile is None:
            return np.zeros_like(phases)
        known = np.isfinite(phases)
        if known.all():
            return profile.torque_nm(phases, self.shape)
        torque = profile.torque_nm(np.where(known, phases, 0.0), self.shape)
        return np.where(known, torque, 0.0)

    def _mix(self, times: NDArray[np.float64], phases: NDArray[np.float64]) -> NDArray[np.float64]:
        target = self._profile_torque(self._target, phases)
        if not self._sources:
            return target
        faded = self._fade.at(times)[:, None]
        source = sum(
            (w * self._profile_torque(p, phases) for p, w in self._sources), np.zeros_like(phases)
        )
        return (1.0 - faded) * source + faded * target

    def _envelope_at(self, times: NDArray[np.float64]) -> NDArray[np.float64] | None:
        if self._envelope is None:
            return None
        start_s, start_nm = self._envelope
        x = np.clip((times - start_s) / FAULT_RAMP_S, 0.0, 1.0)
        bound = start_nm[None, :] * (1.0 - smoothstep(x, Smoothing.C1))[:, None]
        return np.where((times < start_s)[:, None], np.inf, bound)


def _slew(
    target: NDArray[np.float64],
    previous: NDArray[np.float64],
    step: float,
    envelope: NDArray[np.float64] | None,
) -> NDArray[np.float64]:
    """The rate limit of the module doc, per leg; exact and independent of how ticks are split.

    Vectorized where y tracks x (the usual case); a Python loop only while the limit binds.
    """
    if envelope is None:
        jumps = np.abs(np.diff(target, axis=0, prepend=previous[None, :]))
        if not np.any(jumps > step):  # the usual case: the rate limit does not bind
            return target
    out = target.copy()
    for leg in range(target.shape[1]):
        x = target[:, leg]
        if envelope is not None:
            out[:, leg] = _slew_loop(x, float(previous[leg]), step, envelope[:, leg])
        else:
            out[:, leg] = _slew_fast(x, float(previous[leg]), step)
    return out


def _slew_fast(x: NDArray[np.float64], previous: float, step: float) -> NDArray[np.float64]:
    y = x.copy()
    n = x.shape[0]
    k = 0
    last = previous
    while k < n:
        jumps = np.abs(np.diff(x[k:], prepend=last)) > step
        first = int(np.argmax(jumps)) if jumps.any() else n - k
        k += first
        if k >= n:
            break
        last = y[k - 1] if k > 0 else last
        while k < n and abs(x[k] - last) > step:  # limiting: move by one step a tick
            last = last + math.copysign(step, x[k] - last)
            y[k] = last
            k += 1
        if k < n:
            last = x[k]  # caught up: y[k] = x[k]
            k += 1
    return y


def _slew_loop(
    x: NDArray[np.float64], previous: float, step: float, bound: NDArray[np.float64]
) -> NDArray[np.float64]:
    y = np.empty_like(x)
    last = previous
    for k in range(x.shape[0]):
        value = float(x[k])
        if abs(value - last) > step:
            value = last + math.copysign(step, value - last)
        last = min(max(value, -float(bound[k])), float(bound[k]))
        y[k] = last
    return y
