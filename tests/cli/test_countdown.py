"""The live panel's countdowns against the virtual clock: the phase's time left and the
session's, at every tick of a whole scripted session through a pause, a late answer (and its
grace period), a repeat and a lost link. Each expected figure is worked out by hand below."""

from __future__ import annotations

import io
import math
import re
from dataclasses import replace
from pathlib import Path

from rich.console import Console

from prefex_cli.answers import Answer
from prefex_cli.cli.live_display import LiveDisplay, clock_text
from prefex_cli.exo.device import LinkState
from prefex_cli.log.reader import read_session
from prefex_cli.protocol import ProtocolSpec, load_protocol
from prefex_cli.records.events import AnswerChanged, AnswerTaken, Phase, PhaseStart
from prefex_cli.records.telemetry import TelemetryBlock
from prefex_cli.session.comparison import LATE_ANSWER_GRACE_S, LATE_ANSWER_PROMPT
from prefex_cli.session.frontend import PhaseInfo, ScriptedKeys
from prefex_cli.session.jobs import run_session
from prefex_cli.session.session_settings import ParticipantKind
from tests.session.conftest import settings_for


class Watched(LiveDisplay):
    """The real display, its header read at every tick and every phase start (not drawn)."""

    def __init__(self) -> None:
        super().__init__(Console(file=io.StringIO(), width=120, color_system=None), "T1")
        self.ticks: list[tuple[float, bool, str]] = []
        self.starts: list[tuple[PhaseInfo, str]] = []
        self.prompts_seen: list[str | None] = []

    def _draw(self, force: bool = False) -> None:
        pass

    def tick(self, now_s: float, block: TelemetryBlock, link: LinkState) -> None:
        super().tick(now_s, block, link)
        self.ticks.append((now_s, self.paused_at_s is not None, self.header().plain))

    def phase_started(self, info: PhaseInfo) -> None:
        super().phase_started(info)
        self.starts.append((info, self.header().plain))
        self.prompts_seen.append(self.prompt_text)


def _session_left(header: str) -> str:
    match = re.search(r"session (\d+:\d\d) left", header)
    assert match, header
    return match.group(1)


def _phase_left(header: str) -> str:
    match = re.search(r"· (\d+:\d\d) left", header)
    assert match, header
    return match.group(1)


def _demo(path: Path) -> ProtocolSpec:
    return load_protocol(path)


def test_session_left_is_right_at_every_tick(tmp_path: Path, demo_protocol_path: Path) -> None:
    """Demo protocol: 4 comparisons of 5 + 2 + 5 + 2 = 14 s, 56 s planned.

    Comparison 1 0-14 (answered at 12.5). Comparison 2 from 14: P at 23 in trial B, P again at
    33 (10 s paused), so trial B ends 36 and the answer window is 36-38; B comes late at 41
    and the window stays open until 43. Comparison 3 from 43, R at 47 in trial A: walked again
    from 47, answered at 59.5. Comparison 4 61-75, answered at 73.5. The session ends at 75.
    """
    keys = ScriptedKeys(
        [(12.5, "a"), (23.0, "p"), (33.0, "p"), (41.0, "b"), (47.0, "r"), (59.5, "a"), (73.5, "b")]
    )
    display = Watched()
    out = tmp_path / "s.mcap"
    settings = settings_for(_demo(demo_protocol_path), out, ParticipantKind.INTERACTIVE)
    run_session(settings, display, keys)

    def expected(t: float, paused: bool) -> float:
        if paused:
            return 56 - 23  # stands still from the pause on
        if t <= 23:
            return 56 - t
        if t <= 38:
            return 66 - t  # 10 s later than planned
        if t <= 41:
            return 28  # waiting for the late answer: two comparisons of 14 s are left
        if t <= 47:
            return 71 - t  # the 2 s grace, then comparison 3 (its first attempt)
        return 75 - t  # comparison 3 again from 47

    assert len(display.ticks) > 140  # every 0.5 s of 75 s, and the pause's
    for t, paused, header in display.ticks:
        assert _session_left(header) == clock_text(expected(t, paused)), (t, header)
    assert any(paused and "session 0:33 left" in h for _, paused, h in display.ticks)
    # first frames: comparison 2's answer window (after the pause), the late answer's grace,
    # comparison 3's repeat
    answer_2 = [h for i, h in display.starts if (i.phase, i.comparison) == (Phase.ANSWER, 2)]
    assert [(_phase_left(h), _session_left(h)) for h in answer_2] == [("0:02", "0:30")] * 2
    repeat = next(h for info, h in display.starts if info.attempt == 1)
    assert _session_left(repeat) == "0:28" and "repeat 1" in repeat
    data = read_session(out)
    ends = max(e.time_ns for e in data.events)
    assert math.isclose((ends - data.events[0].time_ns) / 1e9, 75.0, abs_tol=0.6)


