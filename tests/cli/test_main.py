"""The ``prefex`` app: every command listed with its own one-line help, the same listing
whether the commands are loaded or stand in, and the process loading the command it runs.
(How long start-up takes is bench/performance/startup.py's, against its budgets, not a test's.)"""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest
import typer
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.cli.main import COMMANDS, command_named, make_app
from tests.support.terminal import REPO

runner = CliRunner()


def _first_paragraph(text: str) -> str:
    return " ".join(text.strip().split("\n\n")[0].split())


def _command(name: str) -> typer.core.TyperCommand | typer.core.TyperGroup:
    group = typer.main.get_group(app)
    command = group.commands[name]
    assert isinstance(command, typer.core.TyperCommand | typer.core.TyperGroup)
    return command


@pytest.mark.parametrize("entry", COMMANDS, ids=lambda e: e.name)
def test_each_listed_help_is_the_commands_own(entry) -> None:
    assert entry.summary == _first_paragraph(_command(entry.name).help or "")


def test_every_registered_command_is_listed_under_its_module() -> None:
    listed = {(e.module, e.name) for e in COMMANDS}
    registered = set()
    for module_name in sorted({e.module for e in COMMANDS}):
        module = importlib.import_module(f"prefex_cli.cli.{module_name}")
        private = typer.Typer()
        module.register(private)
        registered |= {(module_name, n) for n in typer.main.get_group(private).commands}
    assert registered == listed


def _listing(of: typer.Typer) -> list[str]:
    result = runner.invoke(of, ["--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0
    return result.output.split("Commands:")[1].split("\n")


def test_help_lists_every_command_whole_loaded_or_not() -> None:
    """The listing of the app with every command loaded and of the one ``prefex --help``
    runs (every command a stand-in) are the same lines, each the command's own summary."""
    listing = " ".join(" ".join(_listing(app)).split())
    for entry in COMMANDS:
        assert f" {entry.name} {entry.summary}" in f" {listing}", entry.name
    assert _listing(make_app(())) == _listing(app)


def test_a_typo_gets_a_suggestion() -> None:
    typo = runner.invoke(make_app(()), ["analize"])
    assert typo.exit_code == 2
    assert "Did you mean 'analyze'?" in typo.output


def test_the_command_run_is_the_first_word_naming_one() -> None:
    assert command_named(["--debug", "inspect", "run"]) == "inspect"
    assert command_named(["--help"]) is None
    assert command_named(["analize"]) is None


def test_the_process_runs_the_command_it_loaded() -> None:
    """The real process: a command's own help (not its stand-in's), --version, a typo."""

    def prefex(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "prefex_cli", *args],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=120,
        )

    shown = prefex("inspect", "--help")
    assert shown.returncode == 0 and "Usage: python -m prefex_cli inspect" in shown.stdout
    assert "FILE" in shown.stdout
    assert prefex("--version").stdout.startswith("prefex ")
    typo = prefex("analize")
    assert typo.returncode == 2
    assert typo.stderr == (
        "Error: analize: no such command; did you mean analyze? (prefex --help lists them)\n"
    )
