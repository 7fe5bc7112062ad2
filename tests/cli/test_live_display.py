"""The live panel as each call leaves it: a phase's header and its prompt come in one frame
(a rich Console writing to memory, as it writes to the terminal)."""

from __future__ import annotations

import io

from rich.console import Console

from prefex_cli.cli.live_display import PANEL_WIDTH, LiveDisplay
from prefex_cli.records.events import Phase
from prefex_cli.records.features import FEATURE_NAMES
from prefex_cli.session.comparison import ANSWER_PROMPT
from prefex_cli.session.frontend import LearningShown, PhaseInfo

PAUSE_PROMPT = "Paused: assistance off. Press P to continue, Q to quit."


def _display() -> LiveDisplay:
    return LiveDisplay(Console(file=io.StringIO(), width=100, color_system=None), "P1")


def _shown(display: LiveDisplay) -> str:
    """The panel as the display draws it now (each call below draws it at once)."""
    with display.console.capture() as capture:
        display.console.print(display.render())
    return capture.get()


def _answer(prompt: str | None) -> PhaseInfo:
    return PhaseInfo(Phase.ANSWER, "Comparison 1 of 2", 1, 2, "off", 10.0, 15.0, prompt=prompt)


def test_the_answer_phase_s_first_frame_already_asks_the_question() -> None:
    display = _display()
    display.phase_started(_answer(ANSWER_PROMPT))  # one call, one frame: header and question
    assert "Comparison 1 of 2 · Answer" in _shown(display)
    assert ANSWER_PROMPT in _shown(display)


def test_after_a_pause_the_phase_s_own_prompt_comes_back_and_a_new_phase_drops_it() -> None:
    display = _display()
    info = _answer(ANSWER_PROMPT)
    display.phase_started(info)
    display.paused(True, 11.0)
    display.prompt(PAUSE_PROMPT)
    assert PAUSE_PROMPT in _shown(display) and ANSWER_PROMPT not in _shown(display)
    display.paused(False, 13.0)
    display.phase_started(info.moved(2.0))
    assert ANSWER_PROMPT in _shown(display) and PAUSE_PROMPT not in _shown(display)
    display.phase_started(PhaseInfo(Phase.TRIAL_A, "Comparison 2 of 2", 2, 2, "#3", 17.0, 37.0))
    assert "Comparison 2 of 2 · Trial A" in _shown(display)
    assert ANSWER_PROMPT not in _shown(display)


def test_a_sensor_s_noise_about_zero_reads_plus_zero_not_minus_zero() -> None:
    display = _display()
    display.torque.extend([1.0, -0.04])  # what a sensor reads with the assistance off
    display.angle.extend([-0.03])
    shown = _shown(display)
    assert "+0.0 Nm" in shown and "+0.0 deg" in shown
    assert "-0.0" not in shown
    display.torque.append(-0.06)  # -0.1 is a reading, not noise about zero
    assert "-0.1 Nm" in _shown(display)


def _box_widths(shown: str) -> set[int]:
    return {len(line) for line in shown.splitlines() if line}


def test_the_panel_keeps_its_width_when_the_weights_appear() -> None:
    """Fixed at PANEL_WIDTH on a wide terminal (it grew and shrank with its longest line)."""
    display = LiveDisplay(Console(file=io.StringIO(), width=150, color_system=None), "P1")
    display.phase_started(_answer(ANSWER_PROMPT))
    first = _shown(display)
    weights = dict(zip(FEATURE_NAMES, (0.4, 0.35, 0.47, -0.54, -0.36, -0.28), strict=True))
    top = [(12, 0.48), (15, 0.09), (16, 0.09)]
    display.learning_updated(LearningShown(1, weights, top, 12, p_best_preferred=0.48))
    later = _shown(display)
    assert "preferred #12 (highest expected reward, its P(best) 48%); most likely best:" in later
    assert _box_widths(first) == _box_widths(later) == {PANEL_WIDTH}


def test_on_a_narrow_terminal_the_panel_is_the_terminal_s_width() -> None:
    display = LiveDisplay(Console(file=io.StringIO(), width=72, color_system=None), "P1")
    display.phase_started(_answer(ANSWER_PROMPT))
    assert _box_widths(_shown(display)) == {72}


def test_the_frame_left_on_the_screen_at_the_end_shows_no_keys() -> None:
    """The keys line says what works now; once the session ended, nothing does."""
    display = _display()
    with display:
        display.phase_started(_answer(ANSWER_PROMPT))
        assert "Keys: A, B, = (about equal), R repeat, P pause, Q stop" in _shown(display)
    assert "Keys:" not in _shown(display)
    assert "Comparison 1 of 2 · Answer" in _shown(display)


def test_a_long_prompt_wraps_inside_the_panel_of_prefex_s_soft_wrapping_console() -> None:
    """prefex's console soft-wraps (cli/common.py); inside the panel a long line must wrap at
    the border, not lose its end there (the takeover prompt lost 'press P to reconnect')."""
    prompt = (
        "Another host (127.0.0.1:51132 'second') took over the exoskeleton: session paused. "
        "Stop that host, then press P to reconnect, or Q to quit."
    )
    for width in (80, 110, 250):
        console = Console(file=io.StringIO(), width=width, color_system=None, soft_wrap=True)
        display = LiveDisplay(console, "P1")
        display.phase_started(_answer(None))
        display.prompt(prompt)
        shown = _shown(display)
        assert prompt in " ".join(shown.replace("│", " ").split()), width
        assert _box_widths(shown) == {min(width, PANEL_WIDTH)}


def test_before_the_first_heel_strike_the_gait_phase_reads_dashes_not_nan() -> None:
    display = _display()
    assert "gait phase    -- %GC   link:" in _shown(display) and "nan" not in _shown(display)
    display.phase_pct = 37.14
    assert "gait phase  37.1 %GC   link:" in _shown(display)
