"""What every command shares: the consoles, error translation, option parsing helpers.

The rich consoles (``console``, ``err_console``) are made when a command first names them:
importing rich's console costs about 20 ms, which a command that prints plain lines
(``prefex inspect``) and a run without an error never pay.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from ..errors import PrefexError, SessionAborted, UsageError
from ..printable import printable

if TYPE_CHECKING:  # loaded by the commands that use them, not by every command
    from rich.console import Console
    from rich.table import Table

    from ..protocol import ProtocolSpec

_state = {"debug": False}


@cache
def _console(stderr: bool) -> Console:
    from rich.console import Console

    if stderr:
        return Console(stderr=True, highlight=False)
    return Console(highlight=False, soft_wrap=True)


def __getattr__(name: str) -> Console:
    """``console`` (stdout) and ``err_console`` (stderr), made on first use."""
    if name == "console":
        return _console(False)
    if name == "err_console":
        return _console(True)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def error_line(text: str) -> None:
    """One line on stderr (no markup, control characters escaped), through the error console."""
    _console(True).print(printable(text), markup=False, soft_wrap=True)


def set_debug(debug: bool) -> None:
    _state["debug"] = debug


def fail(message: str, code: int = 1) -> typer.Exit:
    error_line(f"Error: {message}")
    return typer.Exit(code)


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn a PrefexError into ``Error: ...`` on stderr and exit 1, without a traceback; a
    session stopped on purpose (Q, Ctrl-C, a signal) is not an error: its line says how to
    continue, and the exit code is 1 as for any run that did not finish."""
    try:
        yield
    except SessionAborted as exc:
        if _state["debug"]:
            raise
        error_line(str(exc))
        raise typer.Exit(1) from None
    except PrefexError as exc:
        if _state["debug"]:
            raise
        raise fail(str(exc)) from None
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM/SIGHUP turned into one
        if _state["debug"]:
            raise
        how = str(exc) or "Ctrl-C"
        _console(True).print(printable(f"Stopped: interrupted ({how})."), markup=False)
        raise typer.Exit(130) from None


def usage_error_code(exc: BaseException) -> int:
    """An exception that escaped a command, as ``main`` reports it: a usage error (any
    exception with a ``format_message``, such as a missing option) is one ``Error:`` line,
    Ctrl-C outside a command's own handling one ``Stopped:`` line; returns the exit code.
    Anything else (a bug) is raised again, with its traceback."""
    if isinstance(exc, KeyboardInterrupt):
        _console(True).print("Stopped: interrupted (Ctrl-C).", markup=False)
        return 130
    message = getattr(exc, "format_message", None)
    if not callable(message) or _state["debug"]:
        raise exc
    error_line(f"Error: {message()}")
    return int(getattr(exc, "exit_code", 2))


@contextmanager
def as_command() -> Iterator[None]:
    """The body of a command: a PrefexError becomes one ``Error:`` line (exit 1), Ctrl-C exit
    130, and SIGTERM or SIGHUP (a closed terminal) take the Ctrl-C path."""
    with user_errors(), _terminate_as_interrupt():
        yield


@contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM and SIGHUP (a closed terminal) take the Ctrl-C path: assistance off first,
    the session file closed cleanly."""

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)

    previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def protocol_option(path: Path | None) -> ProtocolSpec:
    """The protocol from ``--protocol``, or the paper's protocol when none is given."""
    from ..protocol import load_protocol

    if path is None:
        return load_protocol(default_protocol_path())
    return load_protocol(path)


def default_protocol_path() -> Path:
    """protocols/ramella2024.yaml (shipped inside the package as prefex_cli/protocols/)."""
    return builtin_protocol("ramella2024")


def builtin_protocol(name: str) -> Path:
    return Path(__file__).resolve().parents[1] / "protocols" / f"{name}.yaml"


def parse_floats(text: str, count: int, option: str) -> tuple[float, ...]:
    """``"0.1,0.2,..."`` -> floats, exactly ``count`` of them."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(
            f"{option}: expected {count} comma-separated numbers, got {text!r}"
        ) from None
    if len(values) != count:
        raise UsageError(f"{option}: expected {count} comma-separated numbers, got {len(values)}")
    return values


def compact_table(title: str, caption: str) -> Table:
    """A table of figures that fits an 80-column terminal or a log: a rule under the header,
    no outer edge, one space between columns (rich otherwise cuts figures to fit)."""
    from rich import box
    from rich.table import Table

    return Table(
        title=title,
        caption=caption,
        box=box.SIMPLE_HEAD,
        show_edge=False,
        pad_edge=False,
        padding=(0, 0, 0, 1),
    )
