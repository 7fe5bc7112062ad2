"""A --fast session published live: two real viewers subscribed before it starts receive every
message the file records on the channels they subscribed to, byte for byte and in order."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from prefex_cli.live.derived import DERIVED_CHANNELS, PROFILE_TOPIC, STATUS_TOPIC, STRIDE_TOPICS
from prefex_cli.live.foxglove import FAST_BACKLOG, FoxgloveLive
from prefex_cli.log.channels import CHANNELS, EVENTS_TOPIC, LEARNING_TOPIC, TELEMETRY_TOPIC
from prefex_cli.log.reader import read_session
from prefex_cli.profiles import TorqueProfile
from prefex_cli.session.jobs import run_session
from prefex_cli.session.session_settings import (
    ParticipantKind,
    ParticipantSettings,
    SessionSettings,
)
from tests.live.helpers import demo, file_messages, wait_all, wait_subscribed
from tests.support.foxglove_viewer import Viewer

RECORDED = {spec.topic for spec in CHANNELS}


@pytest.fixture(scope="module")
def fast_run(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """One --fast demo session with a viewer of everything and one of two channels."""
    out = tmp_path_factory.mktemp("live") / "s.mcap"
    settings = SessionSettings(
        protocol=demo(),
        subject="L1",
        out=out,
        participant=ParticipantSettings(ParticipantKind.LINEAR, seed=3),
        seed=5,
        fast=True,
    )
    with FoxgloveLive(
        "127.0.0.1", 0, backlog=FAST_BACKLOG, extra_channels=DERIVED_CHANNELS
    ) as live:
        everything = Viewer(live.url).start()
        some = Viewer(live.url, topics=[EVENTS_TOPIC, LEARNING_TOPIC]).start()
        two = {EVENTS_TOPIC, LEARNING_TOPIC}
        wait_subscribed(live, {t: 2 if t in two else 1 for t in live.topics})
        outcome = run_session(settings, live=live)
        recorded = file_messages(out)
        wait_all(everything, recorded, RECORDED)
        wait_all(some, recorded, {EVENTS_TOPIC, LEARNING_TOPIC})
        everything.close()
        some.close()
    return {
        "out": out,
        "recorded": recorded,
        "everything": everything,
        "some": some,
        "outcome": outcome,
        "sent": live.messages_sent,
    }


def test_every_recorded_message_arrives_equal_and_in_order(fast_run: dict) -> None:
    recorded, viewer = fast_run["recorded"], fast_run["everything"]
    assert viewer.error is None
    assert set(recorded) == RECORDED  # the simulator records motion capture too
    for topic in RECORDED:
        assert viewer.messages(topic) == recorded.get(topic, []), topic
    assert len(recorded[TELEMETRY_TOPIC]) > 500  # a real session's worth
    assert len(recorded[LEARNING_TOPIC]) == 4


def test_the_viewer_got_the_same_channels_and_schemas(fast_run: dict) -> None:
    channels = fast_run["everything"].channels
    for spec in CHANNELS:
        channel = channels[spec.topic]
        assert channel["schemaName"] == spec.schema_name
        assert channel["encoding"] == "json"
        assert channel["schemaEncoding"] == "jsonschema"
        assert json.loads(channel["schema"]) == spec.schema
    assert fast_run["everything"].subprotocol in ("foxglove.sdk.v1", "foxglove.websocket.v1")


def test_a_second_viewer_of_two_channels_gets_exactly_those(fast_run: dict) -> None:
    some, recorded = fast_run["some"], fast_run["recorded"]
    assert set(some.received) == {EVENTS_TOPIC, LEARNING_TOPIC}
    assert some.messages(EVENTS_TOPIC) == recorded[EVENTS_TOPIC]
    assert some.messages(LEARNING_TOPIC) == recorded[LEARNING_TOPIC]


def test_the_file_is_the_same_session_as_without_a_viewer(fast_run: dict, tmp_path: Path) -> None:
    """Same seeds, no --foxglove: the same answers, the same belief, the same telemetry."""
    plain = tmp_path / "plain.mcap"
    settings = SessionSettings(
        protocol=demo(),
        subject="L1",
        out=plain,
        participant=ParticipantSettings(ParticipantKind.LINEAR, seed=3),
        seed=5,
        fast=True,
    )
    outcome = run_session(settings)
    assert outcome.answers == fast_run["outcome"].answers
    with_viewer, without = read_session(fast_run["out"]), read_session(plain)
    assert [r.to_json()["weights_mean"] for r in with_viewer.learning] == [
        r.to_json()["weights_mean"] for r in without.learning
    ]
    np.testing.assert_array_equal(with_viewer.telemetry.time_s, without.telemetry.time_s)
    np.testing.assert_array_equal(
        with_viewer.telemetry.torque_command_nm, without.telemetry.torque_command_nm
    )
    mine, theirs = file_messages(fast_run["out"]), file_messages(plain)
    for topic in (TELEMETRY_TOPIC, "/exo/telemetry_block"):  # the origins differ: wall time
        assert [_without_offset(p) for _, p in mine[topic]] == [
            _without_offset(p) for _, p in theirs[topic]
        ]


def _without_offset(payload: bytes) -> dict:
    message = json.loads(payload)
    message.pop("clock_offset_ns", None)
    return message


def test_derived_profile_and_stride_channels(fast_run: dict) -> None:
    viewer = fast_run["everything"]
    session = read_session(fast_run["out"])
    protocol = demo()
    profiles = [json.loads(p) for _, p in viewer.messages(PROFILE_TOPIC)]
    on = [m for m in profiles if m["assisting"]]
    assert on, "no profile message while assisting"
    for message in on:
        record = session.metadata.profile(message["profile_id"])
        assert record is not None
        assert message["features"] == pytest.approx(record.feature_map())
        expected = TorqueProfile(record.features).torque_nm(
            np.arange(101.0), protocol.shape, protocol.safety.limit
        )
        np.testing.assert_allclose(message["torque_nm"], expected, atol=1e-3)
    off = [m for m in profiles if not m["assisting"]]
    assert off and all(m["profile_id"] == -1 and not any(m["torque_nm"]) for m in off)
    strides = [json.loads(p) for _, p in viewer.messages(STRIDE_TOPICS["right"])]
    assert len(strides) > 20
    steady = [s for s in strides if s["assistance"] == 1.0 and s["profile_id"] >= 0]
    assert steady
    for stride in steady:
        assert len(stride["command_nm"]) == len(stride["phase_pct"]) == 101
        # fully assisted throughout: the command follows the profile's curve (but where the
        # rate limit smooths the step at the heel strike, in the first few %GC)
        gap = np.abs(np.array(stride["command_nm"]) - np.array(stride["profile_nm"]))
        assert np.max(gap[5:96]) < 0.05, stride["profile_id"]
    status = [json.loads(p) for _, p in viewer.messages(STATUS_TOPIC)]
    assert {s["phase"] for s in status} >= {"trial_a", "gap", "trial_b", "answer"}
    assert all(s["remaining_s"] >= 0 for s in status)
