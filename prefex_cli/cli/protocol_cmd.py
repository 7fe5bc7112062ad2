"""``prefex protocol check|show|prior``: validate a protocol file, print it resolved, or fit
the beta prior the lab's earlier sessions call for.

Plain lines, so that a log or a pipe gets them as the terminal does; the feature table is laid
out as rich lays out a table without a box.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import typer
import yaml

from ..errors import ProtocolError
from ..protocol import ProtocolSpec, load_protocol
from ..records.features import FEATURE_NAMES, FEATURE_UNITS
from .common import as_command, complete_protocol_file

#: a fitted box at least this share of the default's width (in log beta) is not worth setting
WIDE_AS_DEFAULT = 0.8

protocol_app = typer.Typer(
    help="Check or show a protocol file, or fit its beta prior to earlier sessions.",
    no_args_is_help=True,
)


def register(app: typer.Typer) -> None:
    app.add_typer(protocol_app, name="protocol")


@protocol_app.command(
    "check", short_help="Validate a protocol file against every documented range, and summarize it."
)
def check(
    path: Path = typer.Argument(
        ...,
        metavar="PROTOCOL",
        help="The protocol YAML file.",
        autocompletion=complete_protocol_file,
    ),
    strict: bool = typer.Option(
        False, "--strict", help="Refuse a file that leaves out a top-level section."
    ),
) -> None:
    """Validate a protocol file (every value against its documented range) and summarize it;
    name the sections left out and the defaults taken for them."""

    with as_command():
        spec = load_protocol(path)
        if strict and spec.defaults_taken:
            raise ProtocolError(
                str(path),
                "",
                f"not in the file: {', '.join(spec.defaults_taken)} (--strict takes no defaults; "
                f"`prefex protocol show {path}` prints every value to copy in)",
                show_got=False,
            )
        minutes = spec.comparisons * spec.timing.comparison_s / 60
        typer.echo(f"{path}: OK, protocol {spec.name!r}")
        rows = [
            (name, f"[{rng.low:g}, {rng.high:g}]", FEATURE_UNITS[name])
            for name, rng in zip(FEATURE_NAMES, spec.features.ranges, strict=True)
        ]
        for line in table_lines(("feature", "range", "unit"), rows):
            typer.echo(line)
        typer.echo(
            f"batch of {spec.batch_size} on a {spec.features.grid_step:g} grid "
            f"({spec.features.grid_size():.3g} distinct profiles); {spec.comparisons} "
            f"comparisons of {spec.timing.trial_s:g} s / {spec.timing.gap_s:g} s / "
            f"{spec.timing.trial_s:g} s + {spec.timing.answer_s:g} s answer "
            f"(about {minutes:.1f} min); familiarization {spec.familiarization.duration_s:g} s; "
            f"validation groups {', '.join(spec.validation.groups)}; torque limit "
            f"{spec.safety.torque_limit_nm:g} Nm"
        )
        _print_defaults_taken(spec)


def table_lines(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """Columns as wide as their widest cell, each cell padded by one space on either side."""
    widths = [max(len(row[c]) for row in (header, *rows)) for c in range(len(header))]
    return [
        "".join(f" {cell:<{width}} " for cell, width in zip(row, widths, strict=True))
        for row in (header, *rows)
    ]


def _print_defaults_taken(spec: ProtocolSpec) -> None:
    if not spec.defaults_taken:
        return
    resolved = spec.to_dict()
    typer.echo("Not in the file, defaults taken:")
    for key in spec.defaults_taken:
        value = resolved[key]
        shown = (
            yaml.safe_dump(value, default_flow_style=True, sort_keys=False, width=10**6).strip()
            if isinstance(value, dict | list)
            else repr(value)
            if isinstance(value, str)
            else str(value)
        )
        typer.echo(f"  {key}: {shown}")


@protocol_app.command("show")
def show(
    path: Path = typer.Argument(
        ...,
        metavar="PROTOCOL",
        help="The protocol YAML file.",
        autocompletion=complete_protocol_file,
    ),
) -> None:
    """Print the resolved protocol, every default filled in, as YAML."""

    with as_command():
        spec = load_protocol(path)
        typer.echo(yaml.safe_dump(spec.to_dict(), sort_keys=False), nl=False)
        for line in spec.learning.stop.length_lines(spec.comparisons):
            typer.echo(f"# {line}")


@protocol_app.command(
    "prior", short_help="Fit learning.beta_prior to the answers of earlier participants."
)
def prior(
    paths: list[Path] = typer.Argument(
        ...,
        metavar="SESSIONS...",
        help="Session files of earlier participants, or folders holding them (segments of "
        "a resumed session count once; validation files are passed over).",
    ),
) -> None:
    """Fit learning.beta_prior to the answers of earlier participants (hierarchical Bayes):
    the range of beta the next participant most likely has, to set in the protocol."""

    with as_command():
        from ..analysis.beta_prior import prior_from_sessions
        from ..learning.population import DEFAULT_BOX

        result = prior_from_sessions(paths, _progress_on_stderr())
        fit = result.fit
        count = len(result.sessions)
        subjects = len({subject for subject, _ in result.sessions})
        simulated = (
            f"; {result.simulated} answered by a simulated participant" if result.simulated else ""
        )
        typer.echo(
            f"Beta across {count} session(s) ({subjects} subject(s), {fit.answers} answers"
            f"{simulated}): the next participant's beta is about {fit.typical:g}, and the "
            f"log-uniform prior of the same mean and spread of log beta is [{fit.low:g}, "
            f"{fit.high:g}]."
        )
        width = math.log(fit.high / fit.low) / math.log(DEFAULT_BOX[1] / DEFAULT_BOX[0])
        if width >= WIDE_AS_DEFAULT:
            typer.echo(
                f"That is about as wide as the default [{DEFAULT_BOX[0]:g}, {DEFAULT_BOX[1]:g}] "
                f"({width:.0%} of its width in log beta): these answers say little yet; keep "
                "the default."
            )
        else:
            typer.echo("To use it, set in the protocol's learning section:")
            typer.echo(f"  beta_prior: [{fit.low:g}, {fit.high:g}]")
        if result.simulated:
            typer.echo(
                "Note: sessions answered by a simulated participant are included; their beta is "
                "the simulator's, not a person's."
            )
        if result.validations:
            typer.echo(f"Passed over {result.validations} validation file(s).")
        for line in result.skipped:
            typer.echo(f"Skipped {line}", err=True)


def _progress_on_stderr() -> Callable[[int, int], None] | None:
    """A one-line counter on a terminal's stderr (many files take seconds), else nothing."""
    if not sys.stderr.isatty():
        return None

    def show(done: int, total: int) -> None:
        end = "\n" if done == total else ""
        sys.stderr.write(f"\rreading session files: {done} of {total}{end}")
        sys.stderr.flush()

    return show
