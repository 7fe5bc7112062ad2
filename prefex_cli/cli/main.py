"""The ``prefex`` command: a plain typer app, one sub-command per module.

Each command module (``cli/<name>_cmd.py``) adds its commands with ``register(app)``.
:func:`make_app` builds the app; ``prefex`` (:func:`main`) loads only the module of the
command it runs and lists the others by their one-line help (:data:`COMMANDS`) without
importing them, because importing every command module (the learner, numpy, the session
machinery, matplotlib's friends) is slow, and ``prefex --help`` and ``prefex protocol
check`` would pay for it on every run (bench/performance/startup.py measures the budgets). That is
the whole pattern: a stand-in command that only carries the listed help, plain typer otherwise.
The app the tests drive in process (``cli/app.py``) has every command loaded.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Collection, Sequence
from dataclasses import dataclass

# prefex's matrices are small: a second BLAS thread only spins and slows the learner, most on a
# machine of few cores. Set before numpy loads; an explicit setting in the environment wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import typer

from .. import __version__


@dataclass(frozen=True)
class CommandEntry:
    """A sub-command: its name, the module under prefex_cli/cli/ that registers it, and the
    one-line help ``prefex --help`` shows for it."""

    name: str
    module: str
    summary: str


#: In the order ``prefex --help`` lists them.
COMMANDS: tuple[CommandEntry, ...] = (
    CommandEntry(
        "demo",
        "demo_cmd",
        "A simulated study day for several subjects, then the paper's analysis of them all.",
    ),
    CommandEntry(
        "session",
        "session_cmd",
        "Run the learning session: K timed comparisons, then the preferred profile.",
    ),
    CommandEntry(
        "validate",
        "session_cmd",
        "Validate the finished session's preferred profile against perturbed versions of it.",
    ),
    CommandEntry(
        "run",
        "run_cmd",
        "Run a study script: familiarize, session, rest, validate, analyze, in its order.",
    ),
    CommandEntry(
        "analyze",
        "analyze_cmd",
        "Analyze sessions as in the paper: features, weights, validation, gait, power, PR.",
    ),
    CommandEntry("inspect", "inspect_cmd", "Show what session files hold, also after a crash."),
    CommandEntry(
        "batch",
        "batch_cmd",
        "Draw the batch of distinct random torque profiles on the protocol's 0.1 grid.",
    ),
    CommandEntry(
        "simulate",
        "simulate_cmd",
        "Simulate many learners and participants: alignment, top-1, regret, timing.",
    ),
    CommandEntry(
        "sweep",
        "sweep_cmd",
        "Design a study by simulation on Dask: how many comparisons reach a target accuracy.",
    ),
    CommandEntry(
        "protocol",
        "protocol_cmd",
        "Check or show a protocol file, or fit its beta prior to earlier sessions.",
    ),
    CommandEntry(
        "exo",
        "exo_cmd",
        "The networked exoskeleton: a reference device server, keys, and the device check.",
    ),
)
ALL = frozenset(entry.name for entry in COMMANDS)
_SUMMARIES = {entry.name: entry.summary for entry in COMMANDS}

_HELP = (
    "Learn which hip exoskeleton assistance a person prefers, in about fifteen minutes of "
    "pairwise comparisons (Ramella, Ijspeert, Bouri). Runs on a built-in simulator or a "
    "networked device."
)


def make_app(loaded: Collection[str] = ALL) -> typer.Typer:
    """The ``prefex`` app with the commands named in ``loaded`` registered by their modules;
    every other command stands in by its listed help only (enough for ``prefex --help`` and
    for typer's suggestion on a typo)."""
    app = typer.Typer(
        name="prefex",
        help=_HELP,
        no_args_is_help=True,
        add_completion=True,
        rich_markup_mode=None,  # plain help: flags without a type, no boxes
        pretty_exceptions_enable=False,
        context_settings={"help_option_names": ["-h", "--help"]},
    )
    app.callback()(_root)
    registered: set[str] = set()
    for entry in COMMANDS:
        if entry.name not in loaded:
            app.command(entry.name, help=entry.summary, short_help=entry.summary)(_stand_in)
        elif entry.module not in registered:
            importlib.import_module(f"{__package__}.{entry.module}").register(app)
            registered.add(entry.module)
    # the listing shows each command's summary whole: click would cut a docstring's first
    # sentence at the 80-column help width ("...then the paper's...")
    for command in app.registered_commands:
        if command.name in _SUMMARIES:
            command.short_help = _SUMMARIES[command.name]
    for group in app.registered_groups:
        if group.name in _SUMMARIES:
            group.short_help = _SUMMARIES[group.name]
    return app


def _stand_in() -> None:
    """Never runs: :func:`main` loads the command it is about to run."""


def _version(value: bool) -> None:
    if value:
        typer.echo(f"prefex {__version__}")
        raise typer.Exit()


def _root(
    debug: bool = typer.Option(
        False, "--debug", help="Show tracebacks instead of one-line errors."
    ),
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    from .common import set_debug

    set_debug(debug)


def command_named(args: Sequence[str]) -> str | None:
    """The command ``prefex ARGS`` runs: the first word that names one (None: ``--help``,
    ``--version``, a typo)."""
    return next((arg for arg in args if arg in ALL), None)


def main() -> None:
    """Run the command; a usage mistake (a missing option, a bad value) is one ``Error:`` line,
    as every other error is, exit code 2. Shell completion (typer sets ``_PREFEX_COMPLETE``)
    loads every command, so that their options and values complete."""
    if os.environ.get("_PREFEX_COMPLETE"):
        app = make_app()
    else:
        name = command_named(sys.argv[1:])
        app = make_app(() if name is None else (name,))
    try:
        code = app(standalone_mode=False)
    except (Exception, KeyboardInterrupt) as exc:
        from .common import usage_error_code

        sys.exit(usage_error_code(exc))
    sys.exit(code if isinstance(code, int) else 0)
