"""Flood benchmark: honest handshakes and a live session while clients without the key flood.

Three processes on loopback, so none steals another's interpreter lock: the reference server
(the device, tests/support/device_process.py), the flood (tests/support/flood.py: ``--silent``
connections that never send and ``--slowloris`` ones that send a byte a second, each reopened
as soon as the device sheds it), and this one, the honest host. The flood test in
tests/exo/test_preauth.py runs the same three. It measures (issue 17's targets):

1. ``--tries`` honest handshakes under the flood, each from connect() to the device's verified
   AUTH: at least 19 of 20 within 1 s.
2. A live session (NetworkExo assisting with a profile) for ``--duration`` s under the flood,
   and for comparison the same without it: the largest gap between heartbeats as the device
   received them never reaches the 300 ms watchdog.

    python -m bench.performance.flood            # 60 s session under flood, 20 s quiet
    python -m bench.performance.flood --quick    # 10 s and 5 s

Prints a table, then one line of JSON.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Any

from prefex_cli.clock import RealClock
from prefex_cli.exo.link.client import NetworkExo
from prefex_cli.profiles import TorqueProfile
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.session.device_spec import device_spec
from tests.support.device_process import DeviceProcess
from tests.support.flood import FloodProcess

KEY = bytes(range(32))
PROFILE = TorqueProfile((7.0, 12.0, 15.0, 7.0, 58.0, 15.0), id=1)
HANDSHAKE_TARGET_S = 1.0


def live_session(device: DeviceProcess, duration_s: float) -> dict[str, Any]:
    """Assist for ``duration_s``; the device's largest heartbeat gap and any faults."""
    device.wait_free()  # the last handshake let go
    exo = NetworkExo(device.address, KEY, device_spec(ProtocolSpec()), RealClock())
    faults_before = len(device.session().faults)
    try:
        exo.set_profile(PROFILE)
        exo.set_assistance(True)
        time.sleep(duration_s)
        report = device.session()
        state = str(exo.link_state())
    finally:
        exo.close()
    return {"gap_s": report.heartbeat_gap_s, "faults": report.faults[faults_before:], "link": state}


def run(
    silent: int, slowloris: int, tries: int, duration_s: float, quiet_s: float
) -> dict[str, Any]:
    with DeviceProcess(ProtocolSpec(), KEY) as device:
        quiet = live_session(device, quiet_s)
        with FloodProcess(device.port, silent, slowloris) as flood:
            time.sleep(2.0)  # the flood is at full size and the device shedding it
            times: list[float | None] = []
            for _ in range(tries):
                device.wait_free()
                times.append(device.handshake_s(3.0))
            flooded = live_session(device, duration_s)
        opened, shed = flood.final or flood.counts()
        log = device.log()
    done = [t for t in times if t is not None]
    return {
        "silent": silent,
        "slowloris": slowloris,
        "tries": tries,
        "handshakes_within_1s": sum(t <= HANDSHAKE_TARGET_S for t in done),
        "handshakes_failed": tries - len(done),
        "handshake_median_ms": round(statistics.median(done) * 1000, 1) if done else None,
        "handshake_max_ms": round(max(done) * 1000, 1) if done else None,
        "session_s": duration_s,
        "heartbeat_gap_max_ms": round(float(flooded["gap_s"]) * 1000, 1),
        "heartbeat_gap_max_ms_quiet": round(float(quiet["gap_s"]) * 1000, 1),
        "watchdog_faults": sum(f == "HEARTBEAT_TIMEOUT" for f in flooded["faults"]),
        "link_after_flood": flooded["link"],
        "flood_connections_opened": opened,
        "flood_connections_shed": shed,
        "server_summaries": [line for line in log if "pre-authentication" in line][-3:],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="10 s session under flood")
    parser.add_argument("--silent", type=int, default=200)
    parser.add_argument("--slowloris", type=int, default=20)
    parser.add_argument("--tries", type=int, default=20)
    parser.add_argument("--duration", type=float, default=None, help="session s under flood")
    args = parser.parse_args()
    duration_s = args.duration or (10.0 if args.quick else 60.0)
    figures = run(args.silent, args.slowloris, args.tries, duration_s, 5.0 if args.quick else 20.0)
    print(
        f"flood: {figures['silent']} silent + {figures['slowloris']} slowloris connections on "
        "127.0.0.1, each reopened when shed; device, flood and host in three processes"
    )
    rows = [
        (
            "honest handshakes within 1 s",
            f"{figures['handshakes_within_1s']} of {figures['tries']}",
            "target >= 19 of 20",
        ),
        ("handshakes refused or > 3 s", f"{figures['handshakes_failed']}", ""),
        (
            "handshake median / max",
            f"{figures['handshake_median_ms']} / {figures['handshake_max_ms']} ms",
            "",
        ),
        (
            f"largest heartbeat gap, {duration_s:g} s under flood",
            f"{figures['heartbeat_gap_max_ms']} ms",
            "watchdog 300 ms",
        ),
        ("largest heartbeat gap, no flood", f"{figures['heartbeat_gap_max_ms_quiet']} ms", ""),
        ("watchdog faults under flood", f"{figures['watchdog_faults']}", "target 0"),
        (
            "flood connections shed by the device",
            f"{figures['flood_connections_shed']}",
            f"of {figures['flood_connections_opened']} opened",
        ),
    ]
    for name, value, note in rows:
        print(f"  {name:<42} {value:>16}  {note}")
    for line in figures.pop("server_summaries"):  # the device's log lines: printed, not figures
        print(f"  device: {line}")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
