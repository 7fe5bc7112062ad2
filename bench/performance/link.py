"""Link benchmark: 500 Hz telemetry from the reference server to NetworkExo over loopback.

The server (the simulated device, assisting with a profile) runs in its own process, forked
from this one so both share one RealClock: a sample's device time and its receipt time on the
host are on the same machine clock, and latency = receipt - sample time needs no offset
estimate (the estimate's error is reported beside it). The host reads telemetry every 100 ms
as a session does. Targets (issue 6): median <= 20 ms, p99 <= 50 ms, no sample lost.

    python -m bench.performance.link            # 10 minutes
    python -m bench.performance.link --quick    # 20 s

Prints a table, then one line of JSON.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import signal
import threading

import numpy as np

from prefex_cli.clock import RealClock
from prefex_cli.exo.link.client import NetworkExo
from prefex_cli.exo.server.server import DeviceServer, ServerConfig
from prefex_cli.profiles import TorqueProfile
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.session.device_spec import device_spec

KEY = bytes(range(32))
PROFILE = TorqueProfile((7.0, 12.0, 15.0, 7.0, 58.0, 15.0), id=1)


def _serve(clock: RealClock, port_out: multiprocessing.connection.Connection) -> None:
    server = DeviceServer(device_spec(ProtocolSpec()), KEY, ServerConfig(), clock=clock).start()
    port_out.send(server.port)
    signal.sigwait([signal.SIGTERM])
    server.stop()


class _Receipts:
    """Per-sample latency (s) and the sample indices, from the client's link thread."""

    def __init__(self) -> None:
        self.latency_s: list[np.ndarray] = []
        self.indices: list[np.ndarray] = []
        self.lock = threading.Lock()

    def __call__(self, samples: np.ndarray, receipt_s: float) -> None:
        with self.lock:
            self.latency_s.append(receipt_s - samples["device_time_s"])
            self.indices.append(samples["sample_index"].astype(np.int64))


def run(duration_s: float) -> dict[str, float | int]:
    clock = RealClock()
    context = multiprocessing.get_context("fork")
    receive_end, send_end = context.Pipe(duplex=False)
    signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGTERM])  # inherited: sigwait in child
    process = context.Process(target=_serve, args=(clock, send_end), daemon=True)
    process.start()
    signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGTERM])
    port = receive_end.recv()
    receipts = _Receipts()
    exo = NetworkExo(
        f"tcp://127.0.0.1:{port}",
        KEY,
        device_spec(ProtocolSpec()),
        clock,
        telemetry_listener=receipts,
    )
    read = 0
    try:
        exo.set_profile(PROFILE)
        exo.set_assistance(True)
        start = clock.now_s()
        next_read = start
        while clock.now_s() - start < duration_s:
            next_read += 0.1
            clock.sleep_until(next_read)
            read += len(exo.read_telemetry())
        offset_error_s = exo.clock_offset_s  # the true offset is 0: one clock
        lost = exo.lost_samples
    finally:
        exo.close()
        if process.pid is not None:
            os.kill(process.pid, signal.SIGTERM)
        process.join(timeout=5)
    latency_ms = np.concatenate(receipts.latency_s) * 1000.0
    indices = np.concatenate(receipts.indices)
    gaps = int(np.sum(np.clip(np.diff(indices) - 1, 0, None)))
    return {
        "duration_s": round(duration_s, 1),
        "samples": len(indices),
        "samples_read": read,
        "lost_samples": max(lost, gaps),
        "latency_median_ms": round(float(np.median(latency_ms)), 3),
        "latency_p90_ms": round(float(np.percentile(latency_ms, 90)), 3),
        "latency_p99_ms": round(float(np.percentile(latency_ms, 99)), 3),
        "latency_max_ms": round(float(latency_ms.max()), 3),
        "clock_offset_error_ms": round(abs(offset_error_s) * 1000.0, 4),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="20 s instead of 10 minutes")
    parser.add_argument("--duration", type=float, default=None, help="seconds (overrides)")
    args = parser.parse_args()
    duration_s = args.duration or (20.0 if args.quick else 600.0)
    figures = run(duration_s)
    rows = [
        ("duration", f"{figures['duration_s']} s", ""),
        ("samples received (500 Hz)", f"{figures['samples']}", ""),
        ("samples lost", f"{figures['lost_samples']}", "target 0"),
        ("latency median", f"{figures['latency_median_ms']:.2f} ms", "target <= 20 ms"),
        ("latency p90", f"{figures['latency_p90_ms']:.2f} ms", ""),
        ("latency p99", f"{figures['latency_p99_ms']:.2f} ms", "target <= 50 ms"),
        ("latency max", f"{figures['latency_max_ms']:.2f} ms", ""),
        ("clock offset estimate error", f"{figures['clock_offset_error_ms']:.3f} ms", ""),
    ]
    print(
        "link: reference server (own process) -> NetworkExo over 127.0.0.1; latency = host "
        "receipt - device sample time, one machine clock"
    )
    for name, value, note in rows:
        print(f"  {name:<30} {value:>12}  {note}")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
