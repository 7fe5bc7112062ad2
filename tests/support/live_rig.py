"""A real-time session loop with or without a live view: the rig of the stalled-viewer test and
of bench/performance/foxglove.py.

The simulated exoskeleton ticks at 500 Hz on its RealTimeDriver (the controller path whose
lateness is measured: wall time a tick's command was computed minus its nominal time) while
the phase driver plays comparisons of A / off / B / answer, pumping telemetry into a session
file, exactly as ``prefex session`` does (the phase loop steps every 20 ms with a live sink, as
jobs.py sets it). With ``live``, the writer hands every message to it and the derived channels
hear the session too.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from prefex_cli.batch import generate_batch
from prefex_cli.clock import RealClock
from prefex_cli.exo.sim.simulated import RealTimeDriver, SimulatedExo
from prefex_cli.live.derived import LiveChannels
from prefex_cli.live.foxglove import FoxgloveLive
from prefex_cli.log.writer import SessionWriter
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.records.events import Phase, SessionEnd, SessionStart
from prefex_cli.records.session import SessionKind, SessionMetadata
from prefex_cli.session.device_spec import device_spec
from prefex_cli.session.frontend import NoInput, NullObserver, PhaseInfo, SessionObserver
from prefex_cli.session.live_view import LiveObserver
from prefex_cli.session.phases import LIVE_STEP_S, PhaseDriver, Publisher

PHASES: tuple[tuple[Phase, float, bool], ...] = (
    (Phase.TRIAL_A, 4.0, True),
    (Phase.GAP, 1.0, False),
    (Phase.TRIAL_B, 4.0, True),
    (Phase.ANSWER, 1.0, False),
)


WARM_UP_S = 0.1


@dataclass
class RigRun:
    lateness_ms: NDArray[np.float64]
    ticks: int
    path: Path
    origin_ns: int

    @property
    def p99_ms(self) -> float:
        return float(np.percentile(self.steady_ms, 99))

    @property
    def steady_ms(self) -> NDArray[np.float64]:
        """The lateness after the first WARM_UP_S: the first ticks run late by construction
        (the clock starts with the exo, the driver thread a few ms later, then catches up)."""
        return self.lateness_ms[int(WARM_UP_S * 500) :]


def play(
    driver: PhaseDriver,
    duration_s: float,
    phases: tuple[tuple[Phase, float, bool], ...] = PHASES,
    title: str = "rig",
) -> None:
    """Comparisons of ``phases`` (phase, seconds, assisted) until ``duration_s`` of session
    time (the last phase cut short), on a batch of 12 of the paper protocol's profiles."""
    profiles = generate_batch(ProtocolSpec().features, 12, 0).profiles
    number = 0
    while driver.clock.now_s() < duration_s:
        number += 1
        for phase, length_s, assist in phases:
            left_s = duration_s - driver.clock.now_s()
            if left_s <= 0:
                return
            profile = profiles[(2 * number + (phase is Phase.TRIAL_B)) % len(profiles)]
            if assist:
                driver.exo.set_profile(profile)
            info = PhaseInfo(phase, title, number, 99, f"#{profile.id}", 0.0, 0.0)
            driver.run(info, min(length_s, left_s), assist, profile.id if assist else None)


def run_rig(duration_s: float, live: FoxgloveLive | None, folder: Path | None = None) -> RigRun:
    """One real-time run of ``duration_s``; with ``live``, published to it."""
    exo = SimulatedExo(device_spec(ProtocolSpec()), RealClock(), seed=2)
    folder = folder or Path(tempfile.mkdtemp(prefix="live-rig-"))
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / ("live.mcap" if live is not None else "plain.mcap")
    origin_ns = exo.clock.origin_ns
    protocol = ProtocolSpec()
    batch = generate_batch(protocol.features, 12, 0)
    metadata = SessionMetadata(
        SessionKind.SESSION,
        "R1",
        origin_ns=origin_ns,
        batch=tuple(p.to_record() for p in batch.profiles),
    )
    writer = SessionWriter.create(path, metadata, sink=live)
    observer: SessionObserver = NullObserver()
    publishers: list[Publisher] = []
    if live is not None:
        channels = LiveChannels(live.publish, protocol, writer.metadata, origin_ns)
        publishers.append(channels)
        observer = LiveObserver(observer, channels)
    driver = PhaseDriver(
        exo.clock, exo, writer, observer, NoInput(), exo.mocap, publishers, step_s=LIVE_STEP_S
    )
    with RealTimeDriver(exo) as ticking:
        driver.event(SessionStart("session", "R1"))
        play(driver, duration_s)
        driver.event(SessionEnd(True))
        driver.pump()
    writer.close()
    return RigRun(1e3 * ticking.lateness_s(), int(ticking.ticks), path, origin_ns)
