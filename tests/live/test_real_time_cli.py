"""``prefex session --foxglove`` in a real process on the real clock, watched by real viewers
over loopback: one from the start that leaves halfway, one that connects mid-session, one that
never reads. Each receives exactly the file's messages, in order, while it is connected."""

from __future__ import annotations

import json
import queue
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

from prefex_cli.live.derived import PROFILE_TOPIC, STATUS_TOPIC, STRIDE_TOPICS
from prefex_cli.log.channels import CHANNELS, EVENTS_TOPIC, LEARNING_TOPIC, TELEMETRY_TOPIC
from tests.live.helpers import DEMO, contiguous_tail, file_messages
from tests.support.foxglove_viewer import Viewer
from tests.support.link_harness import wait_for

PREFEX = [sys.executable, "-m", "prefex_cli"]
RECORDED = {spec.topic for spec in CHANNELS}
ADDRESS = re.compile(r"Foxglove live view: (ws://127\.0\.0\.1:\d+) ")


def short_protocol(folder: Path) -> Path:
    """The demo protocol cut to 2 comparisons of 1.5 s trials: about 9 s on the real clock."""
    demo = DEMO.read_text(encoding="utf-8")
    short = (
        demo.replace("comparisons: 4 ", "comparisons: 2 ")
        .replace("trial_s: 5.0", "trial_s: 1.5")
        .replace("gap_s: 2.0", "gap_s: 0.5")
        .replace("answer_s: 2.0", "answer_s: 1.0")
    )
    assert "answer_s: 1.0" in short and "comparisons: 2 " in short
    path = folder / "short.yaml"
    path.write_text(short, encoding="utf-8")
    return path


def lines_of(process: subprocess.Popen[str]) -> queue.Queue[str]:
    lines: queue.Queue[str] = queue.Queue()

    def pump() -> None:
        assert process.stdout is not None
        for line in process.stdout:
            lines.put(line)

    threading.Thread(target=pump, daemon=True).start()
    return lines


def address(lines: queue.Queue[str], timeout_s: float = 60.0) -> str:
    deadline = time.monotonic() + timeout_s
    seen = []
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=0.5)
        except queue.Empty:
            continue
        seen.append(line)
        if match := ADDRESS.search(line):
            return match.group(1)
    raise AssertionError(f"no address printed within {timeout_s} s: {seen!r}")


def contiguous_run(seen: list[tuple[int, bytes]], recorded: list[tuple[int, bytes]]) -> bool:
    """``seen`` is a run of consecutive messages of ``recorded``: none lost in between."""
    if not seen or seen[0] not in recorded:
        return False
    start = recorded.index(seen[0])
    return recorded[start : start + len(seen)] == seen


def test_real_time_session_viewers_join_leave_and_stall(tmp_path: Path) -> None:
    out = tmp_path / "s.mcap"
    process = subprocess.Popen(
        [
            *PREFEX,
            "session",
            "--protocol",
            str(short_protocol(tmp_path)),
            "--participant",
            "sim:linear",
            "--seed",
            "4",
            "--out",
            str(out),
            "--foxglove=0",
        ],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        lines = lines_of(process)
        url = address(lines)
        first = Viewer(url).start()  # from the start, everything; leaves halfway
        stalled = Viewer(url, topics=[TELEMETRY_TOPIC, "/exo/telemetry_block"], read=False)
        stalled.start()
        wait_for(lambda: first.count(TELEMETRY_TOPIC) >= 25, 60.0, step_s=0.02)
        late = Viewer(url, topics=[TELEMETRY_TOPIC, EVENTS_TOPIC, LEARNING_TOPIC]).start()
        late_joined = first.count(TELEMETRY_TOPIC)
        wait_for(lambda: first.count(TELEMETRY_TOPIC) >= late_joined + 50, 60.0, step_s=0.02)
        first.close()
        left_at = first.count(TELEMETRY_TOPIC)
        process.wait(timeout=120)
        wait_for(lambda: late.closed_by_server or late.error is not None, 30.0, step_s=0.02)
        stderr = process.stderr.read() if process.stderr else ""
    finally:
        process.kill()
    assert process.returncode == 0, stderr
    recorded = file_messages(out)
    # the first viewer: a run of the file's messages on every channel, none lost while it watched
    assert first.error is None
    assert {TELEMETRY_TOPIC, "/exo/telemetry_block", EVENTS_TOPIC, "/mocap/frames"} <= set(
        first.received
    )
    for topic in first.received.keys() & RECORDED:  # no metadata or answer yet when it left
        assert contiguous_run(first.messages(topic), recorded[topic]), topic
    assert left_at < len(recorded[TELEMETRY_TOPIC]) - 50  # it left well before the end
    # the late viewer: from when it connected to the session's end, exactly the file's
    assert late.error is None
    for topic in (TELEMETRY_TOPIC, EVENTS_TOPIC, LEARNING_TOPIC):
        assert contiguous_tail(late.messages(topic), recorded[topic]), topic
    assert late.count(TELEMETRY_TOPIC) < len(recorded[TELEMETRY_TOPIC])  # it did join late
    assert json.loads(late.messages(EVENTS_TOPIC)[-1][1])["kind"] == "session_end"
    assert len(late.messages(LEARNING_TOPIC)) == 2  # both answers came after it joined
    # the stalled viewer read nothing, and the session ran to its end regardless
    assert stalled.count() <= 1
    ends = [json.loads(p) for _, p in recorded[EVENTS_TOPIC] if b"session_end" in p]
    assert ends and ends[-1]["data"]["completed"] is True
    # the derived channels reached the first viewer while it watched
    assert first.count(PROFILE_TOPIC) and first.count(STATUS_TOPIC)
    assert first.count(STRIDE_TOPICS["right"]) and first.count(STRIDE_TOPICS["left"])
    stalled.close()
