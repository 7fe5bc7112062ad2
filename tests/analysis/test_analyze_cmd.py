"""``prefex analyze`` on good and broken files: one line per unusable file, never a traceback,
exit 0 when anything could be analyzed."""

from __future__ import annotations

import json
from pathlib import Path

import orjson
import pytest
from mcap.writer import Writer
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.log.channels import METADATA_RECORD, METADATA_TOPIC
from prefex_cli.log.reader import read_session

runner = CliRunner()


def newer_format_file(path: Path) -> Path:
    """A file as a future prefex (format 2) would write it."""
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="prefex 9.0.0")
        schema = writer.register_schema("prefex.Metadata", "jsonschema", b'{"type":"object"}')
        channel = writer.register_channel(METADATA_TOPIC, "json", schema)
        writer.add_message(
            channel, 1, orjson.dumps({"format_version": 2, "kind": "session", "subject": "S9"}), 1
        )
        writer.add_metadata(
            METADATA_RECORD,
            {"format_version": "2", "kind": "session", "subject": "S9", "segment_index": "0"},
        )
        writer.finish()
    return path


def test_broken_files_are_skipped_with_one_line_each(files_copy) -> None:
    folder = files_copy.folder
    empty = folder / "empty.mcap"
    empty.write_bytes(b"")
    text = folder / "notes.mcap"
    text.write_text("walked fine today\n")
    newer = newer_format_file(folder / "future.mcap")
    s2 = files_copy.sessions[1]
    s2.write_bytes(s2.read_bytes()[: int(s2.stat().st_size * 0.55)])  # a crash mid-session
    out = folder.parent / "report"
    result = runner.invoke(app, ["analyze", str(folder), "--out", str(out), "--workers", "1"])
    assert result.exit_code == 0, result.output
    lines = result.stderr.splitlines()
    assert lines == [
        f"Skipped: {empty}: the file is empty (0 bytes)",
        f"Skipped: {newer}: written by a newer prefex (format 2); this prefex reads format 1",
        f"Skipped: {text}: not an MCAP file (it does not start with the MCAP magic bytes)",
        f"Warning: {s2}: its end was lost (cut short by a crash, or damaged); analyzing what "
        "was recorded",
    ]
    assert "Traceback" not in result.output
    assert result.stdout.splitlines()[0] == "Analyzed 2 subject(s) from 4 file(s): S1, S2"
    assert result.stdout.splitlines()[1] == f"Report: {out / 'report.html'}"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["subjects"]["S2"]["truncated"] is True
    assert 0 < len(summary["subjects"]["S2"]["comparisons"]) < 4
    assert {s["file"] for s in summary["inputs"]["skipped"]} == {str(empty), str(newer), str(text)}


def test_nothing_usable_exits_1(tmp_path: Path) -> None:
    empty = tmp_path / "a.mcap"
    empty.write_bytes(b"")
    result = runner.invoke(
        app, ["analyze", str(empty), str(tmp_path / "b.mcap"), "--out", str(tmp_path / "out")]
    )
    assert result.exit_code == 1
    assert result.stderr.splitlines() == [
        f"Skipped: {empty}: the file is empty (0 bytes)",
        f"Skipped: {tmp_path / 'b.mcap'}: no such file or folder",
        "Error: nothing could be analyzed (2 file(s) skipped)",
    ]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("S1", "--mvnx: expected SUBJECT=FILE.mvnx, got 'S1'"),
        ("=x.mvnx", "--mvnx: expected SUBJECT=FILE.mvnx, got '=x.mvnx'"),
    ],
)
def test_bad_mvnx_option(tmp_path: Path, value: str, message: str) -> None:
    result = runner.invoke(
        app, ["analyze", str(tmp_path), "--out", str(tmp_path / "o"), "--mvnx", value]
    )
    assert result.exit_code == 1 and result.stderr == f"Error: {message}\n"


def test_unreadable_mvnx_is_skipped_and_the_session_still_analyzed(files_copy) -> None:
    bad = files_copy.folder.parent / "s1.mvnx"
    bad.write_text("<mvnx><subject")
    out = files_copy.folder.parent / "out"
    result = runner.invoke(
        app,
        [
            "analyze",
            str(files_copy.sessions[0]),
            "--out",
            str(out),
            "--mvnx",
            f"S1={bad}",
            "--workers",
            "1",
        ],
    )
    assert result.exit_code == 0, result.output
    (line,) = result.stderr.splitlines()
    assert line.startswith(f"Skipped: {bad}: not a readable MVNX file (")
    assert (out / "report.html").stat().st_size > 10_000


def _foreign(path: Path, topic: str, message: dict[str, object]) -> Path:
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="another tool")
        schema = writer.register_schema("x", "jsonschema", b'{"type":"object"}')
        channel = writer.register_channel(topic, "json", schema)
        writer.add_message(channel, 1, orjson.dumps(message), 1)
        writer.finish()
    return path


def test_files_that_hold_no_session_and_corrupt_records_are_named(files_copy) -> None:
    folder = files_copy.folder
    bare = _foreign(folder / "bare.mcap", METADATA_TOPIC, {"format_version": 1, "kind": "session"})
    other = _foreign(folder / "robot.mcap", "/tf", {"x": 1.0})
    metadata = read_session(files_copy.sessions[0], telemetry=False).metadata.to_json()
    metadata["subject"], metadata["segment"]["session_id"] = "S9", "broken"
    broken = folder / "broken.mcap"
    with broken.open("wb") as stream:
        writer = Writer(stream)
        writer.start()
        schema = writer.register_schema("x", "jsonschema", b'{"type":"object"}')
        meta = writer.register_channel(METADATA_TOPIC, "json", schema)
        events = writer.register_channel("/prefex/events", "json", schema)
        writer.add_message(meta, 1, orjson.dumps(metadata), 1)
        writer.add_message(events, 2, b'{"kind": "answer", "data": {"comparison": 1,', 2)
        writer.finish()
    out = folder.parent / "report"
    result = runner.invoke(app, ["analyze", str(folder), "--out", str(out), "--workers", "1"])
    assert result.exit_code == 0, result.output
    lines = result.stderr.splitlines()
    assert (
        f"Skipped: {bare}: corrupt record: metadata.subject: expected a value (the field is "
        "required), got nothing" in lines
    )
    assert (
        f"Skipped: {other}: an MCAP file without prefex session metadata (no "
        "/prefex/metadata message): not a prefex session file" in lines
    )
    assert f"Skipped: {broken}: corrupt record: a /prefex/events message is not valid JSON" in (
        lines
    )
    assert not any("earlier session" in line for line in lines)
