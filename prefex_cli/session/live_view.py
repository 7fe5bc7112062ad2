"""``--foxglove``: opening the live view for a job, and the observer that feeds its derived
channels beside the display.

The session file's writer hands every message it writes to the live sink (log/sink.py), so
the viewer gets the file's channels as they are written; the derived live channels
(live/derived.py) hear the events and telemetry as a phase-driver Publisher and the phase,
its countdown and pauses through :class:`LiveObserver`, which passes every call on to the
display unchanged.
"""

from __future__ import annotations

from ..exo.device import LinkState
from ..live.derived import DERIVED_CHANNELS, LiveChannels
from ..live.foxglove import FAST_BACKLOG, REAL_TIME_BACKLOG, FoxgloveLive
from ..records.telemetry import TelemetryBlock
from .frontend import AnswerShown, LearningShown, PhaseInfo, SessionObserver
from .session_settings import SessionSettings

#: Where the layout for the experimenter is, in the repository.
LAYOUT_PATH = "foxglove/prefex-layout.json"


def open_live(settings: SessionSettings, observer: SessionObserver) -> FoxgloveLive | None:
    """The Foxglove server of ``--foxglove`` (None without), its address told on the screen."""
    if settings.foxglove is None:
        return None
    address = settings.foxglove
    live = FoxgloveLive(
        address.host,
        address.port,
        backlog=FAST_BACKLOG if settings.fast else REAL_TIME_BACKLOG,
        extra_channels=DERIVED_CHANNELS,
    )
    observer.notice(
        f"Foxglove live view: {live.url} (Foxglove app: Open connection, Foxglove WebSocket; "
        f"layout {LAYOUT_PATH})"
    )
    return live


class LiveObserver:
    """The display's observer, with the phase, countdown ticks and pauses also told to the
    derived live channels."""

    def __init__(self, display: SessionObserver, channels: LiveChannels) -> None:
        self.display = display
        self.channels = channels
        self._now_s = 0.0

    def phase_started(self, info: PhaseInfo) -> None:
        self.display.phase_started(info)
        self._now_s = info.starts_s
        self.channels.phase(
            title=info.title,
            phase=str(info.phase),
            comparison=info.comparison,
            total=info.total,
            attempt=info.attempt,
            profile=info.profile_label,
            starts_s=info.starts_s,
            ends_s=info.ends_s,
            after_s=info.after_s,
            prompt=info.prompt,
        )

    def tick(self, now_s: float, block: TelemetryBlock, link: LinkState) -> None:
        self.display.tick(now_s, block, link)
        self._now_s = now_s
        self.channels.tick(now_s)

    def paused(self, paused: bool, now_s: float) -> None:
        self.display.paused(paused, now_s)
        self._now_s = now_s
        self.channels.paused(paused, now_s)

    def prompt(self, text: str) -> None:
        self.display.prompt(text)
        self.channels.prompt(text, self._now_s)

    def answer_taken(self, shown: AnswerShown) -> None:
        self.display.answer_taken(shown)

    def learning_updated(self, shown: LearningShown) -> None:
        self.display.learning_updated(shown)

    def notice(self, text: str) -> None:
        self.display.notice(text)
