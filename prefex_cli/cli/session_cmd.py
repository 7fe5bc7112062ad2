"""``prefex session`` and ``prefex validate``: the timed comparisons, live on the terminal."""

from __future__ import annotations

import contextlib
import inspect
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any, TypeVar

import typer
from rich.table import Table
from typer.core import TyperCommand

from ..errors import UsageError
from ..log.chain import read_chain
from ..printable import printable
from ..records.features import FEATURE_NAMES, FEATURE_UNITS, feature_value
from ..session.frontend import NoInput, OperatorInput, SessionObserver
from ..session.jobs import ValidationOutcome, run_session, run_validation
from ..session.options import (
    BY_NAME,
    FOXGLOVE,
    MAY_CHANGE,
    SessionOption,
    SessionOptions,
    command_options,
)
from ..session.resume import ResumePlan, inherited_settings, prepare_resume
from ..session.runner import SessionOutcome
from ..session.session_settings import LiveAddress, ParticipantKind, SessionSettings
from .common import as_command, complete_exo, complete_protocol_file, console, protocol_option
from .keys import TerminalKeys
from .live_display import FastProgress, LiveDisplay, preferred_because

KEYS_HELP = (
    "Keys during a session: A / B the participant preferred the first / second profile, = about "
    "equal, R repeat this comparison, P pause (assistance off, clock stopped), Q stop safely "
    "(the file is closed; --resume continues), S skip the familiarization walk."
)
VALIDATE_KEYS_HELP = (
    "Keys during a validation: A / B the participant preferred the first / second profile, = "
    "about equal, R repeat this comparison, P pause (assistance off, clock stopped), Q stop "
    "safely (the file is closed; validate again with a new --out)."
)


def complete_participant(incomplete: str) -> list[str]:
    """Shell completion of --participant."""
    return [kind.value for kind in ParticipantKind if kind.value.startswith(incomplete)]


#: The shell completion of the declared options that have one, by declared name.
COMPLETIONS: dict[str, Callable[[str], list[str]]] = {
    "protocol": complete_protocol_file,
    "exo": complete_exo,
    "participant": complete_participant,
}


class LiveOptionCommand(TyperCommand):
    """A command whose --foxglove takes its value only after '=' (--foxglove[=PORT]): alone, it
    stands for the default address (typer's options always take a value otherwise)."""

    def parse_args(self, ctx: Any, args: list[str]) -> list[str]:
        end = args.index("--") if "--" in args else len(args)
        given = [f"{FOXGLOVE}=" if arg == FOXGLOVE else arg for arg in args[:end]]
        return super().parse_args(ctx, given + args[end:])


def foxglove_option() -> Any:
    """The --foxglove option as session and validate declare it, for ``prefex run`` too."""
    return _parameter(BY_NAME["foxglove"], "session").default


def live_address(value: str | None) -> LiveAddress | None:
    """Where --foxglove serves (None when not given)."""
    return None if value is None else LiveAddress.parse(value, FOXGLOVE)


F = TypeVar("F", bound=Callable[..., None])


def with_options(command: str, after: Mapping[str, str] | None = None) -> Callable[[F], F]:
    """The command takes every option session/options.py declares for it (typer reads the
    function's ``__signature__``): the function's own parameters first, each one named in
    ``after`` behind the declared option it names; the declared ones arrive in ``**given``."""
    placed = dict(after or {})

    def decorate(func: F) -> F:
        own = [
            p.replace(kind=inspect.Parameter.KEYWORD_ONLY)
            for p in inspect.signature(func, eval_str=True).parameters.values()
            if p.kind is not inspect.Parameter.VAR_KEYWORD
        ]
        params = [p for p in own if p.name not in placed]
        for option in command_options(command):
            params.append(_parameter(option, command))
            params += [p for p in own if placed.get(p.name) == option.name]
        func.__signature__ = inspect.Signature(params)  # type: ignore[attr-defined]
        return func

    return decorate


def _parameter(option: SessionOption, command: str) -> inspect.Parameter:
    default = option.cli_default()
    return inspect.Parameter(
        option.name,
        inspect.Parameter.KEYWORD_ONLY,
        default=typer.Option(
            default,
            *option.flags,
            help=option.command_help(command),
            metavar=option.metavar,
            autocompletion=COMPLETIONS.get(option.name),
        ),
        annotation=option.type if default is not None else option.type | None,
    )


def register(app: typer.Typer) -> None:
    app.command("session", epilog=KEYS_HELP, cls=LiveOptionCommand)(session)
    app.command("validate", epilog=VALIDATE_KEYS_HELP, cls=LiveOptionCommand)(validate)


@with_options("session", after={"resume": "familiarize"})
def session(
    out: Path = typer.Option(..., "--out", "-o", help="The session file to write (.mcap)."),
    resume: Path | None = typer.Option(
        None,
        "--resume",
        help="Continue the session this file belongs to (any of its segments, crashed or not): "
        "replays its answers, repeats the interrupted comparison, writes --out as the next "
        "segment, with everything the session recorded (subject, protocol, device, "
        "participant, clock). Options that may change: " + ", ".join(MAY_CHANGE) + ".",
    ),
    **given: Any,
) -> None:
    """Run the learning session: K timed comparisons, then the preferred profile."""
    with as_command():
        options = SessionOptions.parse(given)
        plan = None
        if resume is not None:
            plan = prepare_resume(resume, out, options)
            settings = plan.settings
            _print_resume(plan)
        else:
            settings = options.new_session(protocol_option(None), out)
        with frontend(settings) as (observer, keys):
            outcome = run_session(settings, observer, keys, resume=plan)
        _print_outcome(outcome, out)


