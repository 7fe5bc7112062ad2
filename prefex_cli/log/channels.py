"""The channels of a session file: topics, JSON Schemas, and the rounding applied at log time.

Every channel uses message encoding ``json`` and schema encoding ``jsonschema`` (what the
Foxglove app needs); every schema is an object schema, inlined (no ``$ref``). Telemetry and
motion capture are written twice: as column blocks of about 50 samples for fast analysis, and
decimated to one scalar message per sample at ``PLOT_RATE_HZ`` so the Foxglove plot panel draws
them as time series (it plots one point per message). docs/session-format.md describes them.
"""

from __future__ import annotations

from typing import Any

from ..records.base import frozen
from ..records.events import EventKind
from ..records.features import FEATURE_NAMES
from ..records.session import SESSION_FORMAT_VERSION

METADATA_TOPIC = "/prefex/metadata"
EVENTS_TOPIC = "/prefex/events"
LEARNING_TOPIC = "/prefex/learning"
TELEMETRY_BLOCK_TOPIC = "/exo/telemetry_block"
TELEMETRY_TOPIC = "/exo/telemetry"
MOCAP_BLOCK_TOPIC = "/mocap/frames_block"
MOCAP_TOPIC = "/mocap/frames"
#: The copies (docs/session-format.md section 7): the metadata, every learning record and every
#: answer-bearing event written a second time, alone in the next chunk, on a topic of its own
#: (with the original's schema), so that a plain MCAP reader of the original topics sees each
#: message once and prefex's reader takes a copy only when the original's chunk was lost.
METADATA_COPY_TOPIC = "/prefex/metadata/copy"
EVENTS_COPY_TOPIC = "/prefex/events/copy"
LEARNING_COPY_TOPIC = "/prefex/learning/copy"
#: copy topic -> the topic of its originals
COPY_OF: dict[str, str] = {
    METADATA_COPY_TOPIC: METADATA_TOPIC,
    EVENTS_COPY_TOPIC: EVENTS_TOPIC,
    LEARNING_COPY_TOPIC: LEARNING_TOPIC,
}
#: original topic -> the topic its copies are on
COPY_TOPIC: dict[str, str] = {original: copy for copy, original in COPY_OF.items()}
#: The events that carry an answer (a learning session's answers; a validation's results and
#: its outcome): each is copied, as the learning records are.
ANSWER_EVENTS = frozenset(
    {
        EventKind.ANSWER,
        EventKind.ANSWER_CHANGED,
        EventKind.VALIDATION_RESULT,
        EventKind.SESSION_END,
    }
)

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
#: Per-leg telemetry fields that are unknown (NaN) in normal operation, not only after a fault:
#: the gait phase before the leg's first heel strike. A block column of one holds null there,
#: so its schema leaves it undeclared (described in the text); a per-sample message leaves the
#: key out while it is unknown, so its schema declares it as an optional number.
UNKNOWN_UNTIL_STRIKE: tuple[str, ...] = ("phase_pct",)


@frozen
class ChannelSpec:
    """One channel: its topic, the name of its schema, and the JSON Schema itself."""

    topic: str
    schema_name: str
    schema: dict[str, Any]


def _number(description: str) -> dict[str, Any]:
    return {"type": "number", "description": description}


def _integer(description: str) -> dict[str, Any]:
    return {"type": "integer", "description": description}


def _string(description: str) -> dict[str, Any]:
    return {"type": "string", "description": description}


def _array(items: str, description: str) -> dict[str, Any]:
    return {"type": "array", "items": {"type": items}, "description": description}


def _object(
    title: str,
    description: str,
    properties: dict[str, Any],
    required: tuple[str, ...] | None = None,
) -> dict[str, Any]:
    schema: dict[str, Any] = {
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
    }
    schema["required"] = list(properties if required is None else required)
    return schema


def _free(description: str) -> dict[str, Any]:
    """An object whose keys vary (Foxglove needs ``properties`` on every object, even empty)."""
    return {"type": "object", "description": description, "properties": {}}


def _leg_block(
    fields: tuple[tuple[str, str], ...], flag: str, flag_text: str, leg: str
) -> dict[str, Any]:
    properties = {
        name: _array("number", f"{text}, one per sample")
        for name, text in fields
        if name not in UNKNOWN_UNTIL_STRIKE
    }
    properties[flag] = _array("integer", f"{flag_text}: 1 or 0, one per sample")
    unknown = [
        f"{name} ({text}, one per sample, null until the leg's first heel strike)"
        for name, text in fields
        if name in UNKNOWN_UNTIL_STRIKE
    ]
    note = f" Also {', '.join(unknown)}." if unknown else ""
    return _object(f"{leg} leg", f"Columns of the {leg} leg.{note}", properties)


