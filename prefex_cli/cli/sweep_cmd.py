"""``prefex sweep``: a study design by simulation, on Dask, resumable."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.progress import BarColumn, Progress, ProgressColumn, Task, TextColumn
from rich.table import Table
from rich.text import Text

from ..errors import UsageError
from .common import as_command, compact_table, console, err_console

if TYPE_CHECKING:
    from ..sweep.cell_estimates import CellSummary
    from ..sweep.runners import SweepProgress
    from ..sweep.sweep_file import SweepSpec


def register(app: typer.Typer) -> None:
    app.command("sweep")(sweep_command)


def sweep_command(
    sweep_file: Path = typer.Argument(
        ..., metavar="SWEEP.yaml", help="The sweep file (protocols/ramella2024-sweep.yaml)."
    ),
    out: Path = typer.Option(
        ...,
        "--out",
        "-o",
        help="Folder of the results; run the same command again to continue an interrupted "
        "sweep (cells already computed are kept).",
    ),
    scheduler: str | None = typer.Option(
        None,
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="A Dask scheduler the lab already runs (its workers need this prefex installed);  "
        "[default: a local cluster on this machine]",
    ),
    workers: int = typer.Option(
        0,
        "--jobs",
        "-j",
        min=0,
        metavar="<int>",
        help="Worker processes of the local cluster (0: one per core).",
    ),
    serial: bool = typer.Option(
        False, "--serial", help="Run everything in this process, without Dask (same results)."
    ),
    participants: int | None = typer.Option(
        None,
        "--participants",
        "-n",
        min=1,
        metavar="<int>",
        help="Simulated participants per cell instead of the file's: a first look with few, "
        "then the full count in the same folder computes only the new ones.",
    ),
    connect_timeout: float = typer.Option(
        10.0,
        "--connect-timeout",
        min=0.1,
        metavar="<float>",
        help="Seconds to wait for the scheduler and its first worker.",
    ),
) -> None:
    """Design a study by simulation on Dask: how many comparisons reach a target accuracy.

    Every combination of the sweep file's settings (participant models, rationality,
    acquisitions, stopping rules, batch sizes, comparisons) is simulated with many
    participants, then DIR/report.html and DIR/summary.json give top-1, regret, alignment and
    calibration after each comparison with their standard errors, and the comparisons needed
    to reach the file's target. Results do not depend on where or how the work ran; an
    interrupted sweep continues where it stopped (docs/sweep.md)."""
    with as_command():
        if serial and scheduler is not None:
            raise UsageError("--serial and --scheduler exclude each other; give one")
        try:
            from ..sweep.cell_estimates import summarize, summary_document
            from ..sweep.report_html import write_report
            from ..sweep.runners import DaskCluster, SerialRunner, participants_on_disk, run_sweep
            from ..sweep.store import open_store
            from ..sweep.sweep_file import load_sweep
        except ImportError as exc:
            raise UsageError(
                f"prefex sweep needs the sweep extra ({exc.name} is missing): "
                "pip install 'prefex[sweep]'"
            ) from None
        spec = load_sweep(sweep_file, participants)
        runs = sum(cell.participants for cell in spec.cells)
        console.print(
            f"Sweep {spec.name}: {len(spec.cells)} cell(s) x {spec.participants} simulated "
            f"participants ({runs} runs), results in {out}",
            markup=False,
        )
        with open_store(out) as store, _progress() as progress:
            bar = progress.add_task("sweep", total=runs, cells="")

            def show(state: SweepProgress) -> None:
                progress.update(
                    bar,
                    completed=state.participants_done,
                    cells=cells_text(state),
                    rate=state.rate,
                    left=state.remaining_s,
                )
                if state.finished_cell is not None:
                    progress.console.print(
                        cell_done_line(spec, state),
                        markup=False,
                        highlight=False,
                        soft_wrap=True,
                    )

            try:
                if serial:
                    runner = SerialRunner()
                    outcome = run_sweep(spec, store, runner, show)
                    where = runner.description
                else:
                    count = workers or os.cpu_count() or 1
                    with DaskCluster(scheduler, count, connect_timeout) as dask_runner:
                        outcome = run_sweep(spec, store, dask_runner, show)
                        where = dask_runner.description
            except KeyboardInterrupt as exc:
                progress.stop()
                done = participants_on_disk(spec, store)
                how = str(exc) or "Ctrl-C"
                err_console.print(
                    f"Stopped: interrupted ({how}). {done} of {runs} participant runs are "
                    f"kept in {out}; run the same command to continue.",
                    markup=False,
                    soft_wrap=True,
                )
                raise typer.Exit(130) from None
        for notice in outcome.notices:
            err_console.print(f"Notice: {notice}", markup=False)
        cells = summarize(spec, outcome.rows)
        summary = store.write_json("summary.json", summary_document(spec, cells))
        report = write_report(spec, cells, out, outcome.computed, outcome.reused, where)
        console.print(_answer(spec, cells))
        console.print(
            f"{outcome.computed} participant runs computed {where} in "
            f"{outcome.elapsed_s:.1f} s, {outcome.reused} found in {out}.",
            markup=False,
        )
        console.print(f"Wrote {report}, {summary} and {out / 'results.parquet'}", markup=False)


def cells_text(state: SweepProgress) -> str:
    """The bar's count of finished cells: ``cells 1/6``."""
    return f"cells {state.cells_done}/{state.cells}"


