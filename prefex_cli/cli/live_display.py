"""The live session display: what the experimenter watches while the person walks.

A rich Live panel, redrawn about ten times a second. Its first line says, in the paper's words,
where the session is and what is on: the comparison, the phase (Trial A, Off, Trial B, Answer),
its time left (mm:ss), the profile or "assistance off", and the time left for the whole session;
while paused it says PAUSED and every countdown stands still. Below: sparklines of the last
seconds of torque and hip angle, the gait-phase estimate, the link, what is expected now (the
phase's prompt, gone when the phase ends), the answer as taken, the learned weights with the
preferred profile and the profiles most likely to be the best, one-off notices (also gone with
their phase), and the keys that work now (none in the last frame, left on the screen when
the session ends). The panel's width is fixed (PANEL_WIDTH, or the terminal's if narrower).
"""

from __future__ import annotations

import math
import time
from collections import deque

import numpy as np
from rich.console import Console, Group, RenderableType
from rich.live import Live
from rich.panel import Panel
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table
from rich.text import Text

from ..exo.device import LinkState
from ..records.events import Phase
from ..records.telemetry import TelemetryBlock
from ..session.frontend import (
    GRADE_KEY_WORDS,
    AnswerShown,
    LearningShown,
    NullObserver,
    PhaseInfo,
)

_BARS = "▁▂▃▄▅▆▇█"
_HISTORY = 240  # points kept for the sparklines (about 4.8 s at 50 points per second)
_NOTICES = 3
#: The panel's width on a wide terminal (the terminal's own width on a narrower one): wide
#: enough for the learning line with two-digit profile ids, and fixed, so the box does not grow
#: when the first weights appear and shrink when the lines get shorter.
PANEL_WIDTH = 108
_ASSISTED = (Phase.FAMILIARIZATION, Phase.TRIAL_A, Phase.TRIAL_B)


def sparkline(values: np.ndarray, low: float, high: float) -> str:
    if values.size == 0:
        return ""
    scaled = np.clip((values - low) / max(high - low, 1e-9), 0.0, 1.0)
    # a sample a device could not measure (NaN) is a gap, never a crash of the screen
    return "".join(" " if v != v else _BARS[round(v * (len(_BARS) - 1))] for v in scaled)


def clock_text(seconds: float) -> str:
    """mm:ss, rounded up (a countdown shows 0:00 only when the time is up)."""
    whole = max(0, math.ceil(seconds - 1e-9))
    return f"{whole // 60}:{whole % 60:02d}"


def keys_line(info: PhaseInfo | None, paused: bool) -> str:
    """The keys that work now, and only those."""
    if paused:
        return "Keys: P continue, Q stop"
    if info is None:
        return ""
    if info.phase is Phase.FAMILIARIZATION:
        return "Keys: S skip the walk, P pause, Q stop"
    if info.phase is Phase.ANSWER and info.graded:
        return f"Keys: {GRADE_KEY_WORDS}, R repeat, P pause, Q stop"
    if info.phase is Phase.ANSWER:
        return "Keys: A, B, = (about equal), R repeat, P pause, Q stop"
    return "Keys: R repeat, P pause, Q stop (answers are taken after trial B)"


def _phase(pct: float) -> str:
    """The estimated gait phase, or ``--`` before the leg's first heel strike (NaN)."""
    return "   --" if math.isnan(pct) else f"{pct:5.1f}"


