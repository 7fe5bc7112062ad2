"""``prefex analyze PATHS... --out DIR``: the paper's analysis of session files, as a report.

Exit status: 0 when at least one subject was analyzed (files that could not be used are listed
as ``Skipped: FILE: PROBLEM`` lines on stderr), 1 when nothing could be analyzed.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from ..errors import UsageError
from ..printable import printable
from .common import as_command, fail

if TYPE_CHECKING:  # the analysis (matplotlib) loads only when a command uses it
    from ..analysis.pipeline import AnalysisResult
    from ..analysis.xdf_mocap import XdfOptions


def register(app: typer.Typer) -> None:
    app.command("analyze")(analyze)


def analyze(
    paths: list[Path] = typer.Argument(
        ...,
        metavar="FILE_OR_FOLDER...",
        help="Session and validation files (.mcap), or folders searched recursively for them.",
    ),
    out: Path = typer.Option(
        ...,
        "--out",
        "-o",
        help="Report folder (created): report.html, report.md, summary.json, tables/, figures/.",
    ),
    mvnx: list[str] | None = typer.Option(
        None,
        "--mvnx",
        help="SUBJECT=FILE.mvnx: an XSens "
        "MVNX export for that subject's session (repeat "
        "for several subjects).",
    ),
    workers: int | None = typer.Option(
        None,
        "--workers",
        min=1,
        metavar="<int>",
        help="Processes to use.  [default: the CPU count, up to 4]",
    ),
    xdf: list[str] | None = typer.Option(
        None,
        "--xdf",
        help="SUBJECT=FILE.xdf: a LabRecorder recording with that subject's motion capture "
        "(aligned exactly by prefex's LSL markers when it holds them; repeat for several).",
    ),
    xdf_stream: str | None = typer.Option(
        None, "--xdf-stream", help="The motion-capture stream's name, when not recognized."
    ),
    xdf_channels: str | None = typer.Option(
        None,
        "--xdf-channels",
        help="right_hip=L,left_hip=L,right_knee=L,left_knee=L[,right_contact=L,left_contact=L]: "
        "the stream's channels (label or 0-based number), when not recognized.",
    ),
) -> None:
    """Analyze sessions as in the paper: features, weights, validation, gait, power, PR."""

    with as_command():
        recordings = parse_mvnx_options(mvnx or [])
        lab = parse_recordings(xdf or [], "--xdf", "FILE.xdf")
        both = sorted(set(recordings) & set(lab))
        if both:
            raise UsageError(
                f"--mvnx and --xdf: subject {both[0]} given both; one recording per subject"
            )
        options = None
        if lab:
            from ..analysis.xdf import require_pyxdf
            from ..analysis.xdf_mocap import XdfOptions

            require_pyxdf()
            options = XdfOptions.parse(xdf_stream, xdf_channels)
        result = analyze_with_progress(paths, out, recordings, workers, lab, options)
    if not result.ok:
        raise fail(f"nothing could be analyzed ({len(result.problems)} file(s) skipped)")


def parse_mvnx_options(values: Sequence[str]) -> dict[str, Path]:
    return parse_recordings(values, "--mvnx", "FILE.mvnx")


def parse_recordings(values: Sequence[str], option: str, file_hint: str) -> dict[str, Path]:
    """``SUBJECT=FILE`` values of ``option`` as {subject: path}."""
    recordings: dict[str, Path] = {}
    for value in values:
        subject, sep, file = value.partition("=")
        if not sep or not subject.strip() or not file.strip():
            raise UsageError(f"{option}: expected SUBJECT={file_hint}, got {value!r}")
        if subject.strip() in recordings:
            raise UsageError(f"{option}: subject {subject.strip()} given twice")
        recordings[subject.strip()] = Path(file.strip())
    return recordings


def analyze_with_progress(
    paths: Sequence[Path],
    out: Path,
    mvnx: dict[str, Path] | None = None,
    workers: int | None = None,
    xdf: dict[str, Path] | None = None,
    xdf_options: XdfOptions | None = None,
) -> AnalysisResult:
    """Run the analysis with a progress bar on a terminal; print what was skipped and where
    the report is (plain lines: rich loads only to draw the bar)."""
    from ..analysis.pipeline import analyze_paths

    with _progress() as on_progress:
        result = analyze_paths(list(paths), out, mvnx, on_progress, workers, xdf, xdf_options)
    for line in result.problems:
        typer.echo(printable(f"Skipped: {line}"), err=True)
    for line in result.warnings:
        typer.echo(printable(f"Warning: {line}"), err=True)
    if result.ok and result.report_html is not None:
        subjects = ", ".join(result.subjects)
        typer.echo(
            printable(
                f"Analyzed {len(result.subjects)} subject(s) from "
                f"{len(result.analyzed)} file(s): {subjects}"
            )
        )
        typer.echo(f"Report: {result.report_html}")
        typer.echo(f"Summary: {result.summary_json}; tables and figures in {out}")
    return result


@contextmanager
def _progress() -> Iterator[Callable[[str, int, int], None] | None]:
    """A transient progress bar on stdout when it is a terminal (else no progress at all)."""
    if not sys.stdout.isatty():
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from .common import console

    columns = (
        TextColumn("{task.description:<34}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=console, transient=True) as progress:
        task = progress.add_task("analyzing", total=None)

        def on_progress(what: str, done: int, total: int) -> None:
            progress.update(task, description=what[:34], completed=done, total=total)

        yield on_progress
