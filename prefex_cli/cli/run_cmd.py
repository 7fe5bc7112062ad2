"""``prefex run SCRIPT.yaml``: a whole study day from one script."""

from __future__ import annotations

import shlex
from dataclasses import replace
from pathlib import Path

import typer
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from ..clock import Clock
from ..errors import SessionAborted, UsageError
from ..session.script import Step, StepHooks, load_script, run_script
from .common import as_command, console
from .session_cmd import LiveOptionCommand, foxglove_option, frontend, live_address


def register(app: typer.Typer) -> None:
    app.command("run", cls=LiveOptionCommand)(run_study)


def run_study(
    script: Path = typer.Argument(
        ...,
        metavar="SCRIPT",
        help="The study script (for example protocols/ramella2024-day.yaml).",
    ),
    out_dir: Path | None = typer.Option(
        None,
        "--out-dir",
        "-o",
        help="Where the day's files go, its report too (a relative analyze out goes under "
        "it).  [default: the script's out_dir]",
    ),
    continue_: bool = typer.Option(
        False,
        "--continue",
        help="Continue a day that was stopped: finished steps are skipped, an unfinished "
        "session is resumed, an unfinished validation is walked again.",
    ),
    foxglove: str | None = foxglove_option(),
) -> None:
    """Run a study script: familiarize, session, rest, validate, analyze, in its order.

    Each step is announced when it starts and its result printed when it ends. Stopped (Q,
    Ctrl-C, a crash), the same command with --continue carries on where the day stopped.
    """
    with as_command():
        study = load_script(script, out_dir)
        if foxglove is not None:  # every session and validation step serves the live view
            study = replace(study, base=replace(study.base, foxglove=live_address(foxglove)))
        total = len(study.steps)
        again = " ".join(
            ["prefex run", shlex.quote(str(script))]
            + ([f"--out-dir {shlex.quote(str(out_dir))}"] if out_dir is not None else [])
            + ["--continue"]
        )
        existing = study.existing_files()
        if existing and not continue_:
            raise UsageError(
                f"{existing[0]} already exists: this day was run before. To carry on where it "
                f"stopped (finished steps skipped): {again}; to run it again from the start, "
                "give another --out-dir or move its files away"
            )

        def label(index: int, step: Step) -> str:
            return f"[{index + 1}/{total}] {step.kind.value}"

        hooks = StepHooks(
            started=lambda i, step, note: console.print(f"{label(i, step)}: {note}", markup=False),
            finished=lambda i, step, result: console.print(
                f"{label(i, step)} done: {result}", markup=False
            ),
            rest=_rest,
            analyze=_analyze,
        )
        try:
            written = run_script(study, frontend, hooks, continuing=continue_)
        except SessionAborted as stopped:
            raise SessionAborted(
                f"{_first_sentences(str(stopped))} To continue the day: {again}"
            ) from None
        console.print("Wrote " + ", ".join(str(p) for p in written), markup=False)


def _rest(seconds: float, clock: Clock) -> None:
    """The rest with a countdown (Ctrl-C stops the day; --continue skips the finished steps)."""
    columns = (TextColumn("resting"), BarColumn(), TimeRemainingColumn())
    quiet = not console.is_terminal
    with Progress(*columns, console=console, transient=True, disable=quiet) as progress:
        task = progress.add_task("rest", total=seconds)
        end = clock.now_s() + seconds
        while (now := clock.now_s()) < end:
            clock.sleep_until(min(end, now + 0.2))
            progress.update(task, completed=seconds - max(0.0, end - clock.now_s()))


def _analyze(paths: list[Path], out: Path) -> str:
    from .analyze_cmd import analyze_with_progress

    result = analyze_with_progress(paths, out)
    return f"{len(result.subjects)} subject(s); {result.report_html or out}"


def _first_sentences(message: str) -> str:
    """A session's stop message without its own resume line (the script has its own)."""
    head, _, _ = message.partition(" To continue:")
    return head
