"""Running one timed phase: deadlines on the clock, telemetry to the log, keys, pause, link loss.

Every phase (familiarization, trial A, gap, trial B, the answer, a rest) is run by
:meth:`PhaseDriver.run`: it sleeps on the clock in short steps until the phase's deadline,
moving the device's telemetry and the motion capture into the session file and the display
at every step. Deadlines are absolute clock times, so the phase lasts its duration however
long each step's work takes. A pause stops the session clock: the deadline moves by the
paused time.

Keys: every key pressed is acted on or answered with one line on the display, never dropped.
Keys that arrive after one that ends the phase (R) wait for the next phase, so a P pressed
right after R pauses the repeated comparison.
"""

from __future__ import annotations

import enum
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Protocol

from ..clock import Clock
from ..errors import LinkLost, SessionAborted
from ..exo.device import Acquisition, Exoskeleton, LinkState
from ..failpoints import failpoint
from ..log.writer import SessionWriter
from ..records.events import (
    DeviceLink,
    EventData,
    LinkRestored,
    LinkTakenOver,
    Pause,
    Phase,
    PhaseEnd,
    PhaseOutcome,
    PhaseStart,
    Reason,
    Resume,
)
from ..records.events import LinkLost as LinkLostEvent
from ..records.telemetry import MocapBlock, TelemetryBlock
from .frontend import (
    ANSWER_KEYS,
    GRADE_KEY_WORDS,
    GRADE_KEYS,
    Key,
    OperatorInput,
    PhaseInfo,
    SessionObserver,
    key_help,
)

#: Step of the phase loop: the display refresh and the key/link polling period.
REAL_STEP_S = 0.05
#: The step with a live viewer attached (--foxglove): a sample reaches it within a step.
LIVE_STEP_S = 0.02
VIRTUAL_STEP_S = 0.5
#: How long the host waits for a lost link to come back before it gives up (Q aborts sooner).
LINK_WAIT_S = 600.0
#: Phases a comparison can be repeated from (R).
_REPEATABLE = frozenset({Phase.TRIAL_A, Phase.GAP, Phase.TRIAL_B, Phase.ANSWER})


class KeyAction(enum.StrEnum):
    PAUSE = "pause"
    REPEAT = "repeat"


class Publisher(Protocol):
    """Hears what the session file records, right after the writer (lsl/publisher.py). Called
    on the session's thread: it must return at once, never wait on a consumer or the network."""

    def event(self, data: EventData, time_ns: int, device_time_s: float | None) -> None: ...

    def telemetry(self, block: TelemetryBlock, clock_offset_ns: int) -> None: ...


@dataclass
class PhaseResult:
    outcome: PhaseOutcome
    telemetry: TelemetryBlock