def test_a_late_answer_can_be_changed_during_its_grace_period(
    tmp_path: Path, demo_protocol_path: Path
) -> None:
    """Window 12-14 of comparison 1; A at 15 (late): the window opens for 2 s more, with its
    prompt, and B at 16 changes the answer; comparison 2 starts at 17."""
    demo = replace(_demo(demo_protocol_path), comparisons=2)
    keys = ScriptedKeys([(15.0, "a"), (16.0, "b"), (29.5, "a")])
    display = Watched()
    out = tmp_path / "s.mcap"
    run_session(settings_for(demo, out, ParticipantKind.INTERACTIVE), display, keys)
    data = read_session(out)
    assert [r.answer for r in data.learning] == [Answer.B, Answer.A]
    changed = [e.data for e in data.events if isinstance(e.data, AnswerChanged)]
    assert [c.comparison for c in changed] == [1]
    taken = next(e for e in data.events if isinstance(e.data, AnswerTaken))
    second = next(
        e for e in data.events if isinstance(e.data, PhaseStart) and e.data.comparison == 2
    )
    origin = data.events[0].time_ns
    assert (taken.time_ns - origin) / 1e9 == 15.0
    assert (second.time_ns - origin) / 1e9 == 15.0 + LATE_ANSWER_GRACE_S
    grace = [h for info, h in display.starts if info.prompt == LATE_ANSWER_PROMPT]
    assert len(grace) == 1 and _phase_left(grace[0]) == "0:02"
    assert LATE_ANSWER_PROMPT in display.prompts_seen


def test_an_answer_in_time_ends_the_window_at_its_end(
    tmp_path: Path, demo_protocol_path: Path
) -> None:
    """No grace for an answer in the window: comparison 2 starts at 14, as planned."""
    demo = replace(_demo(demo_protocol_path), comparisons=2)
    keys = ScriptedKeys([(12.5, "a"), (26.5, "a")])
    display = Watched()
    out = tmp_path / "s.mcap"
    run_session(settings_for(demo, out, ParticipantKind.INTERACTIVE), display, keys)
    data = read_session(out)
    second = next(
        e for e in data.events if isinstance(e.data, PhaseStart) and e.data.comparison == 2
    )
    assert (second.time_ns - data.events[0].time_ns) / 1e9 == 14.0
    assert LATE_ANSWER_PROMPT not in display.prompts_seen


def test_a_2_s_window_first_reads_0_02_even_after_a_late_tick() -> None:
    """The last tick came a step before the phase started: its first frame counts from the
    phase's start (it read 0:03 for validation's 2 s answer window)."""
    display = Watched()
    display.tick(9.95, TelemetryBlock.concat([]), LinkState.OK)
    info = PhaseInfo(Phase.ANSWER, "Validation 1 of 3", 1, 3, "off", 10.0, 12.0, after_s=14.0)
    display.phase_started(info)
    header = display.starts[-1][1]
    assert _phase_left(header) == "0:02" and _session_left(header) == "0:16"


def test_a_lost_link_stands_the_countdowns_still_and_the_repeat_counts_again() -> None:
    """Trial B of comparison 2 of 3 (21-26, 16 s after it); the link drops at 23, comes back
    at 40: paused meanwhile, then the comparison is walked again from 40."""
    display = Watched()
    trial_b = PhaseInfo(Phase.TRIAL_B, "Comparison 2 of 3", 2, 3, "#4", 21.0, 26.0, after_s=16.0)
    display.phase_started(trial_b)
    display.tick(23.0, TelemetryBlock.concat([]), LinkState.OK)
    assert _session_left(display.ticks[-1][2]) == "0:19"
    display.paused(True, 23.0)
    for t in (24.0, 30.0, 39.5):
        display.tick(t, TelemetryBlock.concat([]), LinkState.LOST)
        assert _session_left(display.ticks[-1][2]) == "0:19"
        assert _phase_left(display.ticks[-1][2]) == "0:03"
    display.paused(False, 40.0)
    again = PhaseInfo(Phase.TRIAL_A, "Comparison 2 of 3", 2, 3, "#4", 40.0, 45.0, 1, 23.0)
    display.phase_started(again)
    assert _session_left(display.starts[-1][1]) == "0:28"


def test_the_familiarization_walk_counts_in_the_session_s_time_left(
    tmp_path: Path, demo_protocol_path: Path
) -> None:
    """20 s of familiarization, then 4 comparisons of 14 s: 1:16 at the start; skipped (S) at
    5 s, the first comparison starts with 0:56."""
    keys = ScriptedKeys([(5.0, "s"), *((5.0 + 14 * k + 12.5, "a") for k in range(4))])
    display = Watched()
    settings = replace(
        settings_for(_demo(demo_protocol_path), tmp_path / "s.mcap", ParticipantKind.INTERACTIVE),
        familiarize=True,
    )
    run_session(settings, display, keys)
    first, header = display.starts[0]
    assert first.phase is Phase.FAMILIARIZATION and _session_left(header) == "1:16"
    walk = [(t, h) for t, _, h in display.ticks if "Familiarization" in h]
    assert all(_session_left(h) == clock_text(76 - t) for t, h in walk)
    comparison = next(h for info, h in display.starts if info.phase is Phase.TRIAL_A)
    assert _session_left(comparison) == "0:56"


def test_the_grace_prompt_stays_when_the_late_answer_is_changed() -> None:
    from prefex_cli.session.frontend import AnswerShown

    display = Watched()
    answer = PhaseInfo(Phase.ANSWER, "Comparison 1 of 2", 1, 2, "off", 12.0, 14.0, after_s=14.0)
    display.phase_started(replace(answer, prompt="Ask the participant: A or B?"))
    display.answer_taken(AnswerShown(1, (2, 3), "A"))  # late: the question goes
    assert display.prompt_text is None
    display.phase_started(replace(answer, starts_s=15.0, ends_s=17.0, prompt=LATE_ANSWER_PROMPT))
    display.answer_taken(AnswerShown(1, (2, 3), "B", changed_from="A"))
    assert display.prompt_text == LATE_ANSWER_PROMPT