class LiveDisplay:
    """A SessionObserver that draws on the terminal."""

    def __init__(self, console: Console, subject: str, width: int = 60) -> None:
        self.console = console
        self.subject = subject
        self.width = width
        self.info: PhaseInfo | None = None
        self.now_s = 0.0
        self.paused_at_s: float | None = None
        self.link = LinkState.OK
        self.torque: deque[float] = deque(maxlen=_HISTORY)
        self.angle: deque[float] = deque(maxlen=_HISTORY)
        self.phase_pct = float("nan")
        self.prompt_text: str | None = None
        self.answer: AnswerShown | None = None
        self.learning: LearningShown | None = None
        self.notices: deque[str] = deque(maxlen=_NOTICES)
        self._live = Live(console=console, auto_refresh=False, transient=False)
        self._last_draw = 0.0
        self._sample_count = 0
        self._started = False
        self._ended = False

    def __enter__(self) -> LiveDisplay:
        return self  # the panel appears with the first phase, not before the device is open

    def __exit__(self, *exc: object) -> None:
        if self._started:
            self._ended = True  # the last frame stays on the screen: no key works any more
            self._draw(force=True)
            self._live.__exit__(None, None, None)

    # -- SessionObserver ----------------------------------------------------------------------

    def phase_started(self, info: PhaseInfo) -> None:
        same_phase = self.info is not None and (
            (self.info.phase, self.info.comparison, self.info.attempt)
            == (info.phase, info.comparison, info.attempt)
        )
        # the phase's own prompt comes in the same frame as its header (re-shown after a pause)
        self.prompt_text = info.prompt
        # the phase starts now: its first frame counts from its start, not from the last tick
        # (which could be a step earlier: a 2 s window read 0:03)
        self.now_s = max(self.now_s, info.starts_s)
        if not same_phase:  # a new phase: what belonged to the last one goes
            self.notices.clear()
            if self.answer is not None and self.answer.comparison != info.comparison:
                self.answer = None
        self.info = info
        self._draw(force=True)

    def tick(self, now_s: float, block: TelemetryBlock, link: LinkState) -> None:
        self.now_s = now_s
        self.link = link
        if len(block):
            step = 20  # 25 points per second at 500 Hz: the sparkline spans about 2.4 s
            start = (-self._sample_count) % step
            self.torque.extend(block.torque_measured_nm[start::step, 0].tolist())
            self.angle.extend(block.hip_angle_deg[start::step, 0].tolist())
            self._sample_count += len(block)
            self.phase_pct = float(block.phase_pct[-1, 0])
        self._draw()

    def paused(self, paused: bool, now_s: float) -> None:
        self.now_s = now_s
        self.paused_at_s = now_s if paused else None
        if not paused:
            self.prompt_text = None
        self._draw(force=True)

    def prompt(self, text: str) -> None:
        self.prompt_text = text
        self._draw(force=True)

    def answer_taken(self, shown: AnswerShown) -> None:
        if shown.changed_from is None:
            self.prompt_text = None  # answered: the question goes (a grace prompt stays)
        self.answer = shown
        self._draw(force=True)

    def learning_updated(self, shown: LearningShown) -> None:
        self.learning = shown
        self._draw(force=True)

    def notice(self, text: str) -> None:
        if self.info is None:  # before the first phase (e.g. waiting for a recorder): a line
            self.console.print(text, markup=False)
            return
        self.notices.append(text)
        self._draw(force=True)

    # -- drawing ------------------------------------------------------------------------------

    def _draw(self, force: bool = False) -> None:
        if self.info is None:
            return
        if not self._started:
            self._live.__enter__()
            self._started = True
        wall = time.monotonic()
        if not force and wall - self._last_draw < 0.1:
            return
        self._last_draw = wall
        self._live.update(self.render(), refresh=True)

    def header(self) -> Text:
        """The first line: where the session is, what is on, how long is left."""
        info = self.info
        if info is None:
            return Text("")
        now = self.now_s if self.paused_at_s is None else self.paused_at_s
        head = Text()
        if info.phase is not Phase.FAMILIARIZATION:
            head.append(info.title, "bold")
            head.append(" · ")
        head.append(info.words, "bold cyan")
        if self.paused_at_s is not None:
            head.append(" · ")
            head.append("PAUSED", "bold reverse yellow")
        head.append(f" · {clock_text(info.ends_s - now)} left")
        head.append(" · ")
        if info.phase in _ASSISTED and self.paused_at_s is None:
            head.append(f"profile {info.profile_label} on", "magenta")
        else:
            head.append("assistance off", "magenta")
        if info.attempt:
            head.append(f" · repeat {info.attempt}", "yellow")
        session_left = info.session_left_s(now)
        if session_left is not None:
            head.append(f" · session {clock_text(session_left)} left")
        return head

    def render(self) -> Panel:
        parts: list[RenderableType] = []
        info = self.info
        if info is not None:
            now = self.now_s if self.paused_at_s is None else self.paused_at_s
            duration = max(info.ends_s - info.starts_s, 1e-9)
            done = min(1.0, max(0.0, (now - info.starts_s) / duration))
            filled = round(self.width * done)
            bar = Text("━" * filled + "╺" + "─" * (self.width - filled), style="cyan")
            parts += [self.header(), bar]
        parts += self._signals()
        if self.prompt_text is not None:
            parts.append(wrapped(self.prompt_text, "bold"))
        if self.answer is not None:
            changed = (
                f" (changed from {self.answer.changed_from})" if self.answer.changed_from else ""
            )
            label = self.answer.label or f"comparison {self.answer.comparison}"
            text = f"Answer for {label}: {self.answer.answer}{changed}"
            parts.append(wrapped(text, "bold green"))
        if self.learning is not None:
            parts.append(learning_table(self.learning))
        parts += [wrapped(note, "yellow") for note in self.notices]
        if not self._ended:
            parts.append(wrapped(keys_line(info, self.paused_at_s is not None), "dim"))
        return Panel(
            Group(*parts),
            title=f"prefex - subject {self.subject}",
            width=min(self.console.width, PANEL_WIDTH),
        )

    def _signals(self) -> list[RenderableType]:
        torque, angle = np.array(self.torque), np.array(self.angle)
        link_style = "green" if self.link is LinkState.OK else "bold red"
        return [
            Text(
                f"torque (right) {sparkline(torque[-self.width :], -10, 10)} "
                f"{_signed(torque[-1] if torque.size else 0.0)} Nm"
            ),
            Text(
                f"hip angle      {sparkline(angle[-self.width :], -25, 35)} "
                f"{_signed(angle[-1] if angle.size else 0.0)} deg"
            ),
            Text.assemble(
                f"gait phase {_phase(self.phase_pct)} %GC   link: ", (str(self.link), link_style)
            ),
        ]


