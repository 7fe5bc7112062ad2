"""Benchmark of the simulated exoskeleton (issue 4, item 7).

Virtual time: ten minutes of walking at 500 Hz with everything on (both legs, phase estimation,
controller, sensors, telemetry and the 100 Hz motion-capture stream), driven like a session: 12
comparisons of A 20 s / off 5 s / B 20 s / answer 5 s, telemetry and mocap read every 0.1 s.
Reports the wall time, ``virtual_speedup`` (600 s / wall s; target >= 120), and against the
walker's ground truth the steady-state RMS phase error (%GC, after 10 s; target <= 3) and the
heel-strike recall within 30 ms (target >= 0.99).

Real time: the RealTimeDriver on the RealClock for 60 s (``--quick``: 10 s) while the main
thread plays the same session and reads every 50 ms; ``p99_lateness_ms`` is the 99th
percentile of tick lateness (command computed minus the tick's nominal time; target <= 2 ms).

    python -m bench.performance.simulator [--quick]

The last line is one JSON object with virtual_speedup, p99_lateness_ms, phase_rms_pct,
heel_strike_recall.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from prefex_cli.batch import generate_batch
from prefex_cli.clock import Clock, RealClock, VirtualClock
from prefex_cli.exo.sim.simulated import RealTimeDriver, SimulatedExo
from prefex_cli.exo.sim.walker import WalkerParams
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.records.telemetry import TelemetryBlock
from prefex_cli.session.device_spec import device_spec

WALK_S = 600.0
TOLERANCE_S = 0.030


def play_session(
    exo: SimulatedExo,
    protocol: ProtocolSpec,
    clock: Clock,
    duration_s: float,
    read_every_s: float,
    seed: int = 0,
) -> tuple[TelemetryBlock, int]:
    """Comparisons A / off / B / answer until ``duration_s``; (telemetry, mocap frames read)."""
    profiles = generate_batch(protocol.features, protocol.batch_size, seed).profiles
    timing = protocol.timing
    events: list[tuple[float, str, int]] = []
    start = 0.0
    for k in range(int(duration_s // timing.comparison_s) + 1):
        a, b = profiles[(2 * k) % len(profiles)], profiles[(2 * k + 1) % len(profiles)]
        events += [
            (start, "profile", a.id),
            (start, "on", 0),
            (start + timing.trial_s, "off", 0),
            (start + timing.trial_s + timing.gap_s, "profile", b.id),
            (start + timing.trial_s + timing.gap_s, "on", 0),
            (start + 2 * timing.trial_s + timing.gap_s, "off", 0),
        ]
        start += timing.comparison_s
    by_id = {p.id: p for p in profiles}
    blocks, frames, next_event = [], 0, 0
    for step in range(1, round(duration_s / read_every_s) + 1):
        now = step * read_every_s
        while next_event < len(events) and events[next_event][0] <= now:
            _, action, profile_id = events[next_event]
            if action == "profile":
                exo.set_profile(by_id[profile_id])
            else:
                exo.set_assistance(action == "on")
            next_event += 1
        clock.sleep_until(now)
        blocks.append(exo.read_telemetry())
        frames += len(exo.read_mocap())
    return TelemetryBlock.concat(blocks), frames


def phase_scores(exo: SimulatedExo, telemetry: TelemetryBlock) -> tuple[float, float, int]:
    """(steady-state RMS phase error %GC, heel-strike recall, false detections)."""
    truth = exo.walker.true_phase_pct(telemetry.time_s)
    error = np.mod(telemetry.phase_pct - truth + 50.0, 100.0) - 50.0
    steady = telemetry.time_s >= 10.0
    rms = float(np.sqrt(np.mean(error[steady] ** 2)))
    hits = total = false = 0
    end_s = float(telemetry.time_s[-1])
    for leg in (0, 1):
        detected = telemetry.time_s[telemetry.heel_strike[:, leg]]
        strikes = exo.walker.heel_strikes_s(leg, end_s + 2.0)
        scored = strikes[(strikes >= 3.0) & (strikes <= end_s - 1.0)]
        hits += int(sum(np.abs(detected - t).min() <= TOLERANCE_S for t in scored))
        total += scored.size
        false += int(sum(np.abs(strikes - d).min() > TOLERANCE_S for d in detected))
    return rms, hits / total, false


def virtual_run() -> dict[str, float]:
    protocol = ProtocolSpec()
    clock = VirtualClock()
    exo = SimulatedExo(
        device_spec(protocol), clock, walker=WalkerParams(stance_swing_ratio=1.4), seed=1
    )
    started = time.perf_counter()
    telemetry, frames = play_session(exo, protocol, clock, WALK_S, read_every_s=0.1)
    wall_s = time.perf_counter() - started
    rms, recall, false = phase_scores(exo, telemetry)
    return {
        "wall_s": wall_s,
        "virtual_speedup": WALK_S / wall_s,
        "ticks": len(telemetry),
        "mocap_frames": frames,
        "phase_rms_pct": rms,
        "heel_strike_recall": recall,
        "false_heel_strikes": false,
    }


def real_run(duration_s: float) -> dict[str, float]:
    protocol = ProtocolSpec()
    exo = SimulatedExo(device_spec(protocol), RealClock(), seed=2)
    with RealTimeDriver(exo) as driver:
        play_session(exo, protocol, exo.clock, duration_s, read_every_s=0.05)
    lateness_ms = 1000.0 * driver.lateness_s()
    return {
        "real_s": duration_s,
        "real_ticks": driver.ticks,
        "p50_lateness_ms": float(np.percentile(lateness_ms, 50)),
        "p99_lateness_ms": float(np.percentile(lateness_ms, 99)),
        "max_lateness_ms": float(lateness_ms.max()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="10 s of real time instead of 60 s")
    args = parser.parse_args()
    virtual = virtual_run()
    real = real_run(10.0 if args.quick else 60.0)
    rows = [
        ("virtual: 600 s walked in (wall s)", f"{virtual['wall_s']:.2f}", "<= 5"),
        ("virtual speedup (x real time)", f"{virtual['virtual_speedup']:.0f}", ">= 120"),
        ("ticks / mocap frames", f"{virtual['ticks']} / {virtual['mocap_frames']}", ""),
        ("phase RMS error (%GC, after 10 s)", f"{virtual['phase_rms_pct']:.2f}", "<= 3"),
        ("heel-strike recall within 30 ms", f"{virtual['heel_strike_recall']:.4f}", ">= 0.99"),
        ("false heel strikes", f"{virtual['false_heel_strikes']}", "0"),
        (f"real time: ticks in {real['real_s']:.0f} s", f"{real['real_ticks']}", ""),
        ("tick lateness p50 (ms)", f"{real['p50_lateness_ms']:.3f}", ""),
        ("tick lateness p99 (ms)", f"{real['p99_lateness_ms']:.3f}", "<= 2"),
        ("tick lateness max (ms)", f"{real['max_lateness_ms']:.3f}", ""),
    ]
    width = max(len(r[0]) for r in rows)
    print(f"{'measure'.ljust(width)}  {'value':>16}  target")
    for name, value, target in rows:
        print(f"{name.ljust(width)}  {value:>16}  {target}")
    print(
        json.dumps(
            {
                "virtual_wall_s": round(virtual["wall_s"], 2),
                "virtual_speedup": round(virtual["virtual_speedup"], 1),
                "phase_rms_pct": round(virtual["phase_rms_pct"], 3),
                "heel_strike_recall": round(virtual["heel_strike_recall"], 4),
                "false_heel_strikes": virtual["false_heel_strikes"],
                "real_s": round(real["real_s"], 1),
                "real_ticks": real["real_ticks"],
                "p50_lateness_ms": round(real["p50_lateness_ms"], 3),
                "p99_lateness_ms": round(real["p99_lateness_ms"], 3),
                "max_lateness_ms": round(real["max_lateness_ms"], 3),
            }
        )
    )


if __name__ == "__main__":
    main()