def _leg_sample(
    fields: tuple[tuple[str, str], ...], flag: str, flag_text: str, leg: str
) -> dict[str, Any]:
    properties: dict[str, Any] = {
        name: _number(
            f"{text}; left out until the leg's first heel strike"
            if name in UNKNOWN_UNTIL_STRIKE
            else text
        )
        for name, text in fields
    }
    properties[flag] = {"type": "boolean", "description": flag_text}
    required = tuple(name for name in properties if name not in UNKNOWN_UNTIL_STRIKE)
    return _object(f"{leg} leg", f"The {leg} leg at this sample.", properties, required)


# Foxglove's JSON Schema reader accepts a subset: every property has one "type" among
# boolean, string, number, integer, object (with "properties") and array (of those but array);
# a list of types such as ["number", "null"] makes it reject the channel. Nullable fields are
# therefore described in the text and left out of "properties" (extra keys are allowed), and
# numbers are "number" although a NaN is written as null (a NaN is a fault worth flagging).
_NULL_NOTE = " null stands for NaN (a fault)."
_TIME_BLOCK = _array("number", "device (or capture) time of each sample, s, 4 decimals")
_OFFSET = _integer("host log time of a sample, ns = round(time_s * 1e9) + clock_offset_ns")

TELEMETRY_BLOCK_SCHEMA = _object(
    "prefex.TelemetryBlock",
    f"About {BLOCK_SAMPLES} consecutive 500 Hz controller ticks as columns. Log time = the "
    "first sample's host time." + _NULL_NOTE,
    {
        "time_s": _TIME_BLOCK,
        "clock_offset_ns": _OFFSET,
        **{
            leg: _leg_block(
                TELEMETRY_LEG_FIELDS, "heel_strike", "a heel strike was detected at this tick", leg
            )
            for leg in LEGS
        },
        "assistance": _array("number", "assistance gain in [0, 1] (0 off, 1 fully on)"),
        "profile_id": _array(
            "integer", "active profile id (-1 none, 1000 familiarization, 2000+k validation)"
        ),
    },
)

TELEMETRY_SAMPLE_SCHEMA = _object(
    "prefex.TelemetrySample",
    f"One telemetry sample every 1/{PLOT_RATE_HZ:g} s, for plotting against log time." + _NULL_NOTE,
    {
        "time_s": _number("device time, s"),
        **{
            leg: _leg_sample(
                TELEMETRY_LEG_FIELDS,
                "heel_strike",
                "a heel strike was detected since the previous sample of this channel",
                leg,
            )
            for leg in LEGS
        },
        "assistance": _number("assistance gain in [0, 1]"),
        "profile_id": _integer("active profile id"),
    },
)

MOCAP_BLOCK_SCHEMA = _object(
    "prefex.MocapBlock",
    f"About {BLOCK_SAMPLES} consecutive motion-capture frames (100 Hz) as columns. Log time = "
    "the first frame's host time." + _NULL_NOTE,
    {
        "time_s": _TIME_BLOCK,
        "clock_offset_ns": _OFFSET,
        **{
            leg: _leg_block(MOCAP_LEG_FIELDS, "foot_contact", "the foot is on the ground", leg)
            for leg in LEGS
        },
    },
)

MOCAP_SAMPLE_SCHEMA = _object(
    "prefex.MocapFrame",
    f"One motion-capture frame every 1/{PLOT_RATE_HZ:g} s, for plotting against log time."
    + _NULL_NOTE,
    {
        "time_s": _number("capture time, s"),
        **{
            leg: _leg_sample(MOCAP_LEG_FIELDS, "foot_contact", "the foot is on the ground", leg)
            for leg in LEGS
        },
    },
)


def _feature_map(description: str, value: dict[str, Any]) -> dict[str, Any]:
    return {
        "type": "object",
        "description": description,
        "properties": {name: dict(value) for name in FEATURE_NAMES},
    }


_WEIGHTS = _feature_map("feature name -> mean weight (normalized)", _number("weight"))
_PAIR = _array("integer", "profile ids [A, B]")

