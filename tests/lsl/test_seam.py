"""The phase driver's publishers hear exactly what the session file records, in order."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from prefex_cli.batch import generate_batch
from prefex_cli.clock import VirtualClock
from prefex_cli.exo.sim.simulated import SimulatedExo
from prefex_cli.log.reader import read_session
from prefex_cli.log.writer import SessionWriter
from prefex_cli.protocol import load_protocol
from prefex_cli.records.events import EventData, Phase, SessionEnd, SessionStart
from prefex_cli.records.session import SessionKind, SessionMetadata
from prefex_cli.records.telemetry import TelemetryBlock
from prefex_cli.session.device_spec import device_spec
from prefex_cli.session.frontend import NoInput, NullObserver, PhaseInfo
from prefex_cli.session.phases import PhaseDriver, Publisher

REPO = Path(__file__).resolve().parents[2]
ORIGIN_NS = 1_800_000_000_000_000_000


@dataclass
class Heard:
    """A publisher that keeps what it hears (a real implementation of the protocol)."""

    events: list[tuple[EventData, int, float | None]] = field(default_factory=list)
    blocks: list[tuple[TelemetryBlock, int]] = field(default_factory=list)

    def event(self, data: EventData, time_ns: int, device_time_s: float | None) -> None:
        self.events.append((data, time_ns, device_time_s))

    def telemetry(self, block: TelemetryBlock, clock_offset_ns: int) -> None:
        self.blocks.append((block, clock_offset_ns))


def test_publishers_hear_every_event_and_block_the_file_holds(tmp_path: Path) -> None:
    protocol = load_protocol(REPO / "protocols" / "demo.yaml")
    clock = VirtualClock(origin_ns=ORIGIN_NS)
    exo = SimulatedExo(device_spec(protocol), clock, seed=3)
    heard, also = Heard(), Heard()
    publishers: tuple[Publisher, ...] = (heard, also)
    path = tmp_path / "seam.mcap"
    metadata = SessionMetadata(SessionKind.SESSION, "S1", origin_ns=ORIGIN_NS)
    writer = SessionWriter.create(path, metadata)
    driver = PhaseDriver(clock, exo, writer, NullObserver(), NoInput(), None, publishers)
    driver.event(SessionStart("session", "S1"))
    exo.set_profile(generate_batch(protocol.features, 4, 0).profiles[1])
    for phase, assist in ((Phase.TRIAL_A, True), (Phase.GAP, False)):
        driver.run(PhaseInfo(phase, "t", 1, 1, "#1", 0.0, 0.0), 2.0, assist, 1)
    driver.event(SessionEnd(True))
    driver.pump()
    writer.close()
    recorded = read_session(path)
    assert heard.events == also.events
    assert heard.events == [(e.data, e.time_ns, e.device_time_s) for e in recorded.events]
    published = TelemetryBlock.concat([b for b, _ in heard.blocks])
    assert len(published) == len(recorded.telemetry) == 2001  # 4 s at 500 Hz, both ends
    log_ns = np.concatenate(
        [np.round(np.round(b.time_s, 4) * 1e9).astype(np.int64) + o for b, o in heard.blocks]
    )
    np.testing.assert_array_equal(log_ns, recorded.telemetry_log_time_ns)