def cell_done_line(spec: SweepSpec, state: SweepProgress) -> str:
    """The line for the cell ``state`` finished, with the bar's count: cells finish in any
    order on a cluster, so cell 2 may be the first done (``cell 2 done, cells 1/6: ...``)."""
    assert state.finished_cell is not None
    cell = spec.cells[state.finished_cell]
    return f"cell {cell.index + 1} done, {cells_text(state)}: {cell.label}"


class _RateColumn(ProgressColumn):
    """``4.1 participants/s, 1:57 left`` (nothing until the first chunk is back)."""

    def render(self, task: Task) -> Text:
        rate = task.fields.get("rate") or 0.0
        left = task.fields.get("left")
        if not rate or left is None:
            return Text("")
        minutes, seconds = divmod(round(left), 60)
        return Text(f"{rate:.1f} participants/s, {minutes}:{seconds:02d} left")


def _progress() -> Progress:
    return Progress(
        TextColumn("{task.fields[cells]}"),
        BarColumn(),
        TextColumn("{task.completed:.0f}/{task.total:.0f} participants"),
        _RateColumn(),
        console=err_console,
        transient=True,
        disable=not err_console.is_terminal,  # a log gets the cell lines alone
    )


def _answer(spec: SweepSpec, cells: list[CellSummary]) -> Table:
    from ..sweep.report_html import plus_minus
    from ..sweep.sweep_file import describe_value

    # compact, as prefex simulate's: the axes by their short names, one space between columns,
    # so that a log or an 80-column terminal shows every figure whole
    short = spec.short_names
    table = compact_table(
        f"Comparisons needed for {spec.target.describe()} (95% CI)",
        "walked: comparisons walked; top-1 and regret after the last one; mean ± SE",
    )
    for column in ("cell", *(short[n] for n in spec.axis_names)):
        table.add_column(column, no_wrap=True)
    for column in ("to target", "walked", "top-1", "regret"):
        table.add_column(column, justify="right", no_wrap=True)
    for cell in cells:
        values = dict(cell.cell.values)
        table.add_row(
            str(cell.cell.index + 1),
            *(describe_value(values[name]) for name in spec.axis_names),
            cell.reach.describe(),
            plus_minus(cell.walked, 1),
            plus_minus(cell.top1[-1]),
            plus_minus(cell.regret[-1]),
        )
    return table
