"""`prefex inspect`: the exact report for a finished file and for one cut by a crash."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from typer.testing import CliRunner

from prefex_cli.answers import Answer
from prefex_cli.cli.app import app
from prefex_cli.log.writer import SessionWriter
from prefex_cli.records.events import SessionEnd, ValidationResult, ValidationTrial
from prefex_cli.records.session import SessionKind, ValidationSource
from tests.support.synthetic_log import ORIGIN_NS, synthetic_metadata

from .conftest import SMALL, Written

runner = CliRunner()

PREFERRED = {
    3: "profile 3 (extension_peak_torque 6.7 Nm, extension_peak_time 19.4 %GC, "
    "extension_rise_time 12.8 %GC, flexion_peak_torque 7.5 Nm, flexion_peak_time 61.7 %GC, "
    "flexion_rise_time 10.0 %GC)",
    4: "profile 4 (extension_peak_torque 6.2 Nm, extension_peak_time 18.6 %GC, "
    "extension_rise_time 15.5 %GC, flexion_peak_torque 5.1 Nm, flexion_peak_time 62.7 %GC, "
    "flexion_rise_time 17.3 %GC)",
}


def _head(path: Path, duration_s: float, state: str, answered: int, preferred: int) -> list[str]:
    return [
        f"File:        {path} ({path.stat().st_size / 1e6:.1f} MB)",
        "Format:      prefex session file, format 1, written by prefex 0.1.0",
        "Subject:     S1",
        "Created:     2024-01-01T00:00:00Z",
        f"Duration:    {duration_s:.1f} s of log time",
        f"State:       {state}",
        f"Comparisons: {answered} of 3 answered in this file",
        f"Preferred:   {PREFERRED[preferred]}",
        "Channels:",
    ]


def _channels(
    events: int, learning: int, blocks: int, samples: int, frames: int, copied: int
) -> list[str]:
    """The channel lines; ``copied``: the answer-bearing events, each copied on its own topic
    as the metadata and every learning record are."""
    return [
        "  /prefex/metadata             1 messages",
        f"  /prefex/events           {events:>5} messages",
        f"  /prefex/learning         {learning:>5} messages",
        f"  /exo/telemetry_block     {blocks:>5} messages",
        f"  /exo/telemetry           {samples:>5} messages",
        f"  /mocap/frames_block      {frames:>5} messages",
        f"  /mocap/frames            {samples:>5} messages",
        "  /prefex/metadata/copy        1 messages",
        f"  /prefex/events/copy      {copied:>5} messages",
        f"  /prefex/learning/copy    {learning:>5} messages",
    ]


ANSWERS = [
    "Answers:",
    "    1. 2 vs 3: B (profile 3)",
    "    2. 4 vs 5: equal",
    "    3. 6 vs 7: A (profile 6)",
]


def test_inspect_a_finished_file(small_file: Path) -> None:
    result = runner.invoke(app, ["inspect", str(small_file)])
    assert result.exit_code == 0, result.output
    assert result.output.splitlines() == [
        *_head(small_file, 18.0, "complete", 3, 3),
        *_channels(29, 3, 180, 450, 39, 4),  # 3 answers and the session's end
        *ANSWERS,
    ]


def test_inspect_a_file_cut_by_a_crash(tmp_path: Path, small_session: Written) -> None:
    path = tmp_path / "crashed.mcap"
    path.write_bytes(small_session.data[: small_session.learning_ends[1] + 2000])
    result = runner.invoke(app, ["inspect", str(path)])
    assert result.exit_code == 0, result.output
    state = (
        "truncated: the writer did not finish the file (a crash?); everything up to the "
        "last flush was read"
    )
    head = _head(path, 12.0, state, 2, 4)
    resume = f"prefex session --resume {path} --out {tmp_path / 'crashed-2.mcap'}"
    assert (
        result.output.splitlines()
        == [
            *head[:7],
            f"Resume:      {resume}",  # an unfinished session says how to continue it
            *head[7:],
            *_channels(19, 2, 120, 300, 26, 2),  # 2 answers
            *ANSWERS[:3],
        ]
    )


def test_inspect_errors_are_one_line(tmp_path: Path) -> None:
    result = runner.invoke(app, ["inspect", str(tmp_path / "none.mcap")])
    assert result.exit_code == 1
    assert result.output == f"Error: {tmp_path / 'none.mcap'}: no such file\n"
    (tmp_path / "notes.txt").write_text("hello")
    result = runner.invoke(app, ["inspect", str(tmp_path / "notes.txt")])
    assert result.exit_code == 1
    assert result.output == (
        f"Error: {tmp_path / 'notes.txt'}: not an MCAP file (it does not "
        "start with the MCAP magic bytes)\n"
    )


def test_inspect_a_validation_file(tmp_path: Path) -> None:
    metadata = synthetic_metadata(SMALL, kind=SessionKind.VALIDATION)
    preferred = metadata.batch[3].feature_map()
    metadata = replace(metadata, validation=ValidationSource("s1.mcap", 3, preferred))
    path = tmp_path / "s1-val.mcap"
    at = ORIGIN_NS
    with SessionWriter.create(path, metadata) as writer:
        writer.event(ValidationTrial(0, "peak_torques", 1, 3, 2000, "preferred_first"), at + 10**9)
        writer.event(ValidationResult(0, "peak_torques", 1, Answer.A, True), at + 50 * 10**9)
        writer.event(ValidationResult(1, "rise_times", -1, Answer.EQUAL, None), at + 99 * 10**9)
        writer.event(SessionEnd(True, 3), at + 100 * 10**9)
    result = runner.invoke(app, ["inspect", str(path)])
    assert result.exit_code == 0, result.output
    assert result.output.splitlines() == [
        f"File:        {path} (0.0 MB)",
        "Format:      prefex validation file, format 1, written by prefex 0.1.0",
        "Subject:     S1",
        "Created:     2024-01-01T00:00:00Z",
        "Duration:    100.0 s of log time",
        "State:       complete",
        f"Preferred:   {PREFERRED[3]}",
        "Channels:",
        *[
            line if "/prefex/events " not in line else "  /prefex/events               4 messages"
            for line in _channels(0, 0, 0, 0, 0, 3)  # 2 results and the session's end
        ],
        "Validation:",
        "  peak_torques +: A, preferred chosen",
        "  rise_times -: equal, about equal",
    ]


def test_a_file_missing_only_its_last_byte_is_truncated(
    tmp_path: Path, small_session: Written
) -> None:
    path = tmp_path / "short.mcap"
    path.write_bytes(small_session.data[:-1])
    result = runner.invoke(app, ["inspect", str(path)])
    assert result.exit_code == 0, result.output
    assert "State:       truncated: the writer did not finish the file" in result.output
