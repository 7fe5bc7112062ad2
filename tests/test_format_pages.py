"""The format pages match what the files carry, field for field.

The fields a file holds are derived from the JSON Schemas it carries (prefex_cli/log/channels.py,
SUMMARY_SCHEMA) and, where a schema leaves a field undeclared because it may be null (Foxglove
reads one type per property), from the record the writer encodes (prefex_cli/records/). They are
compared with the `| field | type | meaning |` tables of docs/session-format.md and the
`| key | type | meaning |` tables of docs/summary-format.md; each test names every field
missing on either side.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

from prefex_cli.analysis.summary_json import SUMMARY_SCHEMA
from prefex_cli.log.channels import (
    CHANNELS,
    EVENT_SCHEMA,
    LEARNING_SCHEMA,
    METADATA_SCHEMA,
    MOCAP_BLOCK_SCHEMA,
    MOCAP_LEG_FIELDS,
    MOCAP_SAMPLE_SCHEMA,
    TELEMETRY_BLOCK_SCHEMA,
    TELEMETRY_LEG_FIELDS,
    TELEMETRY_SAMPLE_SCHEMA,
)
from prefex_cli.log.writer import metadata_record
from prefex_cli.records.events import EVENT_DATA, EventKind
from prefex_cli.records.fields import EXTRA
from prefex_cli.records.session import (
    ExoRecord,
    FitRecord,
    LearningRecord,
    ParticipantRecord,
    ProfileRecord,
    Seeds,
    SegmentRecord,
    SessionKind,
    SessionMetadata,
    StopRecord,
    TopProfile,
    ValidationSource,
)

DOCS = Path(__file__).resolve().parents[1] / "docs"
SESSION_PAGE = (DOCS / "session-format.md").read_text(encoding="utf-8")
SUMMARY_PAGE = (DOCS / "summary-format.md").read_text(encoding="utf-8")

#: Metadata keys the writer puts in the record's ``extra`` (session/parts.py): they are in
#: neither the record's fields nor (before this test) the schema.
METADATA_EXTRA = {"options"}


# -- reading the pages --------------------------------------------------------------------------


def sections(page: str) -> dict[str, str]:
    """Heading text -> the body up to the next heading (## or ###)."""
    found: dict[str, str] = {}
    heading = ""
    for line in page.splitlines():
        if line.startswith("#"):
            heading = line.lstrip("#").strip()
            found[heading] = ""
        else:
            found[heading] = found.get(heading, "") + line + "\n"
    return found


def section(page: str, starts: str) -> str:
    matches = [body for heading, body in sections(page).items() if heading.startswith(starts)]
    assert len(matches) == 1, f"one section starting {starts!r} expected, found {len(matches)}"
    return matches[0]


def tables(body: str, first: str) -> list[list[list[str]]]:
    """The tables in ``body`` whose first header cell is ``first``: each a list of rows."""
    found: list[list[list[str]]] = []
    taking = False
    for line in body.splitlines():
        if not line.startswith("|"):
            taking = False
            continue
        cells = [c.strip().replace("\0", "|") for c in line.replace("\\|", "\0").split("|")[1:-1]]
        if set("".join(cells)) <= set("-: "):
            continue
        if cells[0] == first:
            taking = True
            found.append([])
        elif taking:
            found[-1].append(cells)
    return found


def table(body: str, first: str) -> list[list[str]]:
    """The rows (cells) of every table in ``body`` whose first header cell is ``first``."""
    return [row for rows in tables(body, first) for row in rows]


def spans(cell: str) -> list[str]:
    return re.findall(r"`([^`]*)`", cell)


def named(cell: str) -> set[str]:
    """The names a first-column cell documents: each backticked span."""
    return set(spans(cell))


#: An identifier inside a backticked span that is not part of an option, a path, a spec or a
#: call (``--sim-seed``, ``tcp://``, ``sim:linear``, ``to_dict()``).
_IDENT = re.compile(r"(?<![\w\-.:/'<])[a-z_][a-z0-9_]*(?![\w\-(:/'>])")


def mentioned(cell: str) -> set[str]:
    """The lowercase identifiers a meaning cell names inside backticks."""
    return {name for span in spans(cell) for name in _IDENT.findall(span)}


def fields_table(page: str, starts: str, first: str = "field") -> dict[str, list[str]]:
    """Field name -> its row, from the tables of one section."""
    rows = {}
    for row in table(section(page, starts), first):
        for name in named(row[0]):
            rows[name] = row
    return rows


# -- what the files hold ------------------------------------------------------------------------


def properties(schema: dict[str, Any]) -> set[str]:
    return set(schema.get("properties", {}))


def record_fields(cls: type) -> set[str]:
    return {f.name for f in dataclasses.fields(cls) if f.name != EXTRA}


def left_out_when_none(cls: type) -> set[str]:
    """The fields of a record written with ``to_json`` dropping None: those that may be None."""
    return {
        f.name
        for f in dataclasses.fields(cls)
        if f.name != EXTRA and (f.default is None or "None" in str(f.type))
    }


def difference(written: set[str], documented: set[str], where: str) -> list[str]:
    return [f"{where}: {name} written, not documented" for name in sorted(written - documented)] + [
        f"{where}: {name} documented, not written" for name in sorted(documented - written)
    ]


def nested(
    rows: dict[str, list[str]], field: str, written: set[str], values: set[str], where: str
) -> list[str]:
    """Compare the fields of a nested object with the names its row's meaning cell gives.
    ``values``: names the cell mentions that are values, not fields."""
    documented = mentioned(rows[field][-1]) - values
    return difference(written, documented, f"{where}.{field}")


def undeclared(schema: dict[str, Any], written: set[str]) -> set[str]:
    """The fields ``written`` that ``schema`` neither declares nor names in its description
    (fields that may be null are described there: Foxglove reads one type per property)."""
    named_in_text = set(re.findall(r"[a-z_][a-z0-9_]*", schema.get("description", "")))
    return written - properties(schema) - named_in_text


# -- the session file ---------------------------------------------------------------------------


def test_the_topic_table_lists_every_channel_with_its_schema() -> None:
    rows = table(section(SESSION_PAGE, "1. Layout"), "topic")
    documented = {(spans(row[0])[0], spans(row[1])[0]) for row in rows}
    written = {(channel.topic, channel.schema_name) for channel in CHANNELS}
    assert sorted(written - documented) == [] and sorted(documented - written) == []
    order = [spans(row[0])[0] for row in rows]
    assert order == [channel.topic for channel in CHANNELS], "section 7 numbers them in order"


def test_the_mcap_metadata_record_lists_its_values() -> None:
    layout = section(SESSION_PAGE, "1. Layout")
    pattern = r"Metadata record\*\* named `prefex` with string values (.*?) \("
    sentence = re.search(pattern, layout, re.S)
    assert sentence is not None
    documented = named(sentence.group(1))
    written = set(metadata_record(SessionMetadata(SessionKind.SESSION, "S1")))
    gaps = difference(written, documented, "the prefex Metadata record")
    assert not gaps, "\n".join(gaps)


def test_metadata_fields_match_the_schema_and_the_record() -> None:
    rows = fields_table(SESSION_PAGE, "3. `/prefex/metadata`")
    written = properties(METADATA_SCHEMA) | record_fields(SessionMetadata) | METADATA_EXTRA
    gaps = difference(written, set(rows), "metadata")
    gaps += nested(rows, "seeds", record_fields(Seeds), set(), "metadata")
    exo_values = {"sim", "tcp", "plugin", "prefex", "validate"}
    gaps += nested(rows, "exo", record_fields(ExoRecord), exo_values, "metadata")
    gaps += nested(
        rows,
        "participant",
        record_fields(ParticipantRecord),
        {"interactive"},
        "metadata",
    )
    gaps += nested(rows, "learner", {"schedule"}, {"auto", "best_profile_information"}, "metadata")
    gaps += nested(rows, "segment", record_fields(SegmentRecord), set(), "metadata")
    gaps += nested(rows, "validation", record_fields(ValidationSource), set(), "metadata")
    gaps += nested(rows, "batch", record_fields(ProfileRecord), set(), "metadata")
    assert not gaps, "\n".join(gaps)


def test_every_declared_metadata_property_is_a_field_the_record_writes() -> None:
    """The schema declares nothing the writer does not write."""
    written = record_fields(SessionMetadata) | METADATA_EXTRA
    assert sorted(properties(METADATA_SCHEMA) - written) == []


def test_every_field_written_is_in_its_channel_schema() -> None:
    """Each field a record writes is declared in its channel's schema or named in its text."""
    metadata = METADATA_SCHEMA["properties"]
    learning = LEARNING_SCHEMA["properties"]
    every_data_field = set().union(*(record_fields(cls) for cls in EVENT_DATA.values()))
    places = {
        "metadata": (METADATA_SCHEMA, record_fields(SessionMetadata) | METADATA_EXTRA),
        "metadata.seeds": (metadata["seeds"], record_fields(Seeds)),
        "metadata.exo": (metadata["exo"], record_fields(ExoRecord)),
        "metadata.participant": (metadata["participant"], record_fields(ParticipantRecord)),
        "metadata.segment": (metadata["segment"], record_fields(SegmentRecord)),
        "event": (EVENT_SCHEMA, {"kind", "data", "device_time_s"}),
        "event.data": (EVENT_SCHEMA["properties"]["data"], every_data_field),
        "learning": (LEARNING_SCHEMA, record_fields(LearningRecord)),
        "learning.stop": (learning["stop"], record_fields(StopRecord)),
        "learning.top_profiles": (learning["top_profiles"]["items"], record_fields(TopProfile)),
    }
    gaps = [
        f"{where}: {name} written, not in the schema"
        for where, (schema, written) in places.items()
        for name in sorted(undeclared(schema, written))
    ]
    assert not gaps, "\n".join(gaps)


def test_event_message_fields_match_the_schema() -> None:
    rows = fields_table(SESSION_PAGE, "4. `/prefex/events`")
    # device_time_s may be null, so the schema describes it in its text, not its properties
    assert "device_time_s" in EVENT_SCHEMA["description"]
    written = properties(EVENT_SCHEMA) | {"device_time_s"}
    gaps = difference(written, set(rows), "event")
    assert not gaps, "\n".join(gaps)


def test_every_event_kind_is_documented_with_its_data() -> None:
    rows = table(section(SESSION_PAGE, "4. `/prefex/events`"), "kind")
    # names in the data cells that are values (or a stream's keys), not data fields
    values = {"familiarization", "trial_a", "gap", "trial_b", "answer", "rest"}
    values |= {"completed", "repeat", "link_lost", "key", "equal", "name", "source_id"}
    values |= {"preferred_first", "perturbed_first"} | {kind.value for kind in EventKind}
    documented_kinds: set[str] = set()
    gaps: list[str] = []
    for row in rows:
        kinds = named(row[0])
        documented_kinds |= kinds
        written = set().union(*(record_fields(EVENT_DATA[EventKind(k)]) for k in kinds))
        documented = mentioned(row[1]) - (values - written)
        gaps += difference(written, documented, f"event {', '.join(sorted(kinds))}")
    gaps += difference({k.value for k in EventKind}, documented_kinds, "event kinds")
    declared = properties(EVENT_SCHEMA["properties"]["data"])
    every_data_field = set().union(*(record_fields(cls) for cls in EVENT_DATA.values()))
    gaps += [f"event data: {name} declared, never written" for name in declared - every_data_field]
    assert not gaps, "\n".join(gaps)
    description = EVENT_SCHEMA["properties"]["kind"]["description"]
    assert sorted(k.value for k in EventKind if k.value not in description) == []


def test_learning_fields_match_the_schema_and_the_record() -> None:
    rows = fields_table(SESSION_PAGE, "5. `/prefex/learning`")
    written = properties(LEARNING_SCHEMA) | record_fields(LearningRecord)
    gaps = difference(written, set(rows), "learning")
    gaps += nested(rows, "fit", record_fields(FitRecord), {"average"}, "learning")
    gaps += nested(rows, "stop", record_fields(StopRecord), set(), "learning")
    gaps += nested(rows, "top_profiles", record_fields(TopProfile), set(), "learning")
    assert not gaps, "\n".join(gaps)


def test_learning_fields_left_out_when_unknown_say_so() -> None:
    """A learning record leaves out a field that is None (LearningRecord.to_json), so the page
    says "left out" for each, and never that one is written as null."""
    rows = fields_table(SESSION_PAGE, "5. `/prefex/learning`")
    optional = left_out_when_none(LearningRecord) & set(rows)
    wrong = [name for name in sorted(optional) if "left out" not in " ".join(rows[name])]
    wrong += [name for name, row in rows.items() if "null" in row[1] and name not in wrong]
    assert not wrong, 'say "left out" (never null): ' + ", ".join(wrong)


def test_telemetry_and_mocap_fields_match_the_schemas() -> None:
    body = section(SESSION_PAGE, "6. Telemetry")
    gaps: list[str] = []
    found = tables(body, "field")
    assert len(found) == 2, "a field table for telemetry, then one for motion capture"
    for rows, block, sample, leg_fields in (
        (found[0], TELEMETRY_BLOCK_SCHEMA, TELEMETRY_SAMPLE_SCHEMA, TELEMETRY_LEG_FIELDS),
        (found[1], MOCAP_BLOCK_SCHEMA, MOCAP_SAMPLE_SCHEMA, MOCAP_LEG_FIELDS),
    ):
        documented = {name for row in rows for name in named(row[0])}
        legs = {"right", "left"}
        written = properties(block) - legs
        for leg in legs:
            # a column that is null until the first heel strike is left undeclared in blocks
            written |= properties(block["properties"][leg]) | {name for name, _ in leg_fields}
            written |= properties(sample["properties"][leg])
        written |= properties(sample) - legs
        gaps += difference(written, documented, block["title"])
    assert not gaps, "\n".join(gaps)


# -- summary.json -------------------------------------------------------------------------------


def test_summary_fields_match_the_schema() -> None:
    top = fields_table(SUMMARY_PAGE, "Top level", "key")
    subject = fields_table(SUMMARY_PAGE, "subjects", "key")
    group = fields_table(SUMMARY_PAGE, "group", "key")
    schema = SUMMARY_SCHEMA["properties"]
    subject_schema = schema["subjects"]["additionalProperties"]["properties"]
    gaps = difference(set(schema), set(top), "summary")
    gaps += difference(set(subject_schema), set(subject), "summary subjects")
    for heading, key in (("comparisons[]", "comparisons"), ("gait_agreement[]", "gait_agreement")):
        rows = fields_table(SUMMARY_PAGE, heading, "key")
        gaps += difference(properties(subject_schema[key]["items"]), set(rows), heading)
    gaps += difference(properties(schema["group"]), set(group), "summary group")
    skipped = properties(schema["inputs"]["properties"]["skipped"]["items"])
    gaps += nested(top, "inputs", properties(schema["inputs"]) | skipped, set(), "summary")
    kinds = {"exo", "interactive", "sim", "tcp"}  # `exo.kind` and the kinds' values
    data_source = properties(subject_schema["data_source"])
    gaps += nested(subject, "data_source", data_source, kinds, "summary subjects")
    # the values of test, alternative and status
    statuses = {"wilcoxon_signed_rank", "two", "ok", "not", "informative", "all", "differences"}
    statuses |= {"zero"}
    pr_test = properties(schema["group"]["properties"]["pr_test"])
    gaps += nested(group, "pr_test", pr_test, statuses, "summary group")
    assert not gaps, "\n".join(gaps)


def test_summary_names_every_kind_of_motion_capture_input() -> None:
    """mocap_source is "session file", "MVNX NAME (...)" or "XDF NAME, ..." (analysis/
    subject_files.py, xdf_import.py) or "none"; inputs.analyzed holds the MVNX and XDF files."""
    top = fields_table(SUMMARY_PAGE, "Top level", "key")
    subject = fields_table(SUMMARY_PAGE, "subjects", "key")
    forms = ("session file", "MVNX", "XDF", "none")
    missing = [form for form in forms if form not in subject["mocap_source"][-1]]
    missing += [kind for kind in ("MVNX", "XDF") if kind not in top["inputs"][-1]]
    assert not missing, "not named: " + ", ".join(missing)
