"""Foxglove live-view benchmark (issue 30): --foxglove costs the 500 Hz session nothing.

Real-time runs of the same session loop (tests/support/live_rig.py: the simulated
exoskeleton ticking on its RealTimeDriver at 500 Hz while the phase driver plays comparisons
of A 4 s / off 1 s / B 4 s / answer 1 s, pumping telemetry into a session file every 20 ms,
as ``prefex session --foxglove`` does), alternately without a live view and publishing every
message through Foxglove's SDK server to one connected viewer in its own process (a real
WebSocket client speaking Foxglove's protocol, subscribed to every channel before the session
clock starts, as the Foxglove app would be); alternating spreads the load of a shared machine
over both kinds, and each kind's figures pool its runs. Reported:

- controller tick lateness p50 / p99 / max of both runs (wall time a tick's command was
  computed minus its nominal time, as bench.performance.simulator and bench.performance.lsl measure
  it, the first 0.1 s left out: the driver catching up with the clock started with the exo); target:
  p99 within 0.2 ms of each other;
- what the viewer received against the file: per recorded channel, the same messages byte
  for byte and in order, none lost (target: identical);
- latency from a sample's measurement to its arrival at the viewer, for the per-sample
  telemetry channel /exo/telemetry (its host log time, the moment of measurement on the
  session's clock, to the viewer's time.time_ns() on receipt): median and p99 (target: median
  at most 20 ms); and the same for the 50-sample blocks, from their last sample.

    python -m bench.performance.foxglove            # 3 pairs of 40 s runs
    python -m bench.performance.foxglove --quick    # 1 pair of 10 s runs

Prints a table, then one line of JSON. The machine may be shared: lateness moves with its load.
"""

from __future__ import annotations

import argparse
import json
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import orjson

from prefex_cli.live.derived import DERIVED_CHANNELS
from prefex_cli.live.foxglove import FoxgloveLive
from prefex_cli.log.channels import CHANNELS, TELEMETRY_BLOCK_TOPIC, TELEMETRY_TOPIC
from tests.support.foxglove_viewer import Viewer, file_messages
from tests.support.live_rig import RigRun, run_rig

RECORDED = tuple(spec.topic for spec in CHANNELS)


def viewer_process(url: str, dump: str) -> None:
    """The viewer: subscribe to everything, receive until the server closes, dump it all."""
    viewer = Viewer(url).start()
    print("subscribed", flush=True)
    while not viewer.closed_by_server and viewer.error is None:
        time.sleep(0.05)
    received = {
        topic: [(m.log_time_ns, m.payload, m.arrived_ns) for m in messages]
        for topic, messages in viewer.received.items()
    }
    Path(dump).write_bytes(pickle.dumps(received))
    print(json.dumps({"messages": viewer.count(), "error": repr(viewer.error)}), flush=True)


def with_viewer(duration_s: float, folder: Path) -> tuple[RigRun, dict[str, Any], int]:
    dump = folder / "received.pickle"
    with FoxgloveLive("127.0.0.1", 0, extra_channels=DERIVED_CHANNELS) as live:
        process = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "bench.performance.foxglove",
                "--viewer",
                live.url,
                "--dump",
                str(dump),
            ],
            stdout=subprocess.PIPE,
            text=True,
        )
        assert process.stdout is not None
        if process.stdout.readline().strip() != "subscribed":
            raise SystemExit("the viewer did not subscribe")
        deadline = time.monotonic() + 60
        while not all(live.viewers(t) for t in live.topics):  # the server heard them all
            if time.monotonic() > deadline:
                raise SystemExit("the server did not hear the viewer's subscriptions")
            time.sleep(0.01)
        run = run_rig(duration_s, live, folder)
        sent = live.messages_sent
        if live.failure is not None:
            raise SystemExit(live.failure)
    process.communicate(timeout=120)
    return run, pickle.loads(dump.read_bytes()), sent


def lateness(runs: list[RigRun]) -> dict[str, Any]:
    steady = np.concatenate([run.steady_ms for run in runs])
    return {
        "ticks": sum(run.ticks for run in runs),
        "runs_p99_ms": [round(float(np.percentile(run.steady_ms, 99)), 3) for run in runs],
        "p50_ms": float(np.percentile(steady, 50)),
        "p99_ms": float(np.percentile(steady, 99)),
        "max_ms": float(steady.max()),
    }


