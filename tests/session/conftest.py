"""Helpers for session tests: settings on the demo protocol and the virtual clock."""

from __future__ import annotations

from pathlib import Path

import pytest

from prefex_cli.protocol import ProtocolSpec, load_protocol
from prefex_cli.session.session_settings import (
    ExoSettings,
    ParticipantKind,
    ParticipantSettings,
    SessionSettings,
)


@pytest.fixture(scope="session")
def demo(demo_protocol_path: Path) -> ProtocolSpec:
    return load_protocol(demo_protocol_path)


def settings_for(
    protocol: ProtocolSpec,
    out: Path,
    kind: ParticipantKind = ParticipantKind.LINEAR,
    seed: int = 5,
    sim_seed: int = 2,
) -> SessionSettings:
    return SessionSettings(
        protocol=protocol,
        subject="T1",
        out=out,
        exo=ExoSettings("sim", None, sim_seed),
        participant=ParticipantSettings(kind, sim_seed, 5.0),
        seed=seed,
        fast=True,
    )