_EVENT_DATA = {
    "type": "object",
    "description": "Details; the keys depend on the kind (docs/session-format.md). Keys that "
    "may be null (profile_id, chosen_id, preferred_id, preferred_chosen, "
    "p_best_preferred, and session_end's weights_mean: feature name -> mean weight, "
    "null in a validation file) are not declared here.",
    "properties": {
        "phase": _string("familiarization, trial_a, gap, trial_b, answer or rest"),
        "comparison": _integer("1-based comparison number (0 for familiarization)"),
        "attempt": _integer("0 for the first attempt, +1 per repeat"),
        "pair": _PAIR,
        "answer": _string("A, B or equal"),
        "previous": _string("the answer before it was changed"),
        "grade": _integer(
            "a graded answer's grade: 2 A clearly, 1 A slightly, 0 about equal, -1 B slightly, "
            "-2 B clearly (graded sessions only)"
        ),
        "previous_grade": _integer("the grade before it was changed (answer_changed, graded)"),
        "reason": _string("why (key, link_lost, ...)"),
        "paused_s": _number("pause, s"),
        "detail": _string("what happened"),
        "other_host": _string("the host that took the device over, as the device names it"),
        "message": _string("the error"),
        "index": _integer("validation comparison index"),
        "group": _string("perturbed feature group"),
        "sign": _integer("direction of the perturbation, +1 or -1"),
        "perturbed_id": _integer("profile id of the perturbed profile"),
        "order": _string("preferred_first or perturbed_first"),
        "completed": {"type": "boolean", "description": "the session ran to its end"},
        "subject": _string("subject id"),
        "kind": _string("session or validation"),
        "weights_mean": _WEIGHTS,
        "model": _string("the reward model of the preferred profile (session_end)"),
        "stop_reason": _string("why the stopping rule ended the session early (session_end)"),
        "misfit": _string("the fit check's warning: the answers do not fit (session_end)"),
        "lsl_minus_session_s": _number("LSL time minus session time, s (lsl_clock)"),
        "uncertainty_s": _number("bound on the error of lsl_minus_session_s, s (lsl_clock)"),
        "session_file": _string("the session file's name (lsl_clock)"),
        "outcome": _string("completed, repeat or link_lost (phase_end)"),
        "down_s": _number("how long the link was down, s (link_restored)"),
        "link_event": _string("the network client's report: connected, lost, ... (device_link)"),
        "markers": _free("name, source_id of the marker stream (lsl_clock)"),
        "telemetry": _free("name, source_id of the telemetry stream (lsl_clock)"),
        "validation": _free(
            "group -> [the preferred profile chosen: true, false, or null for equal] "
            "(a validation file's session_end)"
        ),
    },
}

EVENT_SCHEMA = _object(
    "prefex.Event",
    "Something that happened in the session; log time = host time. device_time_s (the "
    "exoskeleton's clock at the event, s) is a number, or null when unknown.",
    {
        "kind": _string(
            "session_start, phase_start, phase_end, answer, answer_changed, repeat, "
            "pause, resume, abort, link_lost, link_taken_over, link_restored, device_fault, "
            "device_link, error, validation_trial, validation_result, session_end, lsl_clock"
        ),
        "data": _EVENT_DATA,
    },
    required=("kind", "data"),
)

LEARNING_SCHEMA = _object(
    "prefex.Learning",
    "The belief after an answer (session files only); a field that is unknown is left out. "
    "Also: samples, belief samples of w (<= 200 rows of 6 numbers); next_pair, the next pair "
    "asked ([i, j], left out after the last comparison); fit, the fit check (misfit, model, "
    "bayes_factor, threshold, p_linear, message, and when turned on no_preference, "
    "predictive_z, order_bias; left out in aprel mode); family_probabilities, ideal_mean, "
    "importance_mean (left out with the linear model alone).",
    {
        "comparison": _integer("1-based comparison number"),
        "pair": _PAIR,
        "answer": {"type": "string", "enum": ["A", "B", "equal"]},
        "grade": {
            "type": "integer",
            "enum": [2, 1, 0, -1, -2],
            "description": "the answer's grade in a graded session (2 A clearly, 1 A slightly, "
            "0 about equal, -1 B slightly, -2 B clearly; its sign is the answer); left out for "
            "a binary answer",
        },
        "weights_mean": _WEIGHTS,
        "weights_ci": _feature_map(
            "feature name -> [low, high] credible interval of the weight",
            _array("number", "[low, high]"),
        ),
        "preferred_id": _integer("profile id of the preferred profile"),
        "p_best": _array("number", "P(profile i is the best), one per batch profile"),
        "beta_estimate": _number("rationality estimate"),
        "beta_median": _number("posterior median of beta"),
        "beta_inferred": {"type": "boolean", "description": "beta is inferred"},
        "beta_samples": _array("number", "beta of each belief sample (beta inferred only)"),
        "acceptance": _number("the last Metropolis-Hastings acceptance rate"),
        "top_profiles": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {"id": _integer("profile id"), "p_best": _number("P(best)")},
            },
            "description": "the five profiles of highest P(best), highest first",
        },
        "ess": _number("effective sample size of the belief samples"),
        "compute_ms": _number("time to update the belief and choose the next pair, ms"),
        "model": _string("the reward model in use: linear, ideal or average"),
        "expected_regret": _number("posterior expected regret of the preferred profile"),
        "stop": _object(
            "stop",
            "the stopping rule's decision after this answer",
            {
                "stop": {"type": "boolean", "description": "the session ends here"},
                "reason": _string("why, in one line"),
                "comparisons": _integer("answers so far"),
            },
        ),
    },
    required=("comparison", "pair", "answer"),
)

