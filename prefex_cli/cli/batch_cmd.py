"""``prefex batch``: the random batch of profiles, as JSON or CSV, optionally plotted."""

from __future__ import annotations

import enum
from pathlib import Path

import typer

from ..batch import generate_batch
from ..batch_export import batch_csv, batch_json
from .common import as_command, console, protocol_option


class BatchFormat(enum.StrEnum):
    JSON = "json"
    CSV = "csv"


def register(app: typer.Typer) -> None:
    app.command("batch")(batch)


def batch(
    protocol: Path | None = typer.Option(
        None,
        "--protocol",
        "-p",
        help="Protocol file.  [default: the paper's, protocols/ramella2024.yaml]",
    ),
    seed: int = typer.Option(
        0,
        "--seed",
        help="Random seed; the same seed gives the same batch byte for byte.",
        min=0,
        metavar="<int>",
    ),
    out: Path | None = typer.Option(None, "--out", "-o", help="Write here instead of stdout."),
    fmt: BatchFormat = typer.Option(BatchFormat.JSON, "--format", "-f", help="json or csv."),
    plot: Path | None = typer.Option(
        None,
        "--plot",
        help="Also draw the torque curves over the gait cycle to this PNG (or SVG) file.",
    ),
) -> None:
    """Draw the batch of distinct random torque profiles on the protocol's 0.1 grid."""

    with as_command():
        spec = protocol_option(protocol)
        drawn = generate_batch(spec.features, spec.batch_size, seed)
        text = batch_json(spec, drawn) if fmt is BatchFormat.JSON else batch_csv(drawn)
        if out is None:
            typer.echo(text, nl=False)
        else:
            out.write_text(text, encoding="utf-8")
            console.print(f"Wrote {len(drawn)} profiles to {out}", markup=False)
        if plot is not None:
            from ..analysis.render.batch_plot import plot_batch

            plot_batch(spec, drawn, plot)
            console.print(f"Plotted them to {plot}", markup=False)
