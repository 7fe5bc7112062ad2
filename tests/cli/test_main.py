"""The lazily loading ``prefex`` group: every command listed with its own one-line help, and each
command importing only what it uses (checked with ``python -X importtime``, not with timings)."""

from __future__ import annotations

import importlib

import pytest
import typer
from typer.testing import CliRunner

from prefex_cli.cli.main import COMMANDS, app, load_command
from tests.support.imports import imported_modules

runner = CliRunner()


def _first_paragraph(text: str) -> str:
    return " ".join(text.strip().split("\n\n")[0].split())


@pytest.mark.parametrize("entry", COMMANDS, ids=lambda e: e.name)
def test_each_listed_help_is_the_commands_own(entry) -> None:
    command = load_command(entry.name)
    assert entry.summary == _first_paragraph(command.help or "")


def test_every_registered_command_is_listed_under_its_module() -> None:
    listed = {(e.module, e.name) for e in COMMANDS}
    registered = set()
    for module_name in sorted({e.module for e in COMMANDS}):
        module = importlib.import_module(f"prefex_cli.cli.{module_name}")
        private = typer.Typer()
        module.register(private)
        registered |= {(module_name, n) for n in typer.main.get_group(private).commands}
    assert registered == listed


def _assert_lists_every_command() -> None:
    result = runner.invoke(app, ["--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0
    listing = " ".join(result.output.split("Commands:")[1].split())  # lines wrap at 80
    for entry in COMMANDS:
        assert f" {entry.name} {entry.summary}" in f" {listing}", entry.name


def test_help_lists_every_command_and_a_typo_gets_a_suggestion() -> None:
    _assert_lists_every_command()
    typo = runner.invoke(app, ["analize"])
    assert typo.exit_code == 2
    assert "Did you mean 'analyze'?" in typo.output


def test_help_lists_the_same_lines_after_commands_ran_in_the_process() -> None:
    """A loaded command replaces its listed stand-in; its line must stay whole, not be its
    docstring cut to the width (the suite runs commands in process before listing them)."""
    for entry in COMMANDS:
        assert runner.invoke(app, [entry.name, "--help"]).exit_code == 0, entry.name
    _assert_lists_every_command()


def test_help_imports_no_command_and_no_numpy() -> None:
    modules = imported_modules("--help")
    ours = {m for m in modules if m.startswith("prefex_cli")}
    assert ours == {"prefex_cli", "prefex_cli.cli", "prefex_cli.cli.main"}
    assert "numpy" not in modules


def test_protocol_check_loads_neither_the_learner_nor_the_analysis() -> None:
    modules = imported_modules("protocol", "check", "protocols/demo.yaml")
    assert "prefex_cli.protocol" in modules
    for heavy in (
        "scipy",
        "matplotlib",
        "mcap",
        "prefex_cli.learning.likelihood",
        "prefex_cli.records.session",  # a protocol needs no session records
        "prefex_cli.records.events",
        "prefex_cli.session",
        "prefex_cli.exo",
        "prefex_cli.analysis",
        "prefex_cli.cli.demo_cmd",
    ):
        assert heavy not in modules, heavy


def test_inspect_loads_neither_numpy_nor_rich() -> None:
    """A finished file is read through its summary (the mcap library parses the records: one
    MCAP parser), its records without the telemetry (no numpy arrays), and the report is plain
    lines: no numpy, no rich console. A session and a validation file."""
    modules = imported_modules(
        "inspect", "sample_sessions/S1-session.mcap", "sample_sessions/S1-validation.mcap"
    )
    assert {"prefex_cli.log.inspect", "prefex_cli.log.chain"} <= modules
    for heavy in ("numpy", "rich", "rich.console", "scipy", "matplotlib"):
        assert heavy not in modules, heavy
