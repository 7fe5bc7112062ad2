"""``prefex session`` and ``prefex validate``: the timed comparisons, live on the terminal."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import typer
from rich.table import Table

from ..errors import UsageError
from ..log.chain import read_chain
from ..printable import printable
from ..records.features import FEATURE_NAMES, FEATURE_UNITS
from ..session.frontend import NoInput, OperatorInput, SessionObserver
from ..session.jobs import ValidationOutcome, run_session, run_validation
from ..session.resume import MAY_CHANGE, ResumePlan, inherited_settings, prepare_resume
from ..session.runner import SessionOutcome
from ..session.settings import ParticipantKind, SessionOptions, SessionSettings
from .common import (
    as_command,
    complete_exo,
    complete_protocol_file,
    console,
    parse_floats,
    protocol_option,
)
from .keys import TerminalKeys
from .live import FastProgress, LiveDisplay, preferred_because

EXO_HELP = (
    "sim (the built-in simulator), tcp://HOST:PORT (a device running the prefex wire "
    "protocol), hardware:BACKEND[:CONFIG] (the device kit in this process) or an installed "
    "plug-in's NAME[:ARG] (prefex exo list).  [default: sim]"
)
LSL_HELP = (
    "Publish every event and the telemetry on Lab Streaming Layer (prefex-markers, "
    "prefex-telemetry) for LabRecorder; real time only."
)
LSL_WAIT_HELP = "Seconds to wait for a recorder to connect before the session starts (0: none)."
PARTICIPANT_HELP = (
    "interactive (the experimenter types the answers) or a simulated one: sim:linear, "
    "sim:power, sim:ideal.  [default: interactive]"
)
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


def register(app: typer.Typer) -> None:
    app.command("session", epilog=KEYS_HELP)(session)
    app.command("validate", epilog=VALIDATE_KEYS_HELP)(validate)


def session(
    out: Path = typer.Option(..., "--out", "-o", help="The session file to write (.mcap)."),
    protocol: Path | None = typer.Option(
        None,
        "--protocol",
        "-p",
        help="Protocol file.  [default: the paper's]",
        autocompletion=complete_protocol_file,
    ),
    subject: str | None = typer.Option(
        None, "--subject", help="Subject id, stored in the file.  [default: S1]"
    ),
    exo: str | None = typer.Option(None, "--exo", help=EXO_HELP, autocompletion=complete_exo),
    key_file: Path | None = typer.Option(
        None, "--key-file", help="Pre-shared key of the device (prefex exo keygen)."
    ),
    participant: str | None = typer.Option(
        None, "--participant", help=PARTICIPANT_HELP, autocompletion=complete_participant
    ),
    sim_seed: int | None = typer.Option(
        None,
        "--sim-seed",
        help="Seed of the simulated participant and walker.  [default: 0 for the participant; "
        "the walker's derived from --subject]",
    ),
    sim_beta: float | None = typer.Option(
        None, "--sim-beta", help="Rationality of the simulated participant.  [default: 5]"
    ),
    sim_weights: str | None = typer.Option(
        None,
        "--sim-weights",
        help="Hidden weights w1,...,w6 over the features scaled to [0, 1].  "
        "[default: random from --sim-seed]",
    ),
    seed: int | None = typer.Option(
        None,
        "--seed",
        help="Seed of the batch and the learner.  [default: random, recorded in the file]",
    ),
    fast: bool | None = typer.Option(
        None,
        "--fast/--real-time",
        help="Run on the virtual clock, as fast as the machine goes (simulator and simulated "
        "participant only).  [default: real time]",
    ),
    familiarize: bool | None = typer.Option(
        None,
        "--familiarize/--no-familiarize",
        help="Start with the familiarization walk (S skips it).  [default: no]",
    ),
    resume: Path | None = typer.Option(
        None,
        "--resume",
        help="Continue the session this file belongs to (any of its segments, crashed or not): "
        "replays its answers, repeats the interrupted comparison, writes --out as the next "
        "segment, with everything the session recorded (subject, protocol, device, "
        "participant, clock). Options that may change: " + ", ".join(MAY_CHANGE) + ".",
    ),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace --out if it exists."),
    lsl: bool = typer.Option(False, "--lsl", help=LSL_HELP),
    lsl_wait: float = typer.Option(60.0, "--lsl-wait", help=LSL_WAIT_HELP),
) -> None:
    """Run the learning session: K timed comparisons, then the preferred profile."""
    with as_command():
        options = _options(
            protocol,
            subject,
            exo,
            key_file,
            participant,
            sim_seed,
            sim_beta,
            sim_weights,
            seed,
            fast,
            familiarize,
        )
        plan = None
        if resume is not None:
            plan = prepare_resume(resume, out, options, overwrite)
            settings = plan.settings
            _print_resume(plan)
        else:
            settings = options.new_session(protocol_option(None), out, overwrite)
        settings = replace(settings, lsl=lsl, lsl_wait_s=lsl_wait)
        with frontend(settings) as (observer, keys):
            outcome = run_session(settings, observer, keys, resume=plan)
        _print_outcome(outcome, out)


def validate(
    session_file: Path = typer.Argument(
        ..., metavar="SESSION", help="The learning session's file (.mcap): any of its segments."
    ),
    out: Path = typer.Option(..., "--out", "-o", help="The validation file to write (.mcap)."),
    protocol: Path | None = typer.Option(
        None,
        "--protocol",
        "-p",
        help="Protocol file.  [default: the one the session recorded]",
        autocompletion=complete_protocol_file,
    ),
    subject: str | None = typer.Option(
        None, "--subject", help="Subject id.  [default: the session's]"
    ),
    exo: str | None = typer.Option(
        None,
        "--exo",
        help="sim, tcp://HOST:PORT or a plug-in's NAME[:ARG].  [default: the session's device]",
        autocompletion=complete_exo,
    ),
    key_file: Path | None = typer.Option(
        None, "--key-file", help="Pre-shared key of the device.  [default: the session's]"
    ),
    participant: str | None = typer.Option(
        None,
        "--participant",
        help="interactive or sim:linear, sim:power, sim:ideal.  [default: the session's]",
        autocompletion=complete_participant,
    ),
    sim_seed: int | None = typer.Option(
        None, "--sim-seed", help="Seed of the simulated participant.  [default: the session's]"
    ),
    sim_beta: float | None = typer.Option(
        None,
        "--sim-beta",
        help="Rationality of the simulated participant.  [default: the session's]",
    ),
    sim_weights: str | None = typer.Option(
        None, "--sim-weights", help="Hidden weights w1,...,w6 (scaled features)."
    ),
    seed: int | None = typer.Option(
        None, "--seed", help="Seed of the validation draws.  [default: random, recorded]"
    ),
    fast: bool | None = typer.Option(
        None,
        "--fast/--real-time",
        help="Virtual clock (simulator and simulated participant only).  [default: the session's]",
    ),
    allow_incomplete: bool = typer.Option(
        False,
        "--allow-incomplete",
        help="Validate a session that was not finished (what it learned so far); the "
        "validation file records it.",
    ),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace --out if it exists."),
    lsl: bool = typer.Option(False, "--lsl", help=LSL_HELP),
    lsl_wait: float = typer.Option(60.0, "--lsl-wait", help=LSL_WAIT_HELP),
) -> None:
    """Validate the finished session's preferred profile against perturbed versions of it.

    Given any segment of a resumed session, the whole session is read, and the profile it
    preferred after its last answer is validated, on the session's device and participant
    unless options say otherwise.
    """
    with as_command():
        options = _options(
            protocol,
            subject,
            exo,
            key_file,
            participant,
            sim_seed,
            sim_beta,
            sim_weights,
            seed,
            fast,
            None,
        )
        chain = read_chain(session_file)
        for line in chain.damage_lines():
            console.print(line, markup=False)
        settings = inherited_settings(chain, options, out, overwrite, strict=False)
        settings = replace(settings, lsl=lsl, lsl_wait_s=lsl_wait)
        with frontend(settings) as (observer, keys):
            outcome = run_validation(settings, chain, observer, keys, allow_incomplete)
        _print_validation(outcome, out)


def _options(
    protocol: Path | None,
    subject: str | None,
    exo: str | None,
    key_file: Path | None,
    participant: str | None,
    sim_seed: int | None,
    sim_beta: float | None,
    sim_weights: str | None,
    seed: int | None,
    fast: bool | None,
    familiarize: bool | None,
) -> SessionOptions:
    kind = None
    if participant is not None:
        try:
            kind = ParticipantKind(participant)
        except ValueError:
            valid = ", ".join(k.value for k in ParticipantKind)
            raise UsageError(
                f"--participant: expected one of {valid}, got {participant!r}"
            ) from None
    weights = (
        parse_floats(sim_weights, len(FEATURE_NAMES), "--sim-weights")
        if sim_weights is not None
        else None
    )
    return SessionOptions(
        protocol=None if protocol is None else protocol_option(protocol),
        subject=subject,
        exo=exo,
        key_file=key_file,
        participant=kind,
        sim_seed=sim_seed,
        sim_beta=sim_beta,
        sim_weights=weights,
        seed=seed,
        fast=fast,
        familiarize=familiarize,
    )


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


def feature_value(value: float) -> str:
    """A feature's value with at least the grid's one decimal, so a column of them lines up
    ("5.0", not "5"); finer values keep their digits."""
    return f"{value:.1f}" if round(value, 1) == value else f"{value:g}"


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
