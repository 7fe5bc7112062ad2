"""What ``--help`` and a mistyped command line tell the user: each command's own keys, whole
summaries in every listing, one way of writing defaults and metavars, and usage errors in
prefex's ``Error: <option>: <expected>`` style (from the real ``main``, as a shell runs it)."""

from __future__ import annotations

import re
import sys

import pytest
import typer
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.cli.main import main

runner = CliRunner()


def _help(*words: str, columns: int = 100) -> str:
    result = runner.invoke(app, [*words, "--help"], env={"COLUMNS": str(columns)})
    assert result.exit_code == 0, result.output
    return result.output


def _every_command() -> list[tuple[str, ...]]:
    found: list[tuple[str, ...]] = []

    def walk(command: object, words: tuple[str, ...]) -> None:
        subcommands = getattr(command, "commands", None)
        if subcommands is None:
            found.append(words)
            return
        for name, sub in subcommands.items():
            walk(sub, (*words, name))

    walk(typer.main.get_group(app), ())
    return found


def test_validate_help_names_only_validate_s_keys() -> None:
    shown = " ".join(_help("validate").split())
    assert "--resume" not in shown and "familiarization" not in shown
    assert "Keys during a validation: A / B" in shown
    assert "Q stop safely (the file is closed; validate again with a new --out)." in shown
    session = " ".join(_help("session").split())
    assert "--resume continues), S skip the familiarization walk." in session


@pytest.mark.parametrize("group", [(), ("protocol",), ("exo",)], ids=["prefex", "protocol", "exo"])
def test_listings_show_every_summary_whole_at_80_columns(group: tuple[str, ...]) -> None:
    listing = _help(*group, columns=80).split("Commands:")[1]
    assert "..." not in listing, listing
    if group == ("protocol",):
        flat = " ".join(listing.split())
        assert (
            "check Validate a protocol file against every documented range, and summarize it."
            in flat
        )


def test_defaults_and_metavars_are_written_one_way() -> None:
    """A default is the help's last words, ``[default: ...]``; a value's metavar is its kind
    in angle brackets (``<int>``, never ``<int range>``); no "(default: ...)" in the prose."""
    commands = _every_command()
    assert len(commands) >= 14
    for words in commands:
        shown = " ".join(_help(*words, columns=200).split())
        assert "range>" not in shown, words
        assert "(default" not in shown and "; default" not in shown, words
        assert shown.count("default:") == shown.count("[default:"), words
        for metavar in re.findall(r"--[\w-]+ (<[^>]*>)", shown):
            assert re.fullmatch(r"<[a-z|]+>", metavar), (words, metavar)


def _run(capsys: pytest.CaptureFixture[str], *words: str) -> tuple[int, str]:
    saved = sys.argv
    sys.argv = ["prefex", *words]
    try:
        with pytest.raises(SystemExit) as exited:
            main()
    finally:
        sys.argv = saved
    return int(exited.value.code or 0), capsys.readouterr().err


@pytest.mark.parametrize(
    "words, line",
    [
        (
            ["simulate", "--participants", "0"],
            "Error: --participants: expected a whole number of at least 1, got 0",
        ),
        (
            ["simulate", "-n", "many"],
            "Error: --participants: expected a whole number of at least 1, got 'many'",
        ),
        (["simulate", "--beta", "high"], "Error: --beta: expected a number, got 'high'"),
        (["demo", "-n", "99"], "Error: --subjects: expected a whole number from 1 to 40, got 99"),
        (["batch", "--format", "xml"], "Error: --format: expected one of json, csv, got 'xml'"),
        (["session"], "Error: --out: expected a value (a required option)"),
        (["inspect"], "Error: FILE...: expected a value (a required argument)"),
        (["validate", "--out", "v.mcap"], "Error: SESSION: expected a value (a required argument)"),
        (
            ["session", "-o", "s.mcap", "--sim-sed", "3"],
            "Error: --sim-sed: no such option; did you mean --seed or --sim-beta or --sim-seed?",
        ),
        (
            ["analize"],
            "Error: analize: no such command; did you mean analyze? (prefex --help lists them)",
        ),
        (
            ["inspect", "a.mcap", "--", "--x"],
            None,  # (a file named --x: inspect reads it, no usage error)
        ),
    ],
)
def test_usage_errors_are_one_line_in_prefex_s_words(
    capsys: pytest.CaptureFixture[str], words: list[str], line: str | None
) -> None:
    code, err = _run(capsys, *words)
    if line is None:
        assert code == 1 and err.startswith("Error: a.mcap: no such file")
        return
    assert (code, err) == (2, line + "\n")
