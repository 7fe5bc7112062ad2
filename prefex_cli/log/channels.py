"""The channels of a session file: topics, JSON Schemas, and the rounding applied at log time.

Every channel uses message encoding ``json`` and schema encoding ``jsonschema`` (what the
Foxglove app needs); every schema is an object schema, inlined (no ``$ref``). Telemetry and
motion capture are written twice: as column blocks of about 50 samples for fast analysis, and
decimated to one scalar message per sample at ``PLOT_RATE_HZ`` so the Foxglove plot panel draws
them as time series (it plots one point per message). docs/session-format.md describes them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .records import SESSION_FORMAT_VERSION

METADATA_TOPIC = "/prefex/metadata"
EVENTS_TOPIC = "/prefex/events"
LEARNING_TOPIC = "/prefex/learning"
TELEMETRY_BLOCK_TOPIC = "/exo/telemetry_block"
TELEMETRY_TOPIC = "/exo/telemetry"
MOCAP_BLOCK_TOPIC = "/mocap/frames_block"
MOCAP_TOPIC = "/mocap/frames"

#: Name of the MCAP Metadata record (string values) that names the file's format and subject.
METADATA_RECORD = "prefex"
#: Name of the Metadata record a salvaged file gets: where it came from, what was lost.
SALVAGE_RECORD = "prefex.salvage"

#: Samples per block message (blocks arrive in any size and are cut or joined to this).
BLOCK_SAMPLES = 50
#: Rate of the decimated per-sample channels (/exo/telemetry, /mocap/frames), Hz.
PLOT_RATE_HZ = 25.0

#: Decimal places kept at log time, per column. Time keeps 0.1 ms (the controller ticks
#: every 2 ms); the rest keeps well below sensor resolution. Rounding roughly halves the file.
TELEMETRY_DECIMALS: dict[str, int] = {
    "time_s": 4,
    "hip_angle_deg": 3,
    "hip_velocity_deg_s": 2,
    "torque_command_nm": 3,
    "torque_measured_nm": 3,
    "phase_pct": 2,
    "assistance": 3,
}
MOCAP_DECIMALS: dict[str, int] = {"time_s": 4, "hip_flexion_deg": 3, "knee_flexion_deg": 3}

#: Per-leg columns: (field, unit description).
TELEMETRY_LEG_FIELDS: tuple[tuple[str, str], ...] = (
    ("hip_angle_deg", "hip flexion angle from the encoder, degrees, flexion positive"),
    ("hip_velocity_deg_s", "hip angular velocity, deg/s, flexion positive"),
    ("torque_command_nm", "commanded torque, Nm, flexion positive"),
    ("torque_measured_nm", "measured torque, Nm, flexion positive"),
    ("phase_pct", "estimated gait phase of this leg, %GC (0 at its heel strike)"),
)
MOCAP_LEG_FIELDS: tuple[tuple[str, str], ...] = (
    ("hip_flexion_deg", "hip flexion angle, degrees, flexion positive"),
    ("knee_flexion_deg", "knee flexion angle, degrees, flexion positive"),
)
LEGS = ("right", "left")


@dataclass(frozen=True)
class ChannelSpec:
    """One channel: its topic, the name of its schema, and the JSON Schema itself."""

    topic: str
    schema_name: str
    schema: dict[str, Any]


def _number(description: str) -> dict[str, Any]:
    return {"type": ["number", "null"], "description": description}


def _array(items: str, description: str) -> dict[str, Any]:
    item_type: Any = ["number", "null"] if items == "number" else items
    return {"type": "array", "items": {"type": item_type}, "description": description}


def _object(title: str, description: str, properties: dict[str, Any],
            required: tuple[str, ...] | None = None) -> dict[str, Any]:
    schema: dict[str, Any] = {"title": title, "description": description, "type": "object",
                              "properties": properties}
    schema["required"] = list(properties if required is None else required)
    return schema


def _leg_block(fields: tuple[tuple[str, str], ...], flag: str, flag_text: str,
               leg: str) -> dict[str, Any]:
    properties = {name: _array("number", f"{text}, one per sample") for name, text in fields}
    properties[flag] = _array("integer", f"{flag_text}: 1 or 0, one per sample")
    return _object(f"{leg} leg", f"Columns of the {leg} leg.", properties)


def _leg_sample(fields: tuple[tuple[str, str], ...], flag: str, flag_text: str,
                leg: str) -> dict[str, Any]:
    properties: dict[str, Any] = {name: _number(text) for name, text in fields}
    properties[flag] = {"type": "boolean", "description": flag_text}
    return _object(f"{leg} leg", f"The {leg} leg at this sample.", properties)


_TIME_BLOCK = _array("number", "device (or capture) time of each sample, s, 4 decimals")
_OFFSET = {"type": "integer", "description": "host log time of a sample, ns = "
           "round(time_s * 1e9) + clock_offset_ns"}

TELEMETRY_BLOCK_SCHEMA = _object(
    "prefex.TelemetryBlock",
    f"About {BLOCK_SAMPLES} consecutive 500 Hz controller ticks as columns. Log time = the "
    "first sample's host time.",
    {"time_s": _TIME_BLOCK, "clock_offset_ns": _OFFSET,
     **{leg: _leg_block(TELEMETRY_LEG_FIELDS, "heel_strike",
                        "a heel strike was detected at this tick", leg) for leg in LEGS},
     "assistance": _array("number", "assistance gain in [0, 1] (0 off, 1 fully on)"),
     "profile_id": _array("integer", "active profile id (-1 none, 1000 familiarization, "
                          "2000+k validation)")})

TELEMETRY_SAMPLE_SCHEMA = _object(
    "prefex.TelemetrySample",
    f"One telemetry sample every 1/{PLOT_RATE_HZ:g} s, for plotting against log time.",
    {"time_s": _number("device time, s"),
     **{leg: _leg_sample(TELEMETRY_LEG_FIELDS, "heel_strike",
                         "a heel strike was detected since the previous sample of this "
                         "channel", leg) for leg in LEGS},
     "assistance": _number("assistance gain in [0, 1]"),
     "profile_id": {"type": "integer", "description": "active profile id"}})

MOCAP_BLOCK_SCHEMA = _object(
    "prefex.MocapBlock",
    f"About {BLOCK_SAMPLES} consecutive motion-capture frames (100 Hz) as columns. Log time = "
    "the first frame's host time.",
    {"time_s": _TIME_BLOCK, "clock_offset_ns": _OFFSET,
     **{leg: _leg_block(MOCAP_LEG_FIELDS, "foot_contact", "the foot is on the ground", leg)
        for leg in LEGS}})

MOCAP_SAMPLE_SCHEMA = _object(
    "prefex.MocapFrame",
    f"One motion-capture frame every 1/{PLOT_RATE_HZ:g} s, for plotting against log time.",
    {"time_s": _number("capture time, s"),
     **{leg: _leg_sample(MOCAP_LEG_FIELDS, "foot_contact", "the foot is on the ground", leg)
        for leg in LEGS}})

EVENT_SCHEMA = _object(
    "prefex.Event",
    "Something that happened in the session; log time = host time. docs/session-format.md "
    "lists the kinds and their data.",
    {"kind": {"type": "string", "description": "session_start, phase_start, phase_end, answer, "
              "answer_changed, repeat, pause, resume, abort, link_lost, link_restored, "
              "device_fault, error, validation_trial, validation_result, session_end"},
     "data": {"type": "object", "description": "details; the keys depend on the kind"},
     "device_time_s": _number("the exoskeleton's clock at the event, s, when known")})

_WEIGHTS = {"type": "object", "description": "feature name -> weight (normalized)",
            "additionalProperties": {"type": ["number", "null"]}}
_PAIR = {"type": "array", "items": {"type": "integer"}, "description": "profile ids [A, B]"}

LEARNING_SCHEMA = _object(
    "prefex.Learning",
    "The belief after an answer (session files only).",
    {"comparison": {"type": "integer", "description": "1-based comparison number"},
     "pair": _PAIR,
     "answer": {"type": "string", "enum": ["A", "B", "equal"]},
     "weights_mean": _WEIGHTS,
     "weights_ci": {"type": "object", "description": "feature name -> [low, high] credible "
                    "interval of the weight", "additionalProperties": _array("number", "")},
     "preferred_id": {"type": "integer", "description": "profile id of the preferred profile"},
     "p_best": _array("number", "P(profile i is the best), one per batch profile"),
     "beta_estimate": _number("rationality estimate"),
     "ess": _number("effective sample size of the belief samples"),
     "samples": {"type": "array", "description": "belief samples of w (<= 200 rows of 6)",
                 "items": _array("number", "")},
     "compute_ms": _number("time to update the belief and choose the next pair, ms"),
     "next_pair": {"type": ["array", "null"], "items": {"type": "integer"},
                   "description": "the next pair asked, null after the last comparison"}},
    required=("comparison", "pair", "answer"))

METADATA_SCHEMA = _object(
    "prefex.Metadata",
    "What the session is: protocol, batch, seeds, software, subject, device (one message, "
    "first in the file).",
    {"format_version": {"type": "integer", "description": "session file format version"},
     "kind": {"type": "string", "enum": ["session", "validation"]},
     "software": {"type": "string", "description": "e.g. 'prefex 0.1.0'"},
     "created_utc": {"type": "string", "description": "ISO-8601 creation time"},
     "host": {"type": "string"}, "subject": {"type": "string"},
     "protocol": {"type": "object", "description": "the resolved protocol"},
     "protocol_source": {"type": ["string", "null"]},
     "batch": {"type": "array", "items": {"type": "object"},
               "description": "[{id, <six features>}, ...]"},
     "profiles": {"type": "object", "description": "id -> {<six features>, label} for "
                  "profiles outside the batch"},
     "seeds": {"type": "object"}, "exo": {"type": "object"},
     "participant": {"type": "object"},
     "clock": {"type": "string", "enum": ["virtual", "real"]},
     "origin_ns": {"type": "integer", "description": "host time at session time 0, ns"},
     "segment": {"type": "object", "description": "{index, resumed_from, replayed_answers}"},
     "validation": {"type": ["object", "null"]}},
    required=("format_version", "kind", "subject"))

CHANNELS: tuple[ChannelSpec, ...] = (
    ChannelSpec(METADATA_TOPIC, "prefex.Metadata", METADATA_SCHEMA),
    ChannelSpec(EVENTS_TOPIC, "prefex.Event", EVENT_SCHEMA),
    ChannelSpec(LEARNING_TOPIC, "prefex.Learning", LEARNING_SCHEMA),
    ChannelSpec(TELEMETRY_BLOCK_TOPIC, "prefex.TelemetryBlock", TELEMETRY_BLOCK_SCHEMA),
    ChannelSpec(TELEMETRY_TOPIC, "prefex.TelemetrySample", TELEMETRY_SAMPLE_SCHEMA),
    ChannelSpec(MOCAP_BLOCK_TOPIC, "prefex.MocapBlock", MOCAP_BLOCK_SCHEMA),
    ChannelSpec(MOCAP_TOPIC, "prefex.MocapFrame", MOCAP_SAMPLE_SCHEMA),
)


def library_string(software: str) -> str:
    """What the MCAP header's library field says: the software and the format version."""
    from mcap.writer import LIBRARY_IDENTIFIER

    return f"{software}; session format {SESSION_FORMAT_VERSION}; {LIBRARY_IDENTIFIER}"
