"""LSL benchmark (issue 16): publishing costs the 500 Hz session nothing.

Two real-time runs of the same session loop, one after the other: the simulated exoskeleton
ticking on its RealTimeDriver at 500 Hz while the phase driver (session/phases.py) plays
comparisons of A 20 s / off 5 s / B 20 s / answer 5 s, pumping telemetry into a session file
every 50 ms. The second run also publishes every event and block through LslPublisher, with
three consumers in their own processes (connected before the session clock starts, as
``--lsl`` waits for its recorder): a recorder that pulls everything (its counts show
whether anything was lost), a slow one (one chunk of at most 10 samples a second: it falls
behind and liblsl drops its oldest samples), and a stalled one (connected, never pulls) that
is killed halfway (a lost inlet). Reported: tick lateness p50 / p99 / max of both runs (target
p99 <= 2 ms with LSL, as bench.performance.simulator measures it), the time each publish call takes
on the session's thread (with the ticking thread running, most of it is the GIL handed to that
thread while liblsl copies: the same calls alone are measured first), and what the recorder
received.

    python -m bench.performance.lsl            # 60 s per run
    python -m bench.performance.lsl --quick    # 10 s per run

Prints a table, then one line of JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from prefex_cli.clock import RealClock
from prefex_cli.exo.sim.simulated import RealTimeDriver, SimulatedExo
from prefex_cli.log.writer import SessionWriter
from prefex_cli.lsl.clock_map import measure_mapping
from prefex_cli.lsl.outlets import LslStreams, StreamsSpec
from prefex_cli.lsl.publisher import LslPublisher
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.records.events import EventData, Phase, PhaseStart, SessionEnd, SessionStart
from prefex_cli.records.session import SessionKind, SessionMetadata
from prefex_cli.records.telemetry import TelemetryBlock
from prefex_cli.session.device_spec import device_spec
from prefex_cli.session.frontend import NoInput, NullObserver
from prefex_cli.session.phases import PhaseDriver, Publisher
from tests.support.live_rig import play

PHASES: tuple[tuple[Phase, float, bool], ...] = (
    (Phase.TRIAL_A, 20.0, True),
    (Phase.GAP, 5.0, False),
    (Phase.TRIAL_B, 20.0, True),
    (Phase.ANSWER, 5.0, False),
)


class TimedPublisher:
    """Times each call of the publisher it wraps (the cost on the session's thread)."""

    def __init__(self, inner: LslPublisher) -> None:
        self.inner = inner
        self.telemetry_s: list[float] = []
        self.event_s: list[float] = []

    def event(self, data: EventData, time_ns: int, device_time_s: float | None) -> None:
        started = time.perf_counter()
        self.inner.event(data, time_ns, device_time_s)
        self.event_s.append(time.perf_counter() - started)

    def telemetry(self, block: TelemetryBlock, clock_offset_ns: int) -> None:
        started = time.perf_counter()
        self.inner.telemetry(block, clock_offset_ns)
        self.telemetry_s.append(time.perf_counter() - started)


def run(duration_s: float, subject: str | None) -> dict[str, Any]:
    """One real-time run; with ``subject``, publishing to the consumers (lsl_run)."""
    streams = timed = None
    publishers: list[Publisher] = []
    if subject is not None:  # outlets and consumers first: the session clock starts after
        spec = StreamsSpec(subject, "sim", "s.mcap", "session", "bench", None, 500.0, "bench")
        streams = LslStreams(spec)
        consumers = start_consumers(subject)
        wait_connected(streams)
    exo = SimulatedExo(device_spec(ProtocolSpec()), RealClock(), seed=2)
    folder = Path(tempfile.mkdtemp(prefix="bench-lsl-"))
    origin_ns = exo.clock.origin_ns
    metadata = SessionMetadata(SessionKind.SESSION, "B1", origin_ns=origin_ns)
    writer = SessionWriter.create(folder / "s.mcap", metadata)
    if streams is not None:
        mapping = measure_mapping(exo.clock.now_s, streams.local_clock)
        timed = TimedPublisher(LslPublisher(streams, mapping, origin_ns))
        publishers.append(timed)
    driver = PhaseDriver(exo.clock, exo, writer, NullObserver(), NoInput(), None, publishers)
    with RealTimeDriver(exo) as ticking:
        if subject is not None:  # a lost inlet: the stalled consumer dies halfway
            stall = consumers["stall"].pid
            killer = threading.Timer(duration_s / 2, lambda: os.kill(stall, signal.SIGKILL))
            killer.start()
        driver.event(SessionStart("session", "B1"))
        play(driver, duration_s, PHASES, exo.info.name)
        driver.event(SessionEnd(True))
        driver.pump()
    writer.close()
    lateness_ms = 1e3 * ticking.lateness_s()
    figures: dict[str, Any] = {
        "ticks": int(ticking.ticks),
        "p50_ms": float(np.percentile(lateness_ms, 50)),
        "p99_ms": float(np.percentile(lateness_ms, 99)),
        "max_ms": float(lateness_ms.max()),
        "max_at_s": float(np.argmax(lateness_ms) / 500.0),
        "over_2ms": int(np.sum(lateness_ms > 2.0)),
    }
    if streams is not None and timed is not None:
        streams.close()
        killer.join()
        figures.update(publish_figures(timed, consumers))
    return figures


def publish_alone(blocks: int = 2000) -> dict[str, float]:
    """The publisher's own cost, without the ticking thread to hand the GIL to: a 25-sample
    block and an event, pushed to outlets with no consumer."""
    spec = StreamsSpec(
        f"alone{uuid.uuid4().hex[:8]}", "sim", "a.mcap", "session", "b", None, 500.0, "b"
    )
    streams = LslStreams(spec)
    exo = SimulatedExo(device_spec(ProtocolSpec()), RealClock(), seed=4)
    exo.advance_to(blocks * 0.05)
    block = exo.read_telemetry()
    publisher = LslPublisher(streams, measure_mapping(exo.clock.now_s, streams.local_clock), 0)
    block_s, event_s = [], []
    for k in range(blocks):
        part = block.slice(25 * k, 25 * k + 25)
        started = time.perf_counter()
        publisher.telemetry(part, 0)
        block_s.append(time.perf_counter() - started)
        started = time.perf_counter()
        publisher.event(PhaseStart(Phase.TRIAL_A, k), k, None)
        event_s.append(time.perf_counter() - started)
    streams.close()
    return {
        "alone_block_p50_us": float(np.percentile(1e6 * np.array(block_s), 50)),
        "alone_block_p99_us": float(np.percentile(1e6 * np.array(block_s), 99)),
        "alone_event_p50_us": float(np.percentile(1e6 * np.array(event_s), 50)),
    }


def start_consumers(subject: str) -> dict[str, subprocess.Popen[str]]:
    return {
        mode: subprocess.Popen(
            [sys.executable, "-m", "bench.performance.lsl", "--consumer", subject, "--mode", mode],
            stdout=subprocess.PIPE,
            text=True,
        )
        for mode in ("recorder", "slow", "stall")
    }


def wait_connected(streams: LslStreams, timeout_s: float = 120.0) -> None:
    """Until the three consumers are connected to both streams (liblsl counts none, so: until
    one is, then a moment for the others, which connect at the same pace)."""
    deadline = time.monotonic() + timeout_s
    while not streams.recorder_connected():
        if time.monotonic() > deadline:
            raise SystemExit("the consumers did not connect")
        time.sleep(0.05)
    time.sleep(2.0)


def publish_figures(
    timed: TimedPublisher, consumers: dict[str, subprocess.Popen[str]]
) -> dict[str, Any]:
    received = _last_json(consumers["recorder"])
    slow = _last_json(consumers["slow"])
    consumers["stall"].wait(timeout=60)
    block_us = 1e6 * np.array(timed.telemetry_s)
    event_us = 1e6 * np.array(timed.event_s)
    return {
        "publish_block_p50_us": float(np.percentile(block_us, 50)),
        "publish_block_p99_us": float(np.percentile(block_us, 99)),
        "publish_block_max_us": float(block_us.max()),
        "publish_event_p50_us": float(np.percentile(event_us, 50)),
        "samples_sent": timed.inner.samples_sent,
        "markers_sent": timed.inner.markers_sent,
        "recorder_samples": received["samples"],
        "recorder_markers": received["markers"],
        "recorder_gaps": received["gaps"],
        "slow_samples": slow["samples"],
    }


def _last_json(process: subprocess.Popen[str]) -> dict[str, Any]:
    output = process.communicate(timeout=120)[0]
    return dict(json.loads(output.strip().splitlines()[-1]))


def consume(subject: str, mode: str) -> None:
    """A consumer process: connect to both streams, then pull as ``mode`` says until the
    streams are gone; print {samples, markers, gaps} as JSON."""
    from pylsl.util import LostError

    from tests.support.lsl_inlets import connect

    telemetry = connect(f"prefex:{subject}:sim:telemetry", 120)
    markers = connect(f"prefex:{subject}:sim:markers", 120)
    stamps: list[float] = []
    count_markers = 0
    try:
        while True:
            if mode == "stall":
                time.sleep(1.0)
                continue
            most = 10 if mode == "slow" else 1024
            _, got = telemetry.pull_chunk(timeout=0.2, max_samples=most)
            stamps += got
            count_markers += len(markers.pull_chunk(timeout=0.0)[1])
            if mode == "slow":
                time.sleep(1.0)
    except LostError:
        pass
    gaps = int(np.sum(np.diff(stamps) > 0.003)) if len(stamps) > 1 else 0
    print(json.dumps({"samples": len(stamps), "markers": count_markers, "gaps": gaps}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="10 s per run instead of 60 s")
    parser.add_argument("--consumer", help=argparse.SUPPRESS)
    parser.add_argument("--mode", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.consumer:
        consume(args.consumer, args.mode)
        return
    duration_s = 10.0 if args.quick else 60.0
    alone = publish_alone()
    baseline = run(duration_s, None)
    with_lsl = run(duration_s, f"bench{uuid.uuid4().hex[:8]}")
    b, w = baseline, with_lsl
    rows = [
        (f"ticks in {duration_s:.0f} s: without / with LSL", f"{b['ticks']} / {w['ticks']}", ""),
        ("tick lateness p50 (ms): without / with", f"{b['p50_ms']:.3f} / {w['p50_ms']:.3f}", ""),
        (
            "tick lateness p99 (ms): without / with",
            f"{b['p99_ms']:.3f} / {w['p99_ms']:.3f}",
            "<= 2 with",
        ),
        ("tick lateness max (ms): without / with", f"{b['max_ms']:.3f} / {w['max_ms']:.3f}", ""),
        (
            "  ... at session time (s): without / with",
            f"{b['max_at_s']:.1f} / {w['max_at_s']:.1f}",
            "",
        ),
        ("ticks later than 2 ms: without / with", f"{b['over_2ms']} / {w['over_2ms']}", ""),
        (
            "publish a 50 ms block, p50 / p99 / max (us)",
            f"{w['publish_block_p50_us']:.0f} / {w['publish_block_p99_us']:.0f} / "
            f"{w['publish_block_max_us']:.0f}",
            "",
        ),
        ("publish an event, p50 (us)", f"{w['publish_event_p50_us']:.0f}", ""),
        (
            "the same alone (no ticking thread): block p50 / p99, event p50 (us)",
            f"{alone['alone_block_p50_us']:.0f} / {alone['alone_block_p99_us']:.0f}, "
            f"{alone['alone_event_p50_us']:.0f}",
            "",
        ),
        ("samples / markers sent", f"{w['samples_sent']} / {w['markers_sent']}", ""),
        (
            "recorder received samples / markers / gaps",
            f"{w['recorder_samples']} / {w['recorder_markers']} / {w['recorder_gaps']}",
            "all / all / 0",
        ),
        ("slow consumer received samples", f"{w['slow_samples']}", "(falls behind)"),
    ]
    width = max(len(r[0]) for r in rows)
    print(f"{'measure'.ljust(width)}  {'value':>24}  target")
    for name, value, target in rows:
        print(f"{name.ljust(width)}  {value:>24}  {target}")
    print(
        json.dumps(
            {
                "p99_lateness_ms": round(with_lsl["p99_ms"], 3),
                "p99_lateness_ms_without_lsl": round(baseline["p99_ms"], 3),
                "publish_block_p99_us": round(with_lsl["publish_block_p99_us"], 1),
                "publish_block_alone_p50_us": round(alone["alone_block_p50_us"], 1),
                "recorder_lost_samples": with_lsl["samples_sent"] - with_lsl["recorder_samples"],
                "recorder_lost_markers": with_lsl["markers_sent"] - with_lsl["recorder_markers"],
            }
        )
    )


if __name__ == "__main__":
    main()
