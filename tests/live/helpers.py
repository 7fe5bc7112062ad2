"""What the live tests share."""

from __future__ import annotations

from pathlib import Path

from prefex_cli.live.foxglove import FoxgloveLive
from prefex_cli.protocol import ProtocolSpec, load_protocol
from tests.support.foxglove_viewer import Viewer, file_messages
from tests.support.link_harness import wait_for

__all__ = ["DEMO", "contiguous_tail", "demo", "file_messages", "wait_all", "wait_subscribed"]

DEMO = Path(__file__).resolve().parents[2] / "prefex_cli" / "protocols" / "demo.yaml"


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