def wrapped(text: str, style: str = "") -> Text:
    """A line of the panel that wraps at the panel's width. prefex's console soft-wraps (its
    printed lines are never cut), which inside a panel would crop a long prompt or notice at
    the border instead: "Stop that host, then press P to reconnect" lost its last words."""
    return Text(text, style=style, no_wrap=False, overflow="fold")


def _signed(value: float) -> str:
    """``+5.1f``, without the "-0.0" of a sensor's noise about zero (-0.0 + 0.0 is +0.0)."""
    return f"{round(float(value), 1) + 0.0:+5.1f}"


def learning_table(shown: LearningShown) -> Group:
    """Weights in two rows (extension, flexion), then what the session would end with and the
    profiles most likely to be the best, as lines of their own (they wrap at the panel's width,
    not the table's): compact, so the panel fits a small terminal."""
    table = Table(
        title=f"weights after comparison {shown.comparison}",
        box=None,
        pad_edge=False,
        title_justify="left",
    )
    for column in ("", "peak torque", "peak time", "rise time"):
        table.add_column(column, justify="right" if column else "left")
    weights = list(shown.weights.values())
    table.add_row("extension", *(f"{w:+.2f}" for w in weights[:3]))
    table.add_row("flexion", *(f"{w:+.2f}" for w in weights[3:]))
    top = ", ".join(f"#{i} {p:.0%}" for i, p in list(shown.top)[:3])
    own = "" if shown.p_best_preferred is None else f", its P(best) {shown.p_best_preferred:.0%}"
    lines: list[RenderableType] = [
        table,
        wrapped(
            f"preferred #{shown.preferred_id} ({preferred_because(shown.model)}{own}); "
            f"most likely best: {top}"
        ),
    ]
    if shown.misfit is not None:
        lines.append(wrapped(f"Warning: {shown.misfit}", "bold red"))
    if shown.stop_reason is not None:
        lines.append(wrapped(f"Stopping here: {shown.stop_reason}", "bold"))
    return Group(*lines)


def preferred_because(model: str) -> str:
    """Why the preferred profile is the one: the linear model's highest expected reward, the
    other models' lowest expected regret."""
    return "highest expected reward" if model == "linear" else "lowest expected regret"


class FastProgress(NullObserver):
    """A progress bar over the comparisons of a session on the virtual clock."""

    def __init__(self, console: Console, subject: str) -> None:
        self._progress = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=console,
            transient=True,
            disable=not console.is_terminal,  # piped or scripted: no bar, no blank line
        )
        self._subject = subject
        self._task = self._progress.add_task(f"{subject}: starting", total=None)
        self._done: set[tuple[int, int]] = set()
        self._started = False

    def __enter__(self) -> FastProgress:
        self._progress.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self._progress.__exit__(None, None, None)

    def notice(self, text: str) -> None:
        if not self._started:  # before the first phase (where the live view is): a line
            self._progress.console.print(text, markup=False)

    def phase_started(self, info: PhaseInfo) -> None:
        self._started = True
        description = f"{self._subject}: {info.title}"
        self._progress.update(self._task, total=info.total or None, description=description)
        if info.phase is Phase.ANSWER and (info.comparison, info.attempt) not in self._done:
            self._done.add((info.comparison, info.attempt))
            self._progress.update(self._task, completed=len({c for c, _ in self._done}))
