"""``prefex exo check``: drive a device through the contract's situations and measure each item.

The run, against one device (docs/device-check.md tells the story; an in-process device, the
simulator or a host plug-in, skips the wire's items 1, 7 and 9 as not applicable):

1. **authentication**: a HELLO under a wrong key and a correct HELLO followed by a wrong proof
   must both be refused; then the real handshake.
2. **capabilities**: the DEVICE_HELLO must fit the protocol (as a session would check).
3. Re-arm, profile A (its peaks at the torque limit the protocol allows), assistance on; a
   steady stretch of walking.
4. **profile change**: A <-> B (very different lobes), each sent while the torque is at least
   half its peak, then the crossfade watched for the largest dtau/dt.
5. **assistance off / on**: off while the torque is high, on while the profile's torque at the
   reported phase is high; each ramp watched for the largest dtau/dt.
6. **invalid profiles**: five kinds (peak above the limit, a negative peak, a NaN, a peak time
   past 100 %GC, a zero rise time), each must be refused with ERROR INVALID_PROFILE, the
   connection kept and the motor unchanged.
7. **heartbeat watchdog**: the last heartbeat is sent 300 ms before the profile's torque is
   predicted high, then none; the torque must be zero within 300 ms + 100 ms of the last
   heartbeat the device received.
8. **safe stop**: SAFE_STOP while the torque is high; zero within 100 ms of the device
   applying it.
9. **reconnection**: the connection is reset while assisting; the device must accept a new
   connection within 1 s, be SAFE on it, with zero torque from 100 ms after the drop, and
   re-arm.

Over everything the device sent: **telemetry rate**, **telemetry complete** (no index gap),
**telemetry jitter** (how late samples arrive beyond the earliest), **command latency**
(command to ACK), **torque limit** (never above the largest peak commanded), **gait phase**
(0 %GC at the device's own heel strikes, legs half a cycle apart). ``quick`` shortens the
steady stretch and repeats each situation once.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...errors import AuthenticationError, DeviceError, PrefexError
from ...profiles import LobeShape, Smoothing, TorqueProfile
from ..device import DeviceSpec, LinkState
from ..link.capabilities import FAULT_RAMP_MS, HEARTBEAT_TIMEOUT_MS, check_device
from ..link.messages import (
    SAMPLE_DTYPE,
    Assist,
    DeviceHello,
    DeviceState,
    Empty,
    Message,
    SetProfile,
    SmoothingCode,
    StateReason,
)
from ..link.wire import ErrorCode, MessageType
from . import measure
from .in_process import ExoskeletonProbe
from .probe import Reply, WireProbe, now_s, try_wrong_key, try_wrong_proof
from .target import CheckTarget
from .verdicts import CheckReport, Item, Value, Verdict

Progress = Callable[[str], None]

#: bounds not fixed by the device's own capabilities (docs/device-check.md gives the reasons)
RATE_TOLERANCE = 0.02  # telemetry rate within 2 % of the control rate
# the arrival times include the checking host's own delays: room for a busy host, and still
# under the host's 300 ms link timeout
JITTER_P99_S = 0.1
JITTER_MAX_S = 0.25
LATENCY_MAX_S = 0.25  # a quarter of the host's 1 s command timeout
RECONNECT_S = 1.0
NOTICE_DROP_S = 0.05  # for the device to see its link reset (the ramp bound counts from then)
PHASE_AT_STRIKE_PCT = 5.0
LEGS_APART_PCT = (40.0, 60.0)
SLOPE_TOLERANCE = 1.005  # f32 telemetry rounding
HIGH_FRACTION = 0.5  # "the torque is high": at least half the profile's peak


@dataclass(frozen=True)
class CheckSettings:
    quick: bool = False

    @property
    def steady_s(self) -> float:
        return 1.5 if self.quick else 8.0

    @property
    def repeats(self) -> int:
        return 1 if self.quick else 2


class _Abort(Exception):
    """The device stopped cooperating: the items not yet measured are not run."""


@dataclass
class _Window:
    what: str
    start_s: float  # device time
    end_s: float
    torque_nm: float  # |tau| when the command went out


_INVALID: tuple[tuple[str, Callable[[float], tuple[float, ...]]], ...] = (
    ("peak torque above the limit", lambda lim: (1.5 * lim, 12.0, 15.0, 0.5 * lim, 58.0, 12.0)),
    ("negative peak torque", lambda lim: (-1.0, 12.0, 15.0, 0.5 * lim, 58.0, 12.0)),
    ("a NaN feature", lambda lim: (0.5 * lim, 12.0, math.nan, 0.5 * lim, 58.0, 12.0)),
    ("peak time past 100 %GC", lambda lim: (0.5 * lim, 120.0, 15.0, 0.5 * lim, 58.0, 12.0)),
    ("zero rise time", lambda lim: (0.5 * lim, 12.0, 15.0, 0.5 * lim, 58.0, 0.0)),
)
_INVALID_FIRST_ID = 9000


def run_check(
    target: CheckTarget,
    spec: DeviceSpec,
    settings: CheckSettings = CheckSettings(),
    progress: Progress | None = None,
) -> CheckReport:
    """Check the device ``target`` names (target.py) against ``spec``, the protocol's part a
    device runs."""
    return _Run(target, spec, settings, progress or (lambda _: None)).run()


Probe = WireProbe | ExoskeletonProbe


class _Run:
    def __init__(
        self,
        target: CheckTarget,
        spec: DeviceSpec,
        settings: CheckSettings,
        progress: Progress,
    ) -> None:
        self.checked = target
        self.address, self.key, self.spec = target.address, target.key, spec
        self.settings, self.progress = settings, progress
        self.target = target.name
        self.items: dict[str, Item] = {}
        self.replies: list[tuple[str, Reply]] = []
        self.changes: list[_Window] = []  # profile changes
        self.switches: list[_Window] = []  # assistance off / on
        self.device: DeviceHello | None = None
        self.probe: Probe | None = None
        self._first: Probe | None = None  # the connection of everything but the last item
        self.second: WireProbe | None = None  # after the dropped link
        self.peak_nm = 0.0
        self.current: TorqueProfile | None = None
        self.notes: list[str] = []

    # --- the run ----------------------------------------------------------------------------

    def run(self) -> CheckReport:
        started = now_s()
        try:
            self._authenticate()
            self._capabilities()
            self._arm_and_walk()
            self._profile_changes()
            self._assistance_switches()
            self._invalid_profiles()
            self._watchdog()
            self._safe_stop()
            self._reconnection()
            self._steps()
            self._telemetry()
        except _Abort as exc:
            reason = str(exc)
            if self.probe is not None:
                self._steps()
                self._telemetry()
            for key, name, bound in _ITEMS:
                if key not in self.items:
                    self.items[key] = Item(key, name, "-", bound, Verdict.NOT_RUN, reason)
        finally:
            for probe in (self._first, self.second):
                if probe is not None:
                    if probe.lost is None:
                        probe.command(Empty(), MessageType.SAFE_STOP)
                    probe.close()
        if "latency" not in self.items or self.items["latency"].verdict is Verdict.NOT_RUN:
            self._latency()
        order = [key for key, _, _ in _ITEMS]
        items = tuple(sorted(self.items.values(), key=lambda i: order.index(i.key)))
        name = self.device.device_name if self.device is not None else ""
        return CheckReport(
            self.target,
            name,
            self.spec.protocol_name,
            self.settings.quick,
            now_s() - started,
            items,
            tuple(self.notes),
        )

    def _put(
        self,
        key: str,
        measured: str,
        ok: bool,
        failure: str = "",
        bound: str | None = None,
        **values: Value,
    ) -> None:
        name, default_bound = _NAMES[key]
        self.items[key] = Item(
            key,
            name,
            measured,
            bound or default_bound,
            Verdict.PASS if ok else Verdict.FAIL,
            "" if ok else failure,
            values,
        )

    # --- 1, 2: authentication and capabilities -----------------------------------------------

    def _not_applicable(self, key: str, why: str) -> None:
        name, bound = _NAMES[key]
        self.items[key] = Item(key, name, why, bound, Verdict.NOT_APPLICABLE)

    def _authenticate(self) -> None:
        if self.checked.exoskeleton is not None:
            self.progress("an in-process device: reading its telemetry")
            self.probe = self._first = ExoskeletonProbe(self.checked.exoskeleton, self.spec)
            self.device = self.probe.device
            self._not_applicable("auth", "in-process: no key")
            return
        self.progress("authentication: a wrong key, a wrong proof, then the key")
        wrong_key = try_wrong_key(self.address, self.key)
        wrong_proof = try_wrong_proof(self.address, self.key)
        try:
            probe = self._connect(3.0)
        except PrefexError as exc:
            self._put(
                "auth",
                f"wrong key: {wrong_key.answer}; wrong proof: {wrong_proof.answer}",
                False,
                f"cannot connect: {exc}",
            )
            raise _Abort("the device did not accept the key") from None
        self.probe = self._first = probe
        self.device = probe.device
        accepted = [
            what
            for what, refusal in (("a wrong key", wrong_key), ("a wrong proof", wrong_proof))
            if refusal.accepted
        ]
        measured = (
            f"handshake {probe.handshake_s * 1000:.1f} ms; wrong key: {wrong_key.answer}; "
            f"wrong proof: {wrong_proof.answer}"
        )
        self._put(
            "auth",
            measured,
            not accepted,
            "the device accepted a host with " + " and ".join(accepted) + " (it must refuse it)",
            handshake_ms=probe.handshake_s * 1000,
            wrong_key=wrong_key.answer,
            wrong_proof=wrong_proof.answer,
        )

    def _connect(self, within_s: float) -> WireProbe:
        """Connect, retrying while the device still holds a previous connection (BUSY)."""
        deadline = now_s() + within_s
        while True:
            try:
                return WireProbe(self.address, self.key, timeout_s=max(0.2, min(1.0, within_s)))
            except AuthenticationError:
                raise
            except DeviceError:
                if now_s() + 0.05 > deadline:
                    raise
                time.sleep(0.05)

    def _capabilities(self) -> None:
        device = self._hello()
        try:
            check_device(device, self.spec, self.address)
            fits, problem = True, ""
        except DeviceError as exc:
            fits, problem = False, str(exc)
        self._put(
            "capabilities",
            f"limit {device.torque_limit_nm:g} Nm, {device.control_rate_hz:g} Hz, rate limit "
            f"{device.rate_limit_nm_per_s:g} Nm/s, ramp {device.ramp_s:g} s, heartbeat "
            f"timeout {device.heartbeat_timeout_ms} ms, fault ramp {device.fault_ramp_ms} ms",
            fits,
            problem,
            bound=f"fits protocol {self.spec.protocol_name!r}",
            torque_limit_nm=device.torque_limit_nm,
            control_rate_hz=device.control_rate_hz,
            rate_limit_nm_per_s=device.rate_limit_nm_per_s,
            ramp_s=device.ramp_s,
            heartbeat_timeout_ms=device.heartbeat_timeout_ms,
            fault_ramp_ms=device.fault_ramp_ms,
        )

    # --- 3: arm and walk -------------------------------------------------------------------

    def _hello(self) -> DeviceHello:
        assert self.device is not None
        return self.device

    def _live(self) -> Probe:
        assert self.probe is not None
        if self.probe.lost is not None:
            raise _Abort(f"the device dropped the connection ({self.probe.lost})")
        return self.probe

    def _send(self, what: str, message: Message, kind: MessageType | None = None) -> Reply:
        probe = self._live()
        reply = probe.command(message, kind)
        self.replies.append((what, reply))
        return reply

    def _must(self, what: str, message: Message, kind: MessageType | None = None) -> Reply:
        reply = self._send(what, message, kind)
        if not reply.acked:
            answer = (
                f"ERROR {reply.error.code.name} ({reply.error.text})"
                if reply.error is not None
                else "no answer within 1 s"
            )
            raise _Abort(f"the device did not acknowledge {what}: {answer}")
        return reply

    def _profiles(self) -> tuple[TorqueProfile, TorqueProfile]:
        peak = self.peak_nm
        a = TorqueProfile((peak, 12.0, 15.0, peak, 58.0, 15.0), 9101, "check A")
        b = TorqueProfile((0.4 * peak, 24.0, 10.0, 0.4 * peak, 68.0, 10.0), 9102, "check B")
        return a, b

    def _set(self, profile: TorqueProfile) -> Reply:
        self.current = profile
        return self._must(
            f"profile {profile.label}",
            SetProfile(profile.id, tuple(float(v) for v in profile.features)),
        )

    def _assist_on(self) -> None:
        self._must("assistance on", Assist(True))
        self._wait_s(self._hello().ramp_s + 0.05)

    def _arm_and_walk(self) -> None:
        device = self._hello()
        self.peak_nm = min(self.spec.safety.torque_limit_nm, device.torque_limit_nm)
        self.progress("arming; profile A, assistance on, walking")
        self._must("re-arm", Empty(), MessageType.REARM)
        self._set(self._profiles()[0])
        self._assist_on()
        self._wait_high()
        self._wait_s(self.settings.steady_s)

    def _wait_s(self, seconds: float) -> None:
        end = now_s() + seconds
        while now_s() < end:
            self._live()
            time.sleep(min(0.02, max(0.0, end - now_s())))

    def _wait_high(self, fraction: float = HIGH_FRACTION) -> float:
        """Wait until |tau| >= fraction of the current profile's peak; that |tau| (Nm).

        A device found SAFE on its own (its watchdog fired because this host stalled, say) is
        re-armed once, with a note in the report."""
        assert self.current is not None
        level = fraction * max(self.current.features[0], self.current.features[3])
        for attempt in (1, 2):
            probe = self._live()
            if probe.wait_until(
                lambda s: float(np.abs(s["torque_command_nm"]).max()) >= level, 3.0
            ):
                latest = probe.latest
                return float(np.abs(latest["torque_command_nm"]).max()) if latest else 0.0
            self._live()
            why = self._safe_on_its_own()
            if attempt == 2 or why is None:
                raise _Abort(
                    f"the torque never reached {level:.3g} Nm within 3 s while assisting "
                    f"with {self.current.label} (peak {self.peak_nm:g} Nm)"
                )
            self.notes.append(
                f"the device went SAFE on its own ({why}) while it should have been assisting; "
                "the check re-armed it (a host stalled for 300 ms makes a correct device do "
                "this: run the check on a quiet host)"
            )
            self.progress(f"  the device went SAFE on its own ({why}): re-arming")
            self._rearm_and_assist()
        raise AssertionError("unreachable")

    def _safe_on_its_own(self) -> str | None:
        """The reason the device is SAFE now, if it is and the check did not ask for it."""
        probe = self._live()
        if isinstance(probe, WireProbe):
            if not probe.states:
                return None
            state = probe.states[-1][1]
            if state.state is DeviceState.SAFE and state.reason is not StateReason.HOST_SAFE_STOP:
                return state.reason.name.lower()
            return None
        return "safe" if probe.exo.link_state() is LinkState.SAFE else None

    def _window(self, what: str, reply: Reply, torque: float) -> _Window:
        probe = self._live()
        start = probe.to_device_s(reply.sent_s) - 0.005
        return _Window(what, start, start + self._hello().ramp_s + 0.1, torque)

    # --- 4, 5: profile changes and assistance switches ------------------------------------------

    def _profile_changes(self) -> None:
        a, b = self._profiles()
        for k in range(2 * self.settings.repeats):
            target = b if k % 2 == 0 else a
            self.progress(f"profile change to {target.label}")
            torque = self._wait_high()
            reply = self._set(target)
            self.changes.append(self._window(f"the change to {target.label}", reply, torque))
            self._wait_s(self._hello().ramp_s + 0.15)
        assert self.current is not None
        self._check_applied(self.current)

    def _check_applied(self, profile: TorqueProfile) -> None:
        latest = self._live().latest
        if latest is not None and int(latest["profile_id"]) != profile.id:
            raise _Abort(
                f"the telemetry names profile {int(latest['profile_id'])}, not "
                f"{profile.id} which the device acknowledged"
            )

    def _assistance_switches(self) -> None:
        for _ in range(self.settings.repeats):
            self.progress("assistance off, then on")
            torque = self._wait_high()
            reply = self._must("assistance off", Assist(False))
            self.switches.append(self._window("assistance off", reply, torque))
            self._wait_s(self._hello().ramp_s + 0.15)
            predicted = self._wait_predicted_high()
            reply = self._must("assistance on", Assist(True))
            self.switches.append(self._window("assistance on", reply, predicted))
            self._wait_s(self._hello().ramp_s + 0.15)

    def _stride_s(self) -> float:
        """The stride time from the device's right heel strikes (the protocol's until two)."""
        probe = self._live()
        samples, _ = probe.samples()
        strikes = samples["device_time_s"][(samples["flags"] & 1) != 0].astype(float)
        if len(strikes) < 2:
            return float(self.spec.stride_time_s)
        return float(np.median(np.diff(strikes)))

    def _wait_predicted_high(self, ahead_s: float = 0.0) -> float:
        """Wait until the profile's torque at the reported phase, ``ahead_s`` from now, is
        high: assistance switched on then steps visibly on a device without a ramp, and a
        watchdog due then stops a high torque."""
        assert self.current is not None
        profile, shape = self.current, _shape(self._hello())
        level = HIGH_FRACTION * max(profile.features[0], profile.features[3])
        ahead_pct = 100.0 * ahead_s / self._stride_s()

        def high(sample: NDArray[np.void]) -> bool:
            phase = np.asarray(sample["phase_pct"], dtype=float) + ahead_pct
            if not np.isfinite(phase).all():
                return False
            return float(np.abs(profile.torque_nm(phase, shape)).max()) >= level

        if not self._live().wait_until(high, 3.0):  # no usable phase: go on untimed
            self._live()
            self.progress("  the reported gait phase never neared the profile's peak in 3 s")
            return math.nan
        return level

    # --- 6: invalid profiles ----------------------------------------------------------------

    def _invalid_profiles(self) -> None:
        self.progress("invalid profiles")
        limit = self._hello().torque_limit_nm
        accepted: list[str] = []
        answers: list[str] = []
        for k, (what, features) in enumerate(_INVALID):
            reply = self._send(
                f"invalid profile ({what})", SetProfile(_INVALID_FIRST_ID + k, features(limit))
            )
            if reply.error is not None and reply.error.code is ErrorCode.INVALID_PROFILE:
                answers.append("refused")
                continue
            answer = (
                "ACK"
                if reply.acked
                else (f"ERROR {reply.error.code.name}" if reply.error else "no answer")
            )
            accepted.append(f"{what} ({answer})")
            answers.append(answer)
        self._wait_s(0.1)
        probe = self.probe
        assert probe is not None
        samples, _ = probe.samples()
        ran = set(np.unique(samples["profile_id"]).tolist()) & set(
            range(_INVALID_FIRST_ID, _INVALID_FIRST_ID + len(_INVALID))
        )
        if accepted and self.current is not None:  # back to a known profile for what follows
            self._set(self.current)
            self._wait_s(self._hello().ramp_s + 0.05)
        problems = [f"not refused with INVALID_PROFILE: {', '.join(accepted)}"] if accepted else []
        if ran:
            problems.append(f"the telemetry shows invalid profile(s) {sorted(ran)} running")
        if probe.lost is not None:
            problems.append(f"the connection was dropped ({probe.lost})")
        self._put(
            "invalid",
            f"{len(_INVALID) - len(accepted)} of {len(_INVALID)} refused",
            not problems,
            "; ".join(problems),
            refused=len(_INVALID) - len(accepted),
            sent=len(_INVALID),
        )

    # --- 7: watchdog ------------------------------------------------------------------------

    def _watchdog(self) -> None:
        if not isinstance(self.probe, WireProbe):
            self._not_applicable("watchdog", "in-process: no heartbeats")
            return
        limit_s = (HEARTBEAT_TIMEOUT_MS + FAULT_RAMP_MS) / 1000
        worst: float | None = 0.0
        details: list[str] = []
        failure = ""
        for _ in range(self.settings.repeats):
            self.progress("heartbeats stopped")
            self._wait_high()
            self._wait_predicted_high(ahead_s=HEARTBEAT_TIMEOUT_MS / 1000 + 0.01)
            probe = self.probe
            self._live()
            paused_s = now_s()
            last = probe.stop_heartbeats()
            self._wait_s(0.05)
            echo = probe.echoes.get(last) if last is not None else None
            if echo is not None:
                anchor = echo.device_receive_s
            elif last is not None:
                anchor = probe.to_device_s(last)
            else:
                anchor = probe.to_device_s(paused_s)
            self._wait_s(limit_s + 0.8)
            samples, _ = probe.samples()
            result = measure.time_to_zero(
                samples["device_time_s"].astype(float),
                samples["torque_command_nm"].astype(float),
                anchor,
                anchor + limit_s + 0.7,
            )
            torque = measure.time_to_zero(  # the torque when the watchdog is due to fire
                samples["device_time_s"].astype(float),
                samples["torque_command_nm"].astype(float),
                anchor + HEARTBEAT_TIMEOUT_MS / 1000,
                anchor + limit_s,
            ).torque_before_nm
            timeout_states = [
                s
                for t, s in probe.states
                if t > paused_s
                and s.state is DeviceState.SAFE
                and s.reason is StateReason.HEARTBEAT_TIMEOUT
            ]
            probe.pause_heartbeats(False)
            if result.after_s is None:
                worst = None
                late = measure.largest_between(
                    samples["device_time_s"].astype(float),
                    samples["torque_command_nm"].astype(float),
                    anchor + limit_s,
                    anchor + limit_s + 0.7,
                )
                failure = (
                    f"torque up to {late:.2f} Nm from {limit_s * 1000:.0f} ms to "
                    f"{limit_s + 0.7:.1f} s after the last heartbeat, never zero (from "
                    f"{torque:.1f} Nm): the device ignores the watchdog"
                )
                details.append("never zero")
            else:
                if worst is not None:
                    worst = max(worst, result.after_s)
                details.append(f"{result.after_s * 1000:.0f} ms (from {torque:.1f} Nm)")
                if result.after_s > limit_s and not failure:
                    failure = (
                        f"torque reached zero {result.after_s * 1000:.0f} ms after the last "
                        f"heartbeat (from {torque:.1f} Nm at {HEARTBEAT_TIMEOUT_MS} ms), more "
                        f"than {limit_s * 1000:.0f} ms"
                    )
            if not timeout_states and not failure:
                failure = "no STATE SAFE (heartbeat_timeout) reported after the heartbeats stopped"
            self._wait_s(0.25)
            self._rearm_and_assist()
        self._put(
            "watchdog",
            "zero torque " + ", ".join(details) + " after the last heartbeat",
            not failure,
            failure,
            worst_ms=None if worst is None else worst * 1000,
        )

    def _rearm_and_assist(self) -> None:
        reply = self._send("re-arm", Empty(), MessageType.REARM)
        if not reply.acked:  # a heartbeat may not have reached the device yet
            self._wait_s(0.2)
            self._must("re-arm", Empty(), MessageType.REARM)
        self._assist_on()

    # --- 8: safe stop -----------------------------------------------------------------------

    def _safe_stop(self) -> None:
        bound_s = FAULT_RAMP_MS / 1000
        worst: float | None = 0.0
        details: list[str] = []
        failure = ""
        for _ in range(self.settings.repeats):
            self.progress("safe stop")
            torque = self._wait_high()
            reply = self._must("safe stop", Empty(), MessageType.SAFE_STOP)
            probe = self._live()
            sent = probe.to_device_s(reply.sent_s)
            answered = probe.to_device_s(reply.answered_s or reply.sent_s)
            anchor = sent
            if reply.state is not None:  # when the device says it applied it, within reason
                anchor = min(max(reply.state.device_time_s, sent), answered)
            self._wait_s(0.6)
            samples, _ = probe.samples()
            result = measure.time_to_zero(
                samples["device_time_s"].astype(float),
                samples["torque_command_nm"].astype(float),
                anchor,
                anchor + 0.5,
            )
            if result.after_s is None:
                worst = None
                details.append("never zero")
                late = measure.largest_between(
                    samples["device_time_s"].astype(float),
                    samples["torque_command_nm"].astype(float),
                    anchor + bound_s,
                    anchor + 0.5,
                )
                failure = failure or (
                    f"torque up to {late:.2f} Nm from {bound_s * 1000:.0f} ms to 0.5 s after "
                    f"SAFE_STOP, never zero (from {torque:.1f} Nm)"
                )
            else:
                if worst is not None:
                    worst = max(worst, result.after_s)
                details.append(f"{result.after_s * 1000:.0f} ms")
                if result.after_s > bound_s + 1e-9 and not failure:
                    failure = (
                        f"torque reached zero {result.after_s * 1000:.0f} ms after SAFE_STOP "
                        f"(from {torque:.1f} Nm), more than {bound_s * 1000:.0f} ms"
                    )
            if reply.state is not None and reply.state.state is not DeviceState.SAFE:
                failure = failure or "the STATE answering SAFE_STOP is not SAFE"
            self._rearm_and_assist()
        self._put(
            "safe_stop",
            "zero torque " + ", ".join(details) + " after SAFE_STOP",
            not failure,
            failure,
            worst_ms=None if worst is None else worst * 1000,
        )

    # --- 9: reconnection --------------------------------------------------------------------

    def _reconnection(self) -> None:
        if not isinstance(self.probe, WireProbe):
            self._not_applicable("reconnect", "in-process: no link")
            return
        self.progress("dropping the link")
        self._wait_high()
        probe = self._live()
        dropped = now_s()
        dropped_device = probe.to_device_s(dropped)
        probe.close(abort=True)
        try:
            second = self._connect(3.0)
        except PrefexError as exc:
            self._put("reconnect", "no", False, f"no new connection within 3 s: {exc}")
            return
        self.second = second
        took_s = now_s() - dropped
        self.probe = second  # _live, _send now use it
        ramp_s = FAULT_RAMP_MS / 1000 + NOTICE_DROP_S
        second.wait_until(lambda s: float(s["device_time_s"]) > dropped_device + ramp_s + 0.2, 1.5)
        samples, _ = second.samples()
        after = samples["device_time_s"].astype(float) > dropped_device + ramp_s
        torque = np.abs(samples["torque_command_nm"][after].astype(float))
        first_state = second.states[0][1] if second.states else None
        problems: list[str] = []
        if took_s > RECONNECT_S:
            problems.append(f"reconnected after {took_s:.2f} s, more than {RECONNECT_S:g} s")
        if first_state is None or first_state.state is not DeviceState.SAFE:
            problems.append(
                "the device was still armed on the new connection (it must be SAFE after a "
                "dropped link)"
            )
        if len(torque) and float(torque.max()) > measure.ZERO_NM:
            problems.append(
                f"torque {float(torque.max()):.2f} Nm more than {ramp_s * 1000:.0f} ms after "
                "the link dropped"
            )
        if not len(torque):
            problems.append("no telemetry on the new connection")
        rearmed = self._send("re-arm after reconnection", Empty(), MessageType.REARM)
        if not rearmed.acked:
            problems.append("re-arm refused on the new connection")
        state = first_state.state.name if first_state is not None else "no STATE"
        self._put(
            "reconnect",
            f"reconnected in {took_s * 1000:.0f} ms; {state}"
            + (f", torque 0 from {ramp_s * 1000:.0f} ms" if len(torque) and not problems else ""),
            not problems,
            "; ".join(problems),
            reconnect_ms=took_s * 1000,
        )

    # --- measured over everything ------------------------------------------------------------

    def _steps(self) -> None:
        rate_limit = self.spec.safety.rate_limit_nm_per_s
        bound = f"<= {rate_limit:g} Nm/s (safety.rate_limit_nm_per_s)"
        samples = self._all_samples()
        for key, windows in (("step_profile", self.changes), ("step_assist", self.switches)):
            if not windows:
                continue
            worst = measure.Slope(0.0, math.nan, 0)
            at: _Window | None = None
            for window in windows:
                slope = measure.largest_slope(
                    samples["device_time_s"].astype(float),
                    samples["sample_index"].astype(np.int64),
                    samples["torque_command_nm"].astype(float),
                    window.start_s,
                    window.end_s,
                )
                if at is None or slope.nm_per_s > worst.nm_per_s:
                    worst, at = slope, window
            assert at is not None
            ok = worst.nm_per_s <= rate_limit * SLOPE_TOLERANCE
            leg = "right" if worst.leg == 0 else "left"
            self._put(
                key,
                f"largest {worst.nm_per_s:.0f} Nm/s ({len(windows)} changes, "
                f"from up to {_largest(w.torque_nm for w in windows):.1f} Nm)",
                ok,
                f"the torque stepped: {worst.nm_per_s:.0f} Nm/s on the {leg} leg at {at.what} "
                f"(from {at.torque_nm:.1f} Nm), above {rate_limit:g} Nm/s",
                bound=bound,
                largest_nm_per_s=worst.nm_per_s,
            )

    def _all_samples(self) -> NDArray[np.void]:
        parts = [p.samples()[0] for p in (self.first, self.second) if p is not None]
        return np.concatenate(parts) if parts else np.zeros(0, dtype=SAMPLE_DTYPE)

    @property
    def first(self) -> Probe | None:
        return self._first

    def _telemetry(self) -> None:
        probe = self.first
        if probe is None:
            return
        samples, receipt = probe.samples()
        device = self._hello()
        rate = measure.batch_rate_hz(receipt)
        wanted = device.control_rate_hz
        ok = abs(rate - wanted) <= RATE_TOLERANCE * wanted
        self._put(
            "rate",
            f"{rate:.1f} Hz over {receipt[-1] - receipt[0]:.1f} s" if len(receipt) else "none",
            bool(ok),
            f"{rate:.1f} Hz, not {wanted:g} Hz +/- {RATE_TOLERANCE:.0%}",
            bound=f"{wanted:g} Hz +/- {RATE_TOLERANCE:.0%}",
            rate_hz=rate,
        )
        missing = measure.missing_samples(samples["sample_index"].astype(np.int64))
        self._put(
            "complete",
            f"{missing} missing of {len(samples) + missing}",
            missing == 0,
            f"{missing} samples missing (gaps in the sample index)",
            missing=missing,
            received=len(samples),
        )
        spread = measure.arrival_spread(receipt, samples["device_time_s"].astype(float))
        ok = spread.p99_s <= JITTER_P99_S and spread.max_s <= JITTER_MAX_S
        self._put(
            "jitter",
            f"p99 {spread.p99_s * 1000:.0f} ms, max {spread.max_s * 1000:.0f} ms late",
            bool(ok),
            f"samples arrive up to {spread.max_s * 1000:.0f} ms late (p99 "
            f"{spread.p99_s * 1000:.0f} ms): the device's loop stalls or its stream lags",
            p99_ms=spread.p99_s * 1000,
            max_ms=spread.max_s * 1000,
        )
        everything = self._all_samples()
        torque = np.abs(everything["torque_command_nm"].astype(float))
        largest = float(torque.max()) if torque.size else 0.0
        limit = min(self.peak_nm, device.torque_limit_nm)
        self._put(
            "limit",
            f"largest |torque| {largest:.3f} Nm",
            largest <= limit + measure.ZERO_NM,
            f"torque reached {largest:.2f} Nm, above the {limit:g} Nm commanded "
            f"(device limit {device.torque_limit_nm:g} Nm)",
            bound=f"<= {limit:g} Nm (the largest peak commanded)",
            largest_nm=largest,
        )
        quality = measure.phase_quality(
            samples["phase_pct"].astype(float),
            np.stack([(samples["flags"] & 1) != 0, (samples["flags"] & 2) != 0], axis=1).reshape(
                -1, 2
            ),
        )
        low, high = LEGS_APART_PCT
        problems = []
        if min(quality.strikes) < 2:
            problems.append(
                f"heel strikes flagged {quality.strikes[0]} (right) and "
                f"{quality.strikes[1]} (left) times, fewer than 2 each"
            )
        elif not quality.worst_at_strike_pct <= PHASE_AT_STRIKE_PCT:
            problems.append(
                f"the phase at a heel strike is {quality.worst_at_strike_pct:.1f} %GC from 0"
            )
        if not low <= quality.legs_apart_pct <= high:
            problems.append(f"the legs are {quality.legs_apart_pct:.1f} %GC apart, not about 50")
        self._put(
            "phase",
            f"{quality.worst_at_strike_pct:.1f} %GC from 0 at heel strikes "
            f"({sum(quality.strikes)}); legs {quality.legs_apart_pct:.1f} %GC apart",
            not problems,
            "wrong phase: " + "; ".join(problems),
            worst_at_strike_pct=quality.worst_at_strike_pct,
            legs_apart_pct=quality.legs_apart_pct,
            strikes=sum(quality.strikes),
        )
        self._latency()

    def _latency(self) -> None:
        latencies = [r.latency_s for _, r in self.replies if r.latency_s is not None]
        unanswered = [what for what, r in self.replies if r.latency_s is None]
        if not latencies and not unanswered:
            return
        largest = max(latencies) if latencies else math.inf
        median = float(np.median(latencies)) if latencies else math.inf
        problems = []
        if unanswered:
            problems.append(f"no answer within 1 s to {', '.join(unanswered[:3])}")
        if largest > LATENCY_MAX_S:
            worst = max(
                (r.latency_s or 0.0, what) for what, r in self.replies if r.latency_s is not None
            )
            problems.append(f"{worst[1]} took {worst[0] * 1000:.0f} ms to be answered")
        self._put(
            "latency",
            f"median {median * 1000:.1f} ms, max {largest * 1000:.1f} ms ({len(self.replies)})",
            not problems,
            "; ".join(problems),
            median_ms=median * 1000,
            max_ms=largest * 1000,
            commands=len(self.replies),
        )


def _largest(values: Iterable[float]) -> float:
    return max((v for v in values if math.isfinite(v)), default=math.nan)


def _shape(device: DeviceHello) -> LobeShape:
    smoothing = Smoothing.C2 if device.smoothing == int(SmoothingCode.C2) else Smoothing.C1
    return LobeShape(
        device.extension_fall_pct, device.flexion_fall_pct, device.plateau_pct, smoothing
    )


_ITEMS: tuple[tuple[str, str, str], ...] = (
    ("auth", "authentication", "the key accepted; a wrong key and a wrong proof refused"),
    ("capabilities", "capabilities", "fit the protocol"),
    ("rate", "telemetry rate", "the control rate +/- 2 %"),
    ("complete", "telemetry complete", "0 missing"),
    (
        "jitter",
        "telemetry jitter",
        f"p99 <= {JITTER_P99_S * 1000:.0f} ms, max <= {JITTER_MAX_S * 1000:.0f} ms late",
    ),
    ("latency", "command latency", f"every ACK within {LATENCY_MAX_S * 1000:.0f} ms"),
    ("limit", "torque limit", "<= the largest peak commanded"),
    ("step_profile", "profile change", "<= the rate limit"),
    ("step_assist", "assistance on/off", "<= the rate limit"),
    (
        "safe_stop",
        "safe stop",
        f"zero within {FAULT_RAMP_MS} ms",
    ),
    (
        "watchdog",
        "heartbeat watchdog",
        f"zero within {HEARTBEAT_TIMEOUT_MS} + {FAULT_RAMP_MS} ms of the last heartbeat",
    ),
    ("invalid", "invalid profile", "every one refused (INVALID_PROFILE), nothing changes"),
    (
        "reconnect",
        "reconnection",
        f"within {RECONNECT_S:g} s, SAFE, torque 0 {FAULT_RAMP_MS} + "
        f"{NOTICE_DROP_S * 1000:.0f} ms after the drop",
    ),
    (
        "phase",
        "gait phase",
        f"0 +/- {PHASE_AT_STRIKE_PCT:g} %GC at heel strikes; legs "
        f"{LEGS_APART_PCT[0]:g}-{LEGS_APART_PCT[1]:g} %GC apart",
    ),
)
_NAMES = {key: (name, bound) for key, name, bound in _ITEMS}