@with_options("validate", after={"allow_incomplete": "fast"})
def validate(
    session_file: Path = typer.Argument(
        ..., metavar="SESSION", help="The learning session's file (.mcap): any of its segments."
    ),
    out: Path = typer.Option(..., "--out", "-o", help="The validation file to write (.mcap)."),
    allow_incomplete: bool = typer.Option(
        False,
        "--allow-incomplete",
        help="Validate a session that was not finished (what it learned so far); the "
        "validation file records it.",
    ),
    **given: Any,
) -> None:
    """Validate the finished session's preferred profile against perturbed versions of it.

    Given any segment of a resumed session, the whole session is read, and the profile it
    preferred after its last answer is validated, on the session's device and participant
    unless options say otherwise.
    """
    with as_command():
        options = SessionOptions.parse(given)
        chain = read_chain(session_file)
        for line in chain.damage_lines():
            console.print(line, markup=False)
        settings = inherited_settings(chain, options, out, False, strict=False)
        with frontend(settings) as (observer, keys):
            outcome = run_validation(settings, chain, observer, keys, allow_incomplete)
        _print_validation(outcome, out)


@contextlib.contextmanager
def frontend(settings: SessionSettings) -> Iterator[tuple[SessionObserver, OperatorInput]]:
    """The live display and the keyboard for real-time sessions; a progress bar for --fast."""
    if settings.fast and settings.participant.simulated:
        with FastProgress(console, printable(settings.subject)) as progress:
            yield progress, NoInput()
        return
    if settings.fast:
        raise UsageError(
            "--fast needs a simulated participant (--participant sim:...): a person cannot "
            "answer on the virtual clock"
        )
    with TerminalKeys() as keys, LiveDisplay(console, printable(settings.subject)) as display:
        yield display, keys


def _print_resume(plan: ResumePlan) -> None:
    if plan.lock is not None and plan.lock.stale_pid is not None:
        console.print(
            f"Took over the session's lock from prefex process {plan.lock.stale_pid}, which "
            "is no longer running.",
            markup=False,
        )
    for report in plan.salvaged:
        console.print(report.summary(), markup=False)
    salvaged = {report.out_path for report in plan.salvaged}
    for path, line in zip(plan.chain.paths, plan.chain.segments, strict=True):
        if line.damage and path not in salvaged:  # a salvage's summary said it already
            console.print(f"{path}: {line.damage}", markup=False)
    chain = plan.chain
    settings = plan.settings
    segments = "" if len(chain.segments) == 1 else f" ({len(chain.segments)} segments)"
    console.print(
        f"Resuming {printable(settings.subject)}'s session{segments}: {plan.replayed} "
        f"answer{'' if plan.replayed == 1 else 's'} replayed, "
        f"continuing at comparison {plan.replayed + 1} of {settings.protocol.comparisons} "
        f"on {settings.exo.address}, {'virtual clock' if settings.fast else 'real time'}.",
        markup=False,
    )


def _print_outcome(outcome: SessionOutcome, out: Path) -> None:
    table = Table(title=f"Preferred profile #{outcome.preferred.id}", box=None)
    table.add_column("feature")
    table.add_column("value", justify="right")
    table.add_column("weight", justify="right")
    for name in FEATURE_NAMES:
        table.add_row(
            name,
            f"{feature_value(outcome.preferred[name])} {FEATURE_UNITS[name]}",
            f"{outcome.weights[name]:+.2f}",
        )
    console.print(table)
    top = ", ".join(f"#{i} {p:.0%}" for i, p in outcome.p_best[:3])
    stopped = f" (stopped early: {outcome.stop_reason})" if outcome.stop_reason else ""
    console.print(
        f"{len(outcome.answers)} comparisons answered{stopped}. Preferred "
        f"#{outcome.preferred.id} has the {preferred_because(outcome.model)} ({outcome.model} "
        f"model); its own P(best) is {outcome.p_best_preferred:.0%}. Most likely best: {top}; "
        f"beta estimate {outcome.beta_estimate:.2g}",
        markup=False,
    )
    if outcome.misfit is not None:
        console.print(f"Warning: {outcome.misfit}", style="bold red", markup=False)
    console.print(f"Session written to {out}", markup=False)


def _print_validation(outcome: ValidationOutcome, out: Path) -> None:
    table = Table(title=f"Validation of profile #{outcome.preferred.id}", box=None)
    table.add_column("group")
    table.add_column("perturbation")
    table.add_column("preferred chosen")
    for result in outcome.results:
        chosen = result.preferred_chosen
        table.add_row(
            result.trial.group,
            result.trial.perturbed.label,
            "about equal" if chosen is None else ("yes" if chosen else "no"),
        )
    console.print(table)
    console.print(f"Validation written to {out}", markup=False)
