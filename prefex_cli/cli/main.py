"""The ``prefex`` command: one sub-command per module, loaded only when it runs.

``prefex --help`` lists the commands from :data:`COMMANDS` (name, module, one-line help)
without importing any command module; running a command imports its module alone (``prefex
protocol check`` never loads the learner, the simulator or matplotlib). A command module
registers itself on a typer app as before (``register(app)``); :class:`LazyCommands` calls it
on a private app the first time the command is needed. tests/cli/test_main.py checks that each
one-line help here is the command's own.
"""

from __future__ import annotations

import importlib
import os
import sys
from dataclasses import dataclass
from typing import Any, ClassVar, cast

# prefex's matrices are small: a second BLAS thread only spins and slows the learner 2-5x on a
# 2-core machine. Set before numpy loads; an explicit setting in the environment wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import typer
from typer.core import TyperCommand, TyperGroup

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
_BY_NAME = {entry.name: entry for entry in COMMANDS}


#: What a command is once loaded (typer's subclasses of its click Command and Group).
Command = TyperCommand | TyperGroup


def load_command(name: str) -> Command:
    """The real command ``name``: its module imported and registered on a private app."""
    entry = _BY_NAME[name]
    module = importlib.import_module(f"{__package__}.{entry.module}")
    private = typer.Typer(rich_markup_mode=None, **_SHARED)  # plain help, as the root's
    module.register(private)
    group = typer.main.get_group(private)
    command = group.commands.get(name)
    if command is None:  # a module that stopped registering the name it is listed under
        raise RuntimeError(f"prefex_cli.cli.{entry.module} does not register {name!r}")
    # once loaded, the real command stands in the listing: the listed line, not its docstring
    # cut to the width (a process that ran a command and then lists them, as tests do)
    command.short_help = entry.summary
    return cast(Command, command)


class _Listed(TyperCommand):
    """A command as ``prefex --help`` lists it; parsing its arguments loads the real one, so
    the context it returns (and runs) is the real command's."""

    def __init__(self, entry: CommandEntry) -> None:
        super().__init__(entry.name, help=entry.summary, short_help=entry.summary)

    def make_context(
        self,
        info_name: str | None,
        args: list[str],
        parent: Any = None,
        **extra: Any,
    ) -> Any:  # typer's (vendored) click Context
        real = LazyCommands.loaded(self.name or "")
        return real.make_context(info_name, args, parent=parent, **extra)


class LazyCommands(TyperGroup):
    """The root group: lists :data:`COMMANDS`, imports a command's module when it is run."""

    _loaded: ClassVar[dict[str, Command]] = {}

    def __init__(self, **attrs: Any) -> None:
        super().__init__(**attrs)
        # typer suggests close names for a typo from ``commands``: list every command there
        self.commands.update({entry.name: _Listed(entry) for entry in COMMANDS})

    @classmethod
    def loaded(cls, name: str) -> Command:
        if name not in cls._loaded:
            cls._loaded[name] = load_command(name)
        return cls._loaded[name]

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        return self._loaded.get(cmd_name) or self.commands.get(cmd_name)


_SHARED: dict[str, Any] = {
    "pretty_exceptions_enable": False,
    "context_settings": {"help_option_names": ["-h", "--help"]},
}
app = typer.Typer(
    name="prefex",
    cls=LazyCommands,
    help="Learn which hip exoskeleton assistance a person prefers, in about fifteen minutes of "
    "pairwise comparisons (Ramella, Ijspeert, Bouri). Runs on a built-in simulator or a "
    "networked device.",
    no_args_is_help=True,
    add_completion=True,
    rich_markup_mode=None,  # plain help: flags without a type, no boxes
    **_SHARED,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"prefex {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    debug: bool = typer.Option(
        False, "--debug", help="Show tracebacks instead of one-line errors."
    ),
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    from .common import set_debug  # the consoles and error handling, loaded with a command

    set_debug(debug)


def main() -> None:
    """Run the command; a usage mistake (a missing option, a bad value) is one ``Error:`` line,
    as every other error is, exit code 2. The consoles load only for such a line (``prefex
    --help`` imports no command and no rich console)."""
    try:
        code = app(standalone_mode=False)
    except (Exception, KeyboardInterrupt) as exc:
        from .common import usage_error_code

        sys.exit(usage_error_code(exc))
    sys.exit(code if isinstance(code, int) else 0)
