"""Hardware-backend loop: the device kit at 500 Hz behind `prefex exo serve --hardware`.

The device side runs in its own process, as `prefex exo serve --hardware walker` does: the
reference server over HardwareExo over the walker backend (a simulated pair of motors), the
backend recording every torque it is commanded. The host (this process) authenticates, arms a
profile at the torque limit, switches profile and assistance during the hold, then goes silent
(heartbeats stop, the socket stays open). Measured: the loop's lateness (command sent minus the
tick's nominal time) over the hold, the largest commanded torque against the limit, the largest
step against the rate limit while armed (the fault ramp's 80 ms envelope may fall faster, by
design: reaching zero in time comes first), and the time from the last heartbeat the device
received to the torque reaching exactly zero (target: 300 ms watchdog + 100 ms ramp).

    python -m bench.performance.hardware_loop --quick      # 10 s hold instead of 60 s
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import multiprocessing.connection
import threading
import time
from typing import Any

import numpy as np

from prefex_cli.clock import RealClock
from prefex_cli.exo.hardware.backend import HardwareContext, HipReading
from prefex_cli.exo.hardware.kit import HardwareExo
from prefex_cli.exo.hardware.walker_backend import WalkerBackend
from prefex_cli.exo.link.messages import Assist, Message, SetProfile, StateReason
from prefex_cli.exo.server.server import DeviceServer, ServerConfig
from prefex_cli.profiles import TorqueProfile
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.session.device_spec import device_spec
from tests.support.link_harness import KEY, RawHost

PROTOCOL = ProtocolSpec()
LIMIT_NM = PROTOCOL.safety.torque_limit_nm
STRONG = TorqueProfile((LIMIT_NM, 12.0, 15.0, LIMIT_NM, 58.0, 15.0), id=1)
OTHER = TorqueProfile((4.0, 20.0, 25.0, 9.0, 65.0, 20.0), id=2)
WATCHDOG_S, RAMP_S = 0.3, 0.1


class RecordingBackend(WalkerBackend):
    """The walker backend, keeping every commanded torque with its tick time."""

    def __init__(self, context: HardwareContext) -> None:
        super().__init__(context)
        self.times: list[float] = []
        self.torques: list[np.ndarray] = []
        self._tick_s = 0.0

    def read(self, time_s: float) -> HipReading:
        self._tick_s = time_s
        return super().read(time_s)

    def command(self, torque_nm: np.ndarray) -> None:
        super().command(torque_nm)
        self.times.append(self._tick_s)
        self.torques.append(np.array(torque_nm, dtype=float))


def _device(hold_s: float, pipe: multiprocessing.connection.Connection) -> None:
    clock = RealClock()
    spec = device_spec(PROTOCOL)
    backend = RecordingBackend(HardwareContext(spec, clock, 0))
    kit = HardwareExo(spec, clock, backend).start()
    server = DeviceServer(device_spec(PROTOCOL), KEY, ServerConfig(), hardware=kit).start()
    pipe.send(server.port)
    deadline = time.monotonic() + hold_s + 30.0
    while time.monotonic() < deadline and not any(
        f.reason is StateReason.HEARTBEAT_TIMEOUT for f in server.device.faults
    ):
        time.sleep(0.01)
    time.sleep(0.6)
    last_heartbeat_s = server.device.last_heartbeat_s
    fault = next(f for f in server.device.faults if f.reason is StateReason.HEARTBEAT_TIMEOUT)
    lateness = kit.lateness.values() if kit.lateness is not None else np.zeros(0)
    stalls = kit.stalls
    server.stop()
    pipe.send(
        {
            "times": np.array(backend.times),
            "torques": np.array(backend.torques),
            "lateness": lateness,
            "last_heartbeat_s": last_heartbeat_s,
            "fault_s": fault.device_time_s,
            "stalls": stalls,
            "rate_hz": kit.rate_hz,
        }
    )


def _drain(host: RawHost, stop: threading.Event) -> None:
    while not stop.is_set():
        try:
            host.channel.receive(0.05)
        except Exception:
            return


def run(hold_s: float) -> dict[str, Any]:
    context = multiprocessing.get_context("spawn")
    receive_end, send_end = context.Pipe(duplex=False)
    process = context.Process(target=_device, args=(hold_s, send_end), daemon=True)
    process.start()
    port = receive_end.recv()
    host = RawHost(port, name="bench host")
    stop = threading.Event()
    host.arm(STRONG)
    drain = threading.Thread(target=_drain, args=(host, stop), daemon=True)
    drain.start()
    commands: list[tuple[float, Message]] = [
        (0.4, SetProfile(OTHER.id, OTHER.features)),
        (0.6, Assist(False)),
        (0.7, Assist(True)),
        (0.8, SetProfile(STRONG.id, STRONG.features)),
    ]
    start = time.monotonic()
    for fraction, message in commands:
        time.sleep(max(0.0, start + fraction * hold_s - time.monotonic()))
        host.send(message)
    time.sleep(max(0.0, start + hold_s - time.monotonic()))
    host.stop_heartbeats()  # silence: the socket stays open
    result = receive_end.recv()
    stop.set()
    drain.join(timeout=2.0)
    host.channel.close()
    process.join(timeout=10.0)

    times, torques = result["times"], result["torques"]
    lateness_ms = result["lateness"] * 1000.0
    magnitude = np.abs(torques).max(axis=1)
    nonzero = np.flatnonzero(magnitude > 0.0)
    zero_from_s = float(times[nonzero[-1] + 1]) if len(nonzero) else float(times[0])
    steps = np.abs(np.diff(torques, axis=0)).max(axis=1)
    armed = times[1:] < result["fault_s"]  # the fault ramp may fall faster than the rate limit
    step_nm = float(steps[armed].max())
    fault_step_nm = float(steps[~armed].max()) if (~armed).any() else 0.0
    return {
        "hold_s": hold_s,
        "ticks": len(times),
        "rate_hz": result["rate_hz"],
        "lateness_p50_ms": round(float(np.percentile(lateness_ms, 50)), 3),
        "lateness_p99_ms": round(float(np.percentile(lateness_ms, 99)), 3),
        "lateness_max_ms": round(float(lateness_ms.max()), 3),
        "stalls": result["stalls"],
        "torque_max_nm": round(float(magnitude.max()), 4),
        "torque_limit_nm": LIMIT_NM,
        "torque_step_max_nm": round(step_nm, 4),
        "rate_limit_step_nm": PROTOCOL.safety.rate_limit_nm_per_s / result["rate_hz"],
        "fault_ramp_step_max_nm": round(fault_step_nm, 4),
        "silence_to_fault_ms": round((result["fault_s"] - result["last_heartbeat_s"]) * 1e3, 1),
        "silence_to_zero_ms": round((zero_from_s - result["last_heartbeat_s"]) * 1000.0, 1),
        "zero_target_ms": (WATCHDOG_S + RAMP_S) * 1000.0,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a 10 s hold instead of 60 s")
    parser.add_argument("--hold", type=float, default=None, help="seconds (overrides)")
    args = parser.parse_args()
    figures = run(args.hold or (10.0 if args.quick else 60.0))
    rows = [
        ("hold", f"{figures['hold_s']:g} s", ""),
        ("ticks commanded", f"{figures['ticks']}", f"at {figures['rate_hz']:g} Hz"),
        ("loop lateness p50", f"{figures['lateness_p50_ms']:.3f} ms", ""),
        ("loop lateness p99", f"{figures['lateness_p99_ms']:.3f} ms", "target <= 2 ms"),
        ("loop lateness max", f"{figures['lateness_max_ms']:.3f} ms", ""),
        ("stalls (tick > 200 ms late)", f"{figures['stalls']}", "target 0"),
        (
            "largest torque commanded",
            f"{figures['torque_max_nm']:.4f} Nm",
            f"limit {figures['torque_limit_nm']:g} Nm",
        ),
        (
            "largest step between ticks",
            f"{figures['torque_step_max_nm']:.4f} Nm",
            f"rate limit {figures['rate_limit_step_nm']:g} Nm/tick (armed)",
        ),
        (
            "largest step in the fault ramp",
            f"{figures['fault_ramp_step_max_nm']:.4f} Nm",
            "the 80 ms envelope may outrun the rate limit",
        ),
        ("last heartbeat -> fault", f"{figures['silence_to_fault_ms']:.1f} ms", "watchdog 300 ms"),
        (
            "last heartbeat -> torque 0",
            f"{figures['silence_to_zero_ms']:.1f} ms",
            f"target <= {figures['zero_target_ms']:g} ms",
        ),
    ]
    print(
        "hardware loop: prefex exo serve --hardware walker (own process), host over 127.0.0.1; "
        "profile at the limit, a profile change and assistance off/on, then silence"
    )
    for name, value, note in rows:
        print(f"  {name:<30} {value:>14}  {note}")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