class PhaseDriver:
    """Owns the session's time line: the clock, the device, the log, the display, the keys."""

    def __init__(
        self,
        clock: Clock,
        exo: Exoskeleton,
        writer: SessionWriter,
        observer: SessionObserver,
        keys: OperatorInput,
        mocap: Acquisition | None = None,
        publishers: Sequence[Publisher] = (),
        step_s: float | None = None,
    ) -> None:
        self.clock = clock
        self.exo = exo
        self.writer = writer
        self.observer = observer
        self.keys = keys
        self.mocap = mocap
        self.publishers = tuple(publishers)
        if step_s is None:
            step_s = VIRTUAL_STEP_S if clock.is_virtual else REAL_STEP_S
        self.step_s = step_s
        self._pending: deque[str] = deque()

    # -- time and the log ---------------------------------------------------------------------

    @property
    def origin_ns(self) -> int:
        return self.clock.origin_ns

    def time_ns(self) -> int:
        """Host log time now: the clock's origin plus its seconds."""
        return self.clock.origin_ns + round(self.clock.now_s() * 1e9)

    def event(self, data: EventData) -> None:
        time_ns, device_s = self.time_ns(), self.device_time_s()
        self.writer.event(data, time_ns, device_s)
        for publisher in self.publishers:
            publisher.event(data, time_ns, device_s)

    def device_time_s(self) -> float:
        return self.clock.now_s() + self._clock_offset_s()

    def _clock_offset_s(self) -> float:
        """Device time minus host session time: estimated by a networked device, 0 for the
        simulator (which runs on the session clock)."""
        return float(getattr(self.exo, "clock_offset_s", 0.0))

    def pump(self) -> TelemetryBlock:
        """Move what the device and the motion capture produced into the log and the display."""
        block = self.exo.read_telemetry()
        offset_ns = self.clock.origin_ns - round(self._clock_offset_s() * 1e9)
        if len(block):
            self.writer.telemetry(block, offset_ns)
            for publisher in self.publishers:
                publisher.telemetry(block, offset_ns)
        if self.mocap is not None:
            frames: MocapBlock = self.mocap.read_frames()
            if len(frames):
                self.writer.mocap(frames, self.clock.origin_ns)
        # A networked device also reports finer link events (connected, telemetry gaps,
        # device restarted, ...): they go into the log as they are.
        for link_event in getattr(self.exo, "drain_events", list)():
            self.event(DeviceLink(link_event.kind, link_event.message))
        self.observer.tick(self.clock.now_s(), block, self.exo.link_state())
        return block

    # -- phases -------------------------------------------------------------------------------

    def run(
        self,
        info: PhaseInfo,
        duration_s: float,
        assist: bool,
        profile_id: int | None,
        on_key: Callable[[str], bool] | None = None,
        until: Callable[[], bool] | None = None,
        stop_early: Callable[[], bool] | None = None,
        prompt: str | None = None,
        late: tuple[float, str] | None = None,
    ) -> PhaseResult:
        """Run a phase for ``duration_s`` of session time from now (longer if ``until`` is not
        yet true, shorter once ``stop_early`` is true); ``info`` gets its start and end times.

        ``on_key`` sees every key but Q, P and R and returns False for keys it does not accept
        (the display then says why). ``prompt`` is shown for the length of the phase.
        ``late`` = (grace_s, prompt): when ``until`` comes true only after the phase's end
        (a late answer), the phase goes on for grace_s more, that prompt on the screen, so
        the key can still be changed.
        """
        now = self.clock.now_s()
        info = replace(info, starts_s=now, ends_s=now + duration_s, prompt=prompt)
        self.observer.phase_started(info)
        start = PhaseStart(info.phase, info.comparison, profile_id, info.attempt)
        self.event(start)
        failpoint(f"phase:{info.phase}:{info.comparison}")
        halfway: float | None = (info.starts_s + info.ends_s) / 2
        blocks: list[TelemetryBlock] = []
        outcome = PhaseOutcome.COMPLETED
        waited = False  # the phase ran past its end waiting for ``until``
        if not self.command(lambda: self.exo.set_assistance(assist)):
            outcome = PhaseOutcome.LINK_LOST
        while outcome is PhaseOutcome.COMPLETED:
            now = self.clock.now_s()
            if now >= info.ends_s and (until is None or until()):
                break
            waited = waited or now >= info.ends_s
            if now >= info.ends_s and self._no_more_input():
                raise SessionAborted("waiting for a key, but the scripted keys ran out")
            if stop_early is not None and stop_early():
                break
            if halfway is not None and now >= halfway:
                failpoint(f"mid:{info.phase}:{info.comparison}")
                halfway = None
            ahead = now + self.step_s
            self.clock.sleep_until(min(info.ends_s, ahead) if now < info.ends_s else ahead)
            blocks.append(self.pump())
            if self.exo.link_state() is not LinkState.OK:
                self._ride_out_link_loss()
                outcome = PhaseOutcome.LINK_LOST
                break
            action = self._keys(info, on_key)
            if action is KeyAction.REPEAT:
                outcome = PhaseOutcome.REPEAT
            elif action is KeyAction.PAUSE:
                info = info.moved(self._pause(info, assist))
                self.observer.phase_started(info)
            if waited and late is not None and until is not None and until():
                waited, (grace_s, late_prompt) = False, late
                now = self.clock.now_s()  # the grace counts from here, on the screen too
                info = replace(info, starts_s=now, ends_s=now + grace_s, prompt=late_prompt)
                self.observer.phase_started(info)  # the same phase, its end moved
        end = PhaseEnd(info.phase, info.comparison, profile_id, info.attempt, outcome)
        self.event(end)
        return PhaseResult(outcome, TelemetryBlock.concat(blocks))

    def command(self, send: Callable[[], None]) -> bool:
        """Send a command to the device; False if the link dropped (ridden out, re-armed)."""
        try:
            send()
        except LinkLost:
            self._ride_out_link_loss()
            return False
        return True

    # -- keys ---------------------------------------------------------------------------------

    def _incoming(self) -> deque[str]:
        """Keys left over from the previous phase first, then the ones pressed since."""
        self._pending.extend(self.keys.poll(self.clock.now_s()))
        return self._pending

    def _keys(self, info: PhaseInfo, on_key: Callable[[str], bool] | None) -> KeyAction | None:
        """Act on the keys in order; stop at one that pauses or ends the phase (the rest wait)."""
        keys = self._incoming()
        while keys:
            raw = keys.popleft()
            key = raw.lower()
            if key == Key.QUIT:
                raise SessionAborted("aborted by the experimenter (Q)")
            if key == Key.PAUSE:
                return KeyAction.PAUSE
            if key == Key.REPEAT and info.phase in _REPEATABLE:
                return KeyAction.REPEAT
            if on_key is None or not on_key(key):
                self.observer.notice(refusal(raw, info))
        return None

    def _no_more_input(self) -> bool:
        """On the virtual clock nobody can press a key once a script has run out."""
        return (
            self.clock.is_virtual
            and not self._pending
            and bool(getattr(self.keys, "exhausted", False))
        )

    def _pause(self, info: PhaseInfo, assist: bool) -> float:
        """Assistance off, session clock stopped until P is pressed again; returns paused s."""
        self.command(lambda: self.exo.set_assistance(False))
        started = self.clock.now_s()
        self.event(Pause(Reason.KEY, info.phase, info.comparison))
        self.observer.paused(True, started)
        self.observer.prompt("Paused: assistance off. Press P to continue, Q to quit.")
        while not self._resumed_by_key():
            self.clock.sleep_until(self.clock.now_s() + self.step_s)
            self.pump()
            if not self._pending and self._no_more_input():
                raise SessionAborted("paused, but the scripted keys ran out")
        paused_s = self.clock.now_s() - started
        self.event(Resume(round(paused_s, 3)))
        self.observer.paused(False, self.clock.now_s())
        if assist:
            self.command(lambda: self.exo.set_assistance(True))
        return paused_s

    def _resumed_by_key(self) -> bool:
        keys = self._incoming()
        while keys:
            raw = keys.popleft()
            key = raw.lower()
            if key == Key.QUIT:
                raise SessionAborted("aborted by the experimenter (Q) while paused")
            if key == Key.PAUSE:
                return True
            self.observer.notice(f"Paused: key {_shown(raw)} not acted on; P continues, Q quits")
        return False

    # -- the link -----------------------------------------------------------------------------

    def _ride_out_link_loss(self) -> None:
        """The device dropped off: it ramps to zero by itself; wait for it, then re-arm."""
        self.event(LinkLostEvent(str(self.exo.link_state())))
        self.event(Pause(Reason.LINK_LOST))
        self.observer.paused(True, self.clock.now_s())
        self.observer.prompt(
            "Link to the exoskeleton lost: session paused, assistance off on the device. "
            "Waiting for it to come back (Q to quit)."
        )
        self.writer.flush()
        started = self.clock.now_s()
        wall_started = time.monotonic()
        while True:
            while self.exo.link_state() in (LinkState.LOST, LinkState.TAKEN_OVER):
                if self.exo.link_state() is LinkState.TAKEN_OVER:
                    self._yield_to_other_host()
                    continue
                if time.monotonic() - wall_started > LINK_WAIT_S:
                    raise SessionAborted(
                        f"the exoskeleton did not come back within {LINK_WAIT_S:g} s"
                    )
                self.clock.sleep_until(self.clock.now_s() + self.step_s)
                if self.clock.is_virtual:
                    time.sleep(0.01)  # a real device reconnects in wall time
                self._keys_while_down()
            try:
                self.exo.rearm()
                self.exo.set_assistance(False)
                break
            except LinkLost:
                continue  # dropped again while re-arming: keep waiting
        self.pump()
        down_s = round(self.clock.now_s() - started, 3)
        self.event(LinkRestored("re-armed", down_s))
        self.event(Resume(down_s))
        self.observer.paused(False, self.clock.now_s())
        self.observer.notice("Link back: the device is re-armed; repeating this comparison.")

    def _yield_to_other_host(self) -> None:
        """Another host took the device over: never fight it; P reconnects, Q quits."""
        other = getattr(self.exo, "taken_over_by", None) or "unknown"
        self.event(LinkTakenOver(other))
        self.observer.prompt(
            f"Another host ({other}) took over the exoskeleton: session paused. Stop that "
            "host, then press P to reconnect, or Q to quit."
        )
        self.writer.flush()
        while True:
            self.clock.sleep_until(self.clock.now_s() + self.step_s)
            self.pump()
            keys = self._incoming()
            while keys:
                raw = keys.popleft()
                if raw.lower() == Key.QUIT:
                    raise SessionAborted("aborted by the experimenter (Q): another host took over")
                if raw.lower() == Key.PAUSE:
                    getattr(self.exo, "reconnect", lambda: None)()
                    return
                self.observer.notice(f"Key {_shown(raw)} not acted on; P reconnects, Q quits")

    def _keys_while_down(self) -> None:
        keys = self._incoming()
        while keys:
            raw = keys.popleft()
            if raw.lower() == Key.QUIT:
                raise SessionAborted("aborted by the experimenter (Q) while the link was down")
            self.observer.notice(f"Link down: key {_shown(raw)} not acted on; Q quits")


def refusal(raw: str, info: PhaseInfo) -> str:
    """The one line that answers a key the phase does not take (a graded session's keys
    1 to 5 in place of A, B and =)."""
    key = raw.lower()
    if key in (GRADE_KEYS if info.graded else ANSWER_KEYS):
        return (
            f"Key {_shown(raw)}: answers are taken in the Answer phase, after trial B "
            f"(now: {info.words})"
        )
    if info.graded and key in ANSWER_KEYS:
        return f"Key {_shown(raw)}: this session takes graded answers, keys {GRADE_KEY_WORDS}"
    if key == Key.SKIP:
        return "Key S skips the familiarization walk only"
    if key == Key.REPEAT:
        return f"Key R repeats a comparison; there is none to repeat during {info.words}"
    return f"Key {_shown(raw)} does nothing; keys: {key_help(info.graded)}"


def _shown(raw: str) -> str:
    if raw.isprintable() and raw.strip():
        return raw.upper() if raw.isalpha() else repr(raw)
    return f"code {ord(raw[:1] or ' ')}"
