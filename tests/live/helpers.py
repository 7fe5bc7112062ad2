"""What the live tests share: a session file's messages per topic, in the order written."""

from __future__ import annotations

from pathlib import Path

from mcap.reader import make_reader

from prefex_cli.live.foxglove import FoxgloveLive
from prefex_cli.protocol import ProtocolSpec, load_protocol
from tests.support.foxglove_viewer import Viewer
from tests.support.link_harness import wait_for

DEMO = Path(__file__).resolve().parents[2] / "prefex_cli" / "protocols" / "demo.yaml"


def file_messages(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    """topic -> [(log_time_ns, payload)] in the order the writer wrote them."""
    found: dict[str, list[tuple[int, bytes]]] = {}
    with open(path, "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            found.setdefault(channel.topic, []).append((message.log_time, message.data))
    return found


def demo() -> ProtocolSpec:
    return load_protocol(DEMO)


def contiguous_tail(seen: list[tuple[int, bytes]], recorded: list[tuple[int, bytes]]) -> bool:
    """``seen`` is a run of ``recorded`` that starts somewhere and goes on to its end."""
    if not seen:
        return False
    start = len(recorded) - len(seen)
    return start >= 0 and recorded[start:] == seen


def wait_subscribed(live: FoxgloveLive, viewers: dict[str, int]) -> None:
    """Until the server has heard each topic's subscriptions (the protocol confirms none)."""
    wait_for(
        lambda: all(live.viewers(t) >= n for t, n in viewers.items()),
        30.0,
        step_s=0.01,
        what=lambda: {t: live.viewers(t) for t in viewers},
    )


def wait_all(
    viewer: Viewer, recorded: dict[str, list[tuple[int, bytes]]], topics: set[str]
) -> None:
    wait_for(
        lambda: all(viewer.count(t) >= len(recorded.get(t, [])) for t in topics),
        60.0,
        step_s=0.02,
        what=lambda: {t: (viewer.count(t), len(recorded.get(t, []))) for t in topics},
    )
