"""Every message of every channel of a real session and validation file (written by the
``prefex session`` and ``prefex validate`` commands on the simulator) validates against its
channel's JSON Schema, including the first second, where the gait phase is not yet known."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import orjson
import pytest

from prefex_cli.log.channels import (
    CHANNELS,
    LEARNING_COPY_TOPIC,
    LEARNING_TOPIC,
    TELEMETRY_BLOCK_TOPIC,
    TELEMETRY_TOPIC,
)
from prefex_cli.log.scan import scan_file
from tests.support.schema_check import schema_errors


@pytest.fixture(scope="module")
def real_files(tmp_path_factory: pytest.TempPathFactory, demo_protocol_path: Path) -> list[Path]:
    folder = tmp_path_factory.mktemp("real")
    session, validation = folder / "t1.mcap", folder / "t1-val.mcap"
    prefex = [sys.executable, "-m", "prefex_cli"]
    common = ["--exo", "sim", "--participant", "sim:power", "--fast"]
    protocol = ["--protocol", str(demo_protocol_path), "--subject", "T1"]
    for command in (
        [*prefex, "session", *protocol, *common, "--out", str(session)],
        [*prefex, "validate", str(session), *common, "--out", str(validation)],
    ):
        done = subprocess.run(command, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
    return [session, validation]


def test_every_message_of_every_channel_validates(real_files: list[Path]) -> None:
    for path in real_files:
        scan = scan_file(path)
        assert {c.topic for c in scan.channels.values()} == {spec.topic for spec in CHANNELS}
        for channel in scan.channels.values():
            schema = json.loads(scan.schemas[channel.schema_id].data)
            messages = scan.messages.get(channel.topic, [])
            # a validation file learns nothing: its learning channels are declared, and empty
            learning = (LEARNING_TOPIC, LEARNING_COPY_TOPIC)
            assert messages or channel.topic in learning, (path.name, channel.topic)
            problems = [
                f"{path.name} {channel.topic} message {number}: {error}"
                for number, (_, payload) in enumerate(messages)
                for error in schema_errors(orjson.loads(payload), schema)
            ]
            assert not problems, problems[:5]


def test_an_unknown_phase_is_null_in_blocks_and_left_out_of_samples(
    real_files: list[Path],
) -> None:
    """The walk starts before the first heel strike: the phase is unknown at first, known later."""
    scan = scan_file(real_files[0])
    first_block = orjson.loads(scan.messages[TELEMETRY_BLOCK_TOPIC][0][1])
    assert first_block["right"]["phase_pct"][0] is None
    samples = [orjson.loads(p) for _, p in scan.messages[TELEMETRY_TOPIC]]
    assert "phase_pct" not in samples[0]["right"]
    assert all(math.isfinite(s["right"]["phase_pct"]) for s in samples[-100:])
    assert all(set(s["right"]) >= {"hip_angle_deg", "heel_strike"} for s in samples)
