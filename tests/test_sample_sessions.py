"""The shipped sample_sessions/ are what this prefex writes: every message of every file
validates against the schemas of prefex's own channels (not only the schemas the file carries),
each file carries this prefex's session format version, and every session ends with its model.
A format change that leaves them behind fails here; regenerate them with the README's command
(``prefex demo --protocol protocols/demo.yaml --out sample_sessions --no-report --overwrite``).
"""

from __future__ import annotations

import json
from pathlib import Path

import orjson
import pytest

from prefex_cli.log.channels import (
    CHANNELS,
    COPY_OF,
    EVENTS_TOPIC,
    LEARNING_TOPIC,
    METADATA_RECORD,
)
from prefex_cli.log.reader import read_metadata
from prefex_cli.log.scan import scan_file
from prefex_cli.records.session import SESSION_FORMAT_VERSION
from tests.support.schema_check import schema_errors

SAMPLES = Path(__file__).resolve().parents[1] / "sample_sessions"
FILES = sorted(SAMPLES.glob("*.mcap"))
SPECS = {spec.topic: spec for spec in CHANNELS}


def test_the_samples_are_the_six_demo_subjects() -> None:
    assert [p.name for p in FILES] == [
        f"S{k}-{kind}.mcap" for k in range(1, 7) for kind in ("session", "validation")
    ]


@pytest.mark.parametrize("path", FILES, ids=[p.name for p in FILES])
def test_every_sample_validates_against_this_prefexs_schemas(path: Path) -> None:
    scan = scan_file(path)
    assert scan.complete, path.name
    topics = {c.topic for c in scan.channels.values()}
    # the copy channels (docs/session-format.md section 7) are optional: the samples predate them
    assert set(SPECS) - COPY_OF.keys() <= topics <= set(SPECS), path.name
    problems = []
    for channel in scan.channels.values():
        spec = SPECS[channel.topic]
        carried = json.loads(scan.schemas[channel.schema_id].data)
        if carried != spec.schema or scan.schemas[channel.schema_id].name != spec.schema_name:
            problems.append(f"{channel.topic}: the file carries an older schema")
        messages = scan.messages.get(channel.topic, [])
        assert messages or channel.topic == LEARNING_TOPIC, (path.name, channel.topic)
        problems += [
            f"{channel.topic} message {number}: {error}"
            for number, (_, payload) in enumerate(messages)
            for error in schema_errors(orjson.loads(payload), spec.schema)
        ]
    assert not problems, f"{path.name}: {len(problems)} problems, first {problems[:3]}"


@pytest.mark.parametrize("path", FILES, ids=[p.name for p in FILES])
def test_every_sample_carries_this_prefexs_format_version(path: Path) -> None:
    scan = scan_file(path, frozenset({EVENTS_TOPIC}))
    assert scan.metadata[METADATA_RECORD]["format_version"] == str(SESSION_FORMAT_VERSION)
    assert f"session format {SESSION_FORMAT_VERSION};" in scan.library
    assert read_metadata(path).format_version == SESSION_FORMAT_VERSION
    if path.name.endswith("-session.mcap"):
        last = orjson.loads(scan.messages[EVENTS_TOPIC][-1][1])
        assert last["kind"] == "session_end"
        assert last["data"]["model"] in {"linear", "ideal", "average"}
