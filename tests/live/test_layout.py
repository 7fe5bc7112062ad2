"""foxglove/prefex-layout.json: every panel of the layout reads a channel prefex publishes, and
every field it names exists in that channel's schema (a typo would leave a panel empty)."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from prefex_cli.live.derived import DERIVED_CHANNELS
from prefex_cli.log.channels import CHANNELS
from prefex_cli.session.live_view import LAYOUT_PATH

REPO = Path(__file__).resolve().parents[2]
LAYOUT = json.loads((REPO / LAYOUT_PATH).read_text(encoding="utf-8"))
SCHEMAS = {spec.topic: spec.schema for spec in (*CHANNELS, *DERIVED_CHANNELS)}
RECORDED = {spec.topic for spec in CHANNELS}
PANELS = {"Plot", "StateTransitions", "RawMessages"}


def message_paths(config: dict[str, Any]) -> list[str]:
    found = [p["value"] for p in config.get("paths", [])]
    if "xAxisPath" in config:
        found.append(config["xAxisPath"]["value"])
    if "topicPath" in config:
        found.append(config["topicPath"])
    return found


ALL_PATHS = [path for config in LAYOUT["configById"].values() for path in message_paths(config)]


def resolve(path: str) -> dict[str, Any]:
    """The schema node a message path names (AssertionError if a step does not exist)."""
    topic = max(
        (t for t in SCHEMAS if path == t or path.startswith(t + ".") or path.startswith(t + "{")),
        key=len,
    )
    node = SCHEMAS[topic]
    rest = path[len(topic) :]
    for fields in re.findall(r"\{([^}]*)\}", rest):  # filters name fields of the message
        name = fields.split("==")[0].strip()
        assert name in node["properties"], (path, name)
    rest = re.sub(r"\{[^}]*\}", "", rest)
    for step in filter(None, rest.split(".")):
        name, sliced = (step[:-3], True) if step.endswith("[:]") else (step, False)
        assert node.get("type") == "object" and name in node["properties"], (path, name)
        node = node["properties"][name]
        if sliced:
            assert node["type"] == "array", (path, name)
            node = node["items"]
    return node


def _panels(tree: Any) -> list[str]:
    if isinstance(tree, str):
        return [tree]
    return _panels(tree["first"]) + _panels(tree["second"])


def test_every_panel_of_the_tree_is_configured_and_of_a_known_kind() -> None:
    shown = _panels(LAYOUT["layout"])
    assert sorted(shown) == sorted(LAYOUT["configById"])
    assert {name.split("!")[0] for name in shown} <= PANELS


@pytest.mark.parametrize("path", ALL_PATHS)
def test_every_message_path_exists_in_its_channels_schema(path: str) -> None:
    node = resolve(path)
    assert (
        node.get("type") in {"number", "integer", "boolean", "string", "object"}
        or "properties" in node
    )


def test_the_layout_shows_what_the_experimenter_watches() -> None:
    """Torque against time and against the phase (a stride on the lobe curve), hip angles,
    heel strikes, the profile and its features, the countdown, weights and P(best)."""
    joined = "\n".join(ALL_PATHS)
    for needed in (
        "/exo/telemetry.right.torque_command_nm",
        "/exo/telemetry.right.torque_measured_nm",
        "/prefex/live/stride/right.profile_nm[:]",
        "/prefex/live/stride/right.phase_pct[:]",
        "/exo/telemetry.right.hip_angle_deg",
        "/exo/telemetry.right.heel_strike",
        "/prefex/live/profile.features",
        "/prefex/live/status",
        "/prefex/learning.weights_mean.flexion_peak_torque",
        "/prefex/learning.p_best[:]",
    ):
        assert needed in joined, needed


def test_a_recorded_file_fills_every_panel_but_the_live_ones() -> None:
    """The same layout opens a session file: panels on recorded channels have data; the
    live-only ones say so in their title."""
    for name, config in LAYOUT["configById"].items():
        topics = {p.split(".")[0].split("{")[0] for p in message_paths(config)}
        live = any(t not in RECORDED for t in topics)
        assert live == ("(live)" in config["title"]), name
