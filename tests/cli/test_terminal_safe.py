"""Terminal-safe output: a subject name with a newline, an escape sequence or a bidirectional
override is shown escaped, never raw, in inspect, --resume, analyze and error lines."""

from __future__ import annotations

from pathlib import Path

from prefex_cli.printable import printable
from tests.support.study_day import FAST_PROTOCOL, SEEDS, prefex

HOSTILE = "P7\nError: forged line\x1b[2J\x07\u202eevil\tend"
SHOWN = "P7\\nError: forged line\\x1b[2J\\x07\\u202eevil\\tend"


def test_printable_escapes_controls_and_keeps_every_other_character() -> None:
    assert printable(HOSTILE) == SHOWN
    assert printable("Zoë 张伟 🦿 café") == "Zoë 张伟 🦿 café"
    assert printable("\x00\x7f\x9b\u2066") == "\\x00\\x7f\\x9b\\u2066"
    assert printable("") == ""


def test_a_hostile_subject_name_is_escaped_wherever_it_is_shown(tmp_path: Path) -> None:
    protocol = tmp_path / "p.yaml"
    protocol.write_text(FAST_PROTOCOL)
    first = tmp_path / "h.mcap"
    run = prefex(
        "session", "-p", protocol, "--subject", HOSTILE, *SEEDS, "--fast", "-o", first,
        failpoint="learned:1",
    )  # fmt: skip
    assert run.killed
    inspected = prefex("inspect", first)
    assert f"Subject:     {SHOWN}\n" in inspected.stdout
    assert "\x1b" not in inspected.stdout and "\u202e" not in inspected.stdout
    resumed = prefex("session", "--resume", first, "--out", tmp_path / "h-2.mcap")
    assert resumed.returncode == 0, resumed.stderr
    assert f"Resuming {SHOWN}'s session: 1 answer replayed" in resumed.stdout
    refused = prefex("session", "--resume", first, "--out", tmp_path / "h-3.mcap")
    assert refused.stderr.count("\n") == 1 and refused.stderr.startswith("Error: ")
    analyzed = prefex("analyze", tmp_path, "--out", tmp_path / "report")
    assert analyzed.returncode == 0, analyzed.stderr
    assert f"Analyzed 1 subject(s) from 2 file(s): {SHOWN}\n" in analyzed.stdout
    # prefex's own lines (matplotlib's warnings about glyphs the figures' font lacks are not)
    said = [line for line in analyzed.stderr.splitlines() if line.startswith("Warning: ")]
    for text in (inspected.stdout, resumed.stdout, analyzed.stdout, *said):
        assert "\x1b" not in text and "\x07" not in text and "\u202e" not in text