_PROFILE = {
    "type": "object",
    "description": "a batch profile",
    "properties": {"id": _integer("profile id"), **{name: _number(name) for name in FEATURE_NAMES}},
}

METADATA_SCHEMA = _object(
    "prefex.Metadata",
    "What the session is: protocol, batch, seeds, software, subject, device (one message, "
    "first in the file). Also: protocol_source (path or null), validation (null, or "
    "{source_session, preferred_id, preferred_profile, session_id, segments, answered, "
    "planned, incomplete_allowed} in a validation file), created_utc_first (null: the first "
    "segment's creation time in files of an older prefex).",
    {
        "format_version": _integer("session file format version"),
        "kind": {"type": "string", "enum": ["session", "validation"]},
        "software": _string("e.g. 'prefex 0.1.0'"),
        "created_utc": _string("ISO-8601 creation time"),
        "host": _string("host name"),
        "subject": _string("subject id"),
        "protocol": _free("the resolved protocol, in the shape of a protocol file"),
        "batch": {"type": "array", "items": _PROFILE, "description": "the batch profiles"},
        "profiles": _free("profile id -> {<six features>, label} for profiles outside the batch"),
        "seeds": _free("batch, learner, participant, walker, validation"),
        "exo": _free("kind (sim, tcp or plugin), address, device, key_file"),
        "participant": _free("kind, seed, beta, given_weights, weights, ideal"),
        "learner": _free("schedule: the acquisition schedule the queries used, auto resolved"),
        "clock": {"type": "string", "enum": ["virtual", "real"]},
        "origin_ns": _integer("host time at session time 0, ns"),
        "segment": _free("index, resumed_from, replayed_answers, session_id, previous_end_ns"),
        "familiarize": {
            "type": "boolean",
            "description": "the session was asked to start with the familiarization walk",
        },
        "options": _free("the session options recorded by name (absent when there are none)"),
    },
    required=("format_version", "kind", "subject"),
)

CHANNELS: tuple[ChannelSpec, ...] = (
    ChannelSpec(METADATA_TOPIC, "prefex.Metadata", METADATA_SCHEMA),
    ChannelSpec(EVENTS_TOPIC, "prefex.Event", EVENT_SCHEMA),
    ChannelSpec(LEARNING_TOPIC, "prefex.Learning", LEARNING_SCHEMA),
    ChannelSpec(TELEMETRY_BLOCK_TOPIC, "prefex.TelemetryBlock", TELEMETRY_BLOCK_SCHEMA),
    ChannelSpec(TELEMETRY_TOPIC, "prefex.TelemetrySample", TELEMETRY_SAMPLE_SCHEMA),
    ChannelSpec(MOCAP_BLOCK_TOPIC, "prefex.MocapBlock", MOCAP_BLOCK_SCHEMA),
    ChannelSpec(MOCAP_TOPIC, "prefex.MocapFrame", MOCAP_SAMPLE_SCHEMA),
    # the copies, after the original channels (their ids stay 1-7: scan.layout_channel)
    ChannelSpec(METADATA_COPY_TOPIC, "prefex.Metadata", METADATA_SCHEMA),
    ChannelSpec(EVENTS_COPY_TOPIC, "prefex.Event", EVENT_SCHEMA),
    ChannelSpec(LEARNING_COPY_TOPIC, "prefex.Learning", LEARNING_SCHEMA),
)


def library_string(software: str) -> str:
    """What the MCAP header's library field says: the software and the format version."""
    from mcap.writer import LIBRARY_IDENTIFIER

    return f"{software}; session format {SESSION_FORMAT_VERSION}; {LIBRARY_IDENTIFIER}"