def compare(runs: list[tuple[RigRun, dict[str, Any]]]) -> dict[str, Any]:
    """The viewer's messages against the file's, channel by channel; and the latencies."""
    identical, lost, extra, in_files = [], 0, 0, 0
    samples_ms: list[float] = []
    blocks = []
    for run, received in runs:
        recorded = file_messages(run.path)
        in_files += sum(len(v) for v in recorded.values())
        for topic in RECORDED:
            mine = [(t, p) for t, p, _ in received.get(topic, [])]
            theirs = recorded.get(topic, [])
            identical.append(mine == theirs)
            lost += max(0, len(theirs) - len(mine))
            extra += max(0, len(mine) - len(theirs))
        samples_ms += [(a - t) / 1e6 for t, _, a in received.get(TELEMETRY_TOPIC, [])]
        for _, payload, arrived in received.get(TELEMETRY_BLOCK_TOPIC, []):
            block = orjson.loads(payload)
            last_ns = round(block["time_s"][-1] * 1e9) + block["clock_offset_ns"]
            blocks.append((arrived - last_ns) / 1e6)
    samples = np.array(samples_ms)
    return {
        "channels_identical": int(sum(identical)),
        "channels": len(identical),
        "messages_in_file": in_files,
        "messages_lost": lost,
        "messages_extra": extra,
        "sample_latency_median_ms": float(np.median(samples)),
        "sample_latency_p99_ms": float(np.percentile(samples, 99)),
        "block_latency_median_ms": float(np.median(blocks)),
        "samples_received": int(samples.size),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="10 s per run instead of 60 s")
    parser.add_argument("--viewer", help=argparse.SUPPRESS)
    parser.add_argument("--dump", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.viewer:
        viewer_process(args.viewer, args.dump)
        return
    duration_s, pairs = (10.0, 1) if args.quick else (40.0, 3)
    folder = Path(tempfile.mkdtemp(prefix="bench-foxglove-"))
    plain_runs, live_runs, sent = [], [], 0
    for pair in range(pairs):
        plain_runs.append(run_rig(duration_s, None, folder / f"plain{pair}"))
        run, received, count = with_viewer(duration_s, folder / f"live{pair}")
        live_runs.append((run, received))
        sent += count
    plain = lateness(plain_runs)
    live = lateness([run for run, _ in live_runs])
    got = compare(live_runs)
    b, w = plain, live
    rows = [
        (
            f"ticks in {pairs} x {duration_s:.0f} s: without / with",
            f"{b['ticks']} / {w['ticks']}",
            "",
        ),
        ("tick lateness p50 (ms): without / with", f"{b['p50_ms']:.3f} / {w['p50_ms']:.3f}", ""),
        (
            "tick lateness p99 (ms): without / with",
            f"{b['p99_ms']:.3f} / {w['p99_ms']:.3f}",
            "within 0.2",
        ),
        ("tick lateness max (ms): without / with", f"{b['max_ms']:.3f} / {w['max_ms']:.3f}", ""),
        ("  p99 of each run (ms): without", " ".join(map(str, b["runs_p99_ms"])), ""),
        ("  p99 of each run (ms): with", " ".join(map(str, w["runs_p99_ms"])), ""),
        ("messages handed to the SDK (with derived)", f"{sent}", ""),
        (
            "recorded channels identical at the viewer",
            f"{got['channels_identical']} of {got['channels']}",
            "all",
        ),
        (
            "messages in the file / lost / extra",
            f"{got['messages_in_file']} / {got['messages_lost']} / {got['messages_extra']}",
            "- / 0 / 0",
        ),
        (
            "sample latency to the viewer, median / p99 (ms)",
            f"{got['sample_latency_median_ms']:.1f} / {got['sample_latency_p99_ms']:.1f}",
            "median <= 20",
        ),
        (
            "block latency (from its last sample), median (ms)",
            f"{got['block_latency_median_ms']:.1f}",
            "",
        ),
    ]
    width = max(len(r[0]) for r in rows)
    print(f"{'measure'.ljust(width)}  {'value':>22}  target")
    for name, value, target in rows:
        print(f"{name.ljust(width)}  {value:>22}  {target}")
    print(
        json.dumps(
            {
                "p99_lateness_ms": round(live["p99_ms"], 3),
                "p99_lateness_ms_without": round(plain["p99_ms"], 3),
                "p99_difference_ms": round(live["p99_ms"] - plain["p99_ms"], 3),
                "channels_identical": got["channels_identical"],
                "channels": got["channels"],
                "messages_lost": got["messages_lost"],
                "sample_latency_median_ms": round(got["sample_latency_median_ms"], 2),
                "sample_latency_p99_ms": round(got["sample_latency_p99_ms"], 2),
            }
        )
    )


if __name__ == "__main__":
    main()
