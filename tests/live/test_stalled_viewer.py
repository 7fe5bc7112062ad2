"""A viewer that subscribes and then never reads changes nothing in a real-time session: the
500 Hz controller ticks as late as without a live view, and the file is whole."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from prefex_cli.live.derived import DERIVED_CHANNELS
from prefex_cli.live.foxglove import FoxgloveLive
from prefex_cli.log.channels import TELEMETRY_BLOCK_TOPIC, TELEMETRY_TOPIC
from prefex_cli.log.reader import read_session
from tests.live.helpers import file_messages, wait_subscribed
from tests.support.foxglove_viewer import Viewer
from tests.support.live_rig import run_rig

RUN_S = 2.0
#: Tick lateness on a shared machine moves with the others' work (the suite runs 3 workers on 2
#: cores): the median of the best runs must agree within MEDIAN_MS, their p99 within P99_MS. A
#: viewer that held up the session's thread would cost a tick tens of ms;
#: bench/performance/foxglove.py measures the difference finely (0.045 ms at p99).
MEDIAN_MS = 1.0
P99_MS = 5.0


def test_a_stalled_viewer_costs_the_controller_nothing(tmp_path: Path) -> None:
    plain, watched = [], []
    for turn in range(2):  # alternate, so a burst of load on the machine hits both kinds
        plain.append(run_rig(RUN_S, None, tmp_path / f"p{turn}"))
        # a queue of 16 messages: the stalled viewer overflows it, the SDK drops its oldest
        with FoxgloveLive("127.0.0.1", 0, backlog=16, extra_channels=DERIVED_CHANNELS) as live:
            stalled = Viewer(live.url, read=False).start()
            wait_subscribed(live, {TELEMETRY_TOPIC: 1, TELEMETRY_BLOCK_TOPIC: 1})
            watched.append(run_rig(RUN_S, live, tmp_path / f"w{turn}"))
            assert live.failure is None
            sent = live.messages_sent
        stalled.close()
        assert stalled.count() <= 1 and sent > 100

    def best(runs: list, q: float) -> float:
        return min(float(np.percentile(run.steady_ms, q)) for run in runs)

    assert best(watched, 50) <= best(plain, 50) + MEDIAN_MS
    assert best(watched, 99) <= best(plain, 99) + P99_MS
    for run in watched:  # every tick ran and the file holds them all
        assert abs(run.ticks - 500 * RUN_S) <= 25  # 50 ms: start and stop on a busy machine
        session = read_session(run.path)
        assert len(session.telemetry) >= run.ticks - 25
        assert len(file_messages(run.path)[TELEMETRY_TOPIC]) >= 25 * RUN_S - 2
