"""``prefex demo``: a simulated study day for several subjects, then the report."""

from __future__ import annotations

import time
from pathlib import Path

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from ..demo import DemoResult, demo_subjects, prepare_folder, run_demo
from .common import as_command, console, protocol_option


def register(app: typer.Typer) -> None:
    app.command("demo")(demo)


def demo(
    out: Path = typer.Option(
        Path("prefex-demo"),
        "--out",
        "-o",
        help="Folder for the session files (sessions/) and the report (report/).",
    ),
    subjects: int = typer.Option(
        6, "--subjects", "-n", min=1, max=40, metavar="<int>", help="Simulated subjects (1-40)."
    ),
    protocol: Path | None = typer.Option(
        None, "--protocol", "-p", help="Protocol file.  [default: the paper's]"
    ),
    jobs: int = typer.Option(
        2, "--jobs", "-j", min=1, metavar="<int>", help="Subjects simulated in parallel."
    ),
    seed: int = typer.Option(0, "--seed", help="Base seed of the subjects."),
    report: bool = typer.Option(
        True,
        "--report/--no-report",
        help="Analyze the sessions into a report (--no-report: only write the session files).",
    ),
    overwrite: bool = typer.Option(
        False, "--overwrite", help="Replace the files of an earlier run in --out."
    ),
) -> None:
    """A simulated study day for several subjects, then the paper's analysis of them all.

    Subjects with different gaits and preferences walk the session and its validation on the
    fast clock, in parallel; the report is written to OUT/report.
    """

    with as_command():
        spec = protocol_option(protocol)
        cohort = demo_subjects(subjects, seed)
        sessions = out if not report else out / "sessions"
        prepare_folder(sessions, out / "report" if report else None, overwrite)
        started = time.perf_counter()
        columns = (
            TextColumn("{task.description:<34}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
        )
        with Progress(*columns, console=console, transient=True) as progress:
            task = progress.add_task(f"{len(cohort)} simulated subjects", total=len(cohort))

            def done(result: DemoResult) -> None:
                progress.advance(task)
                progress.console.print(_line(result), markup=False)

            run_demo(spec, cohort, sessions, jobs, done)
        console.print(
            f"{len(cohort)} subjects simulated in {time.perf_counter() - started:.1f} "
            f"s; session files in {sessions}",
            markup=False,
        )
        if report:
            from .analyze_cmd import analyze_with_progress

            analyze_with_progress([sessions], out / "report", workers=jobs)
        console.print(f"Done in {time.perf_counter() - started:.1f} s.", markup=False)


def _line(result: DemoResult) -> str:
    checks = ", ".join(
        f"{group} {'yes' if all(v) else 'no'}" for group, v in result.validated.items()
    )
    return (
        f"{result.subject.subject} ({result.subject.participant.value}): preferred "
        f"#{result.preferred_id}; validation: {checks}"
    )
