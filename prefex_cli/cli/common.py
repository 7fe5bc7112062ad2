"""What every command shares: the consoles, error translation, option parsing helpers."""

from __future__ import annotations

import re
import signal
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.console import Console

from ..errors import PrefexError, SessionAborted, UsageError
from ..printable import printable

if TYPE_CHECKING:  # loaded by the commands that use them, not by every command
    from rich.table import Table

    from ..protocol import ProtocolSpec

_state = {"debug": False}

#: What commands print (stdout): its lines are never cut, they wrap as the terminal wraps.
console = Console(highlight=False, soft_wrap=True)
#: Errors, warnings and progress (stderr).
err_console = Console(stderr=True, highlight=False)


def error_line(text: str) -> None:
    """One line on stderr (no markup, control characters escaped), through the error console."""
    err_console.print(printable(text), markup=False, soft_wrap=True)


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
        err_console.print(printable(f"Stopped: interrupted ({how})."), markup=False)
        raise typer.Exit(130) from None


def usage_error_code(exc: BaseException) -> int:
    """An exception that escaped a command, as ``main`` reports it: a usage error (any
    exception with a ``format_message``, such as a missing option) is one ``Error:`` line,
    Ctrl-C outside a command's own handling one ``Stopped:`` line; returns the exit code.
    Anything else (a bug) is raised again, with its traceback."""
    if isinstance(exc, KeyboardInterrupt):
        err_console.print("Stopped: interrupted (Ctrl-C).", markup=False)
        return 130
    message = getattr(exc, "format_message", None)
    if not callable(message) or _state["debug"]:
        raise exc
    error_line(f"Error: {usage_message(exc, str(message()))}")
    return int(getattr(exc, "exit_code", 2))


def usage_message(exc: BaseException, text: str) -> str:
    """A usage error of the command line in prefex's words, ``<option>: <expected>``, as every
    other error: typer's text ("Invalid value for '--participants' / '-n': 0 is not in the
    range x>=1.") says the same in its own style, which differs between typer versions."""
    param = getattr(exc, "param", None)
    opts = [o for o in getattr(param, "opts", []) if o.startswith("--")] or getattr(
        param, "opts", []
    )
    if getattr(param, "param_type_name", "") == "argument":
        name = getattr(param, "metavar", None) or str(getattr(param, "name", "")).upper()
    else:
        name = opts[0] if opts else None
    kind = type(exc).__name__
    command = _NO_COMMAND.match(text)
    if command:
        close = f"; did you mean {command.group(2)}?" if command.group(2) else ""
        return f"{command.group(1)}: no such command{close} (prefex --help lists them)"
    extra = _EXTRA.match(text)
    if extra:
        return f"{extra.group(1)}: unexpected argument (the command's --help lists what it takes)"
    if kind == "MissingParameter" and name:
        what = "option" if getattr(param, "param_type_name", "") == "option" else "argument"
        return f"{name}: expected a value (a required {what})"
    if kind == "NoSuchOption":
        option = getattr(exc, "option_name", "")
        possible = sorted(getattr(exc, "possibilities", None) or [])
        hint = f"; did you mean {' or '.join(possible)}?" if possible else "; --help lists them"
        return f"{option}: no such option{hint}"
    if kind == "BadParameter" and name:
        expected = _expected(getattr(param, "type", None))
        got = _GOT.search(text)
        shown = f", got {got.group(1)}" if got else ""
        if expected:
            return f"{name}: expected {expected}{shown}"
        detail = text.split(": ", 1)[-1].rstrip(".")
        return f"{name}: {detail}"
    return text


_NO_COMMAND = re.compile(r"No such command '([^']*)'\.(?: Did you mean '([^']*)'\?)?")
_EXTRA = re.compile(r"Got unexpected extra argument(?:s|\(s\))? \((.*)\)")
_GOT = re.compile(r"^.*?: ('[^']*'|-?[\d.e+-]+) is not")


def _expected(kind: object) -> str | None:
    """What a parameter of click type ``kind`` takes, in words (None: nothing to say)."""
    type_name = type(kind).__name__
    if type_name in ("IntRange", "FloatRange"):
        noun = "a whole number" if type_name == "IntRange" else "a number"
        low, high = getattr(kind, "min", None), getattr(kind, "max", None)
        low_open, high_open = getattr(kind, "min_open", False), getattr(kind, "max_open", False)
        if low is not None and high is not None:
            return f"{noun} from {low:g} to {high:g}"
        if low is not None:
            return f"{noun} {'above' if low_open else 'of at least'} {low:g}"
        if high is not None:
            return f"{noun} {'below' if high_open else 'of at most'} {high:g}"
        return noun
    if type_name.endswith("Choice"):
        return "one of " + ", ".join(str(c) for c in getattr(kind, "choices", ()))
    return {"int": "a whole number", "float": "a number", "bool": "true or false"}.get(
        str(getattr(kind, "name", ""))
    )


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


def complete_protocol_file(incomplete: str) -> list[str]:
    """Shell completion of a protocol file: the folders and the YAML files whose path starts
    with what is typed, then the protocols shipped with prefex (ramella2024, demo, ...)."""
    folder, _, stem = incomplete.rpartition("/")
    base = Path(folder or ".")
    found: list[str] = []
    if base.is_dir():
        for entry in sorted(base.iterdir()):
            if not entry.name.startswith(stem) or entry.name.startswith("."):
                continue
            shown = f"{folder}/{entry.name}" if folder else entry.name
            if entry.is_dir():
                found.append(shown + "/")
            elif entry.suffix in (".yaml", ".yml"):
                found.append(shown)
    shipped = sorted(str(p) for p in builtin_protocol("x").parent.glob("*.yaml"))
    return found + [p for p in shipped if p.startswith(incomplete) and p not in found]


def complete_exo(incomplete: str) -> list[str]:
    """Shell completion of --exo: the simulator, or the start of a device's address."""
    return [value for value in ("sim", "tcp://") if value.startswith(incomplete)]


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
