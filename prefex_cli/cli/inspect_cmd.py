"""``prefex inspect FILE.mcap``: what a session file holds, also after a crash."""

from __future__ import annotations

from pathlib import Path

import typer

from ..log.inspect import inspect_file, inspection_lines
from ..printable import printable
from .common import as_command


def register(app: typer.Typer) -> None:
    app.command("inspect")(inspect)


def inspect(
    paths: list[Path] = typer.Argument(
        ..., metavar="FILE...", help="Session or validation files (.mcap)."
    ),
) -> None:
    """Show what session files hold, also after a crash.

    Subject, channels, message counts, duration, the answers and the preferred profile, and the
    whole session a segment belongs to; a file cut short by a crash is read as far as it is
    complete. Several files are shown one after the other.
    """
    with as_command():  # plain lines as they are: no rich console to load
        for number, path in enumerate(paths):
            if number:
                typer.echo("")
            for line in inspection_lines(inspect_file(path)):
                typer.echo(printable(line))
