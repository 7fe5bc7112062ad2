"""Reading a YAML mapping key by key, with errors that name the file, key path and expectation.

Used by the protocol loader and the study-script loader: each section is read through a
:class:`Section`, which checks types and ranges, applies defaults, and at the end reports the
first key it did not expect. A :class:`Bound` is a documented range a number must lie in
(``Section.bounded``): the message names it, e.g. ``expected a number in [1, 600] s``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .errors import ProtocolError
from .files import TEXT_FILE_CAP_BYTES, read_text

_MISSING = object()


#: How deep lists and mappings may nest in a prefex YAML file (the shipped ones reach 4).
MAX_DEPTH = 32
#: The most digits a number in a prefex YAML file may have (a torque, a duration, a seed).
MAX_DIGITS = 30
#: The most aliases (``*name``) a file may use: each one may expand to a copy of a subtree.
MAX_ALIASES = 100

_Loader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml's C parser when present


def load_yaml_mapping(path: Path | str, text: str | None = None) -> dict[str, Any]:
    """Parse a YAML file whose top level must be a mapping.

    Bounded: the file is checked before it is opened (a regular file of at most
    TEXT_FILE_CAP_BYTES, no NUL byte, UTF-8), parsed with libyaml's C loader when installed,
    and refused in one line when it nests deeper than MAX_DEPTH, holds a number of more than
    MAX_DIGITS digits, or uses more than MAX_ALIASES aliases (checked on the event stream,
    before anything is built)."""
    source = str(path)
    if text is None:
        problem, text = read_text(path)
        if problem == "no such file":
            raise ProtocolError(source, "", "no such file", show_got=False)
        if problem is not None and problem.startswith("is a directory"):
            raise ProtocolError(source, "", "expected a YAML file, got a directory", show_got=False)
        if problem is not None:
            raise ProtocolError(source, "", problem, show_got=False)
    elif len(text) > TEXT_FILE_CAP_BYTES:
        raise ProtocolError(
            source, "", f"expected at most {TEXT_FILE_CAP_BYTES:,} characters", show_got=False
        )
    try:
        _check_shape(text)
        document = yaml.load(text, Loader=_Loader)  # a safe loader (C or Python)
    except _TooBig as exc:
        raise ProtocolError(source, "", str(exc), show_got=False) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "somewhere"
        raise ProtocolError(
            source, "", f"malformed YAML at {where}: {_one_line(exc.problem)}", show_got=False
        ) from None
    except yaml.YAMLError as exc:
        raise ProtocolError(
            source, "", f"malformed YAML: {_one_line(str(exc))}", show_got=False
        ) from None
    except (ValueError, RecursionError, MemoryError) as exc:  # what the checks above forbid
        raise ProtocolError(
            source, "", f"cannot be read as YAML: {_one_line(str(exc))[:200]}", show_got=False
        ) from None
    if document is None:
        raise ProtocolError(
            source, "", "the file is empty; expected a mapping of keys", show_got=False
        )
    if not isinstance(document, dict):
        raise ProtocolError(source, "", "expected a mapping of keys at the top level", document)
    return document


class _TooBig(Exception):
    """The document is beyond a limit of :func:`load_yaml_mapping` (the message says which)."""


_NUMBER = re.compile(r"[-+]?(0[xob])?[0-9_.]+([eE][-+]?[0-9]+)?")


def _check_shape(text: str) -> None:
    """Walk the parser's events (no objects built, no recursion) for the limits."""
    depth = aliases = 0
    for event in yaml.parse(text, Loader=_Loader):
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_DEPTH:
                raise _TooBig(f"{_at(event)}: lists and mappings nest more than {MAX_DEPTH} deep")
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1
        elif isinstance(event, yaml.AliasEvent):
            aliases += 1
            if aliases > MAX_ALIASES:
                raise _TooBig(f"{_at(event)}: more than {MAX_ALIASES} aliases")
        elif isinstance(event, yaml.ScalarEvent) and not event.style:  # plain: None or ""
            value = event.value
            digits = sum(c.isdigit() for c in value)
            if digits > MAX_DIGITS and _NUMBER.fullmatch(value):
                raise _TooBig(
                    f"{_at(event)}: a number of {digits:,} digits; expected at most {MAX_DIGITS}"
                )


def _at(event: Any) -> str:
    mark = event.start_mark
    return f"line {mark.line + 1}, column {mark.column + 1}" if mark else "somewhere"


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


@dataclass(frozen=True)
class Bound:
    """The closed range ``[low, high]`` (``(low, high]`` when ``low_open``) a number must lie
    in, with its unit; ``str()`` is how messages and documents write it: ``(0, 5] s``."""

    low: float
    high: float
    unit: str = ""
    low_open: bool = False

    def __post_init__(self) -> None:
        if not self.low <= self.high:
            raise ValueError(f"a bound's low {self.low} is above its high {self.high}")

    def __contains__(self, value: float) -> bool:
        above_low = value > self.low if self.low_open else value >= self.low
        return above_low and value <= self.high

    def __str__(self) -> str:
        text = f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}]"
        return f"{text} {self.unit}" if self.unit else text


class Section:
    """One mapping in a YAML document, read key by key."""

    def __init__(self, source: str, path: str, data: object) -> None:
        self.source = source
        self.path = path
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ProtocolError(source, path, "expected a mapping", data)
        self.data: dict[str, Any] = data
        self._seen: set[str] = set()

    def key_path(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str, expected: str, got: object = _MISSING) -> ProtocolError:
        if got is _MISSING:
            return ProtocolError(self.source, self.key_path(key), expected, show_got=False)
        return ProtocolError(self.source, self.key_path(key), expected, got)

    def has(self, key: str) -> bool:
        return key in self.data

    def expect(self, *keys: str) -> None:
        """Declare optional keys as known (for the unknown-key message) without reading them."""
        self._seen.update(keys)

    def raw(self, key: str, default: object = _MISSING) -> Any:
        self._seen.add(key)
        if key not in self.data:
            if default is _MISSING:
                raise self.error(key, "missing required key")
            return default
        return self.data[key]

    def section(self, key: str, required: bool = False) -> Section:
        value = self.raw(key, _MISSING if required else None)
        return Section(self.source, self.key_path(key), value)

    def number(
        self,
        key: str,
        default: object = _MISSING,
        *,
        positive: bool = False,
        minimum: float | None = None,
        maximum: float | None = None,
    ) -> float:
        value = self.raw(key, default)
        return check_number(self, key, value, positive=positive, minimum=minimum, maximum=maximum)

    def bounded(self, key: str, default: object, bound: Bound) -> float:
        """A finite number within ``bound``; the message names the range."""
        value = self.raw(key, default)
        expected = f"expected a number in {bound}"
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(key, expected, value)
        if not math.isfinite(value) or value not in bound:
            raise self.error(key, expected, value)
        return float(value)

    def bounded_integer(self, key: str, default: object, bound: Bound) -> int:
        """A whole number within ``bound``; the message names the range."""
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value not in bound:
            raise self.error(key, f"expected a whole number in {bound}", value)
        return value

    def integer(
        self,
        key: str,
        default: object = _MISSING,
        *,
        minimum: int | None = None,
        maximum: int | None = None,
    ) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, "expected a whole number", value)
        if minimum is not None and value < minimum:
            raise self.error(key, f"expected a whole number >= {minimum}", value)
        if maximum is not None and value > maximum:
            raise self.error(key, f"expected a whole number <= {maximum}", value)
        return value

    def boolean(self, key: str, default: object = _MISSING) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, "expected true or false", value)
        return value

    def string(self, key: str, default: object = _MISSING) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str) or not value.strip():
            raise self.error(key, "expected a non-empty text", value)
        return value

    def choice(self, key: str, choices: Sequence[str], default: object = _MISSING) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str) or value not in choices:
            raise self.error(key, "expected one of " + ", ".join(choices), value)
        return value

    def interval(self, key: str, default: object = _MISSING) -> tuple[float, float]:
        value = self.raw(key, default)
        if not isinstance(value, list | tuple) or len(value) != 2:
            raise self.error(key, "expected [min, max]", value)
        low = check_number(self, f"{key}[0]", value[0])
        high = check_number(self, f"{key}[1]", value[1])
        if low > high:
            raise self.error(key, f"min {low:g} is above max {high:g}", _MISSING)
        return low, high

    def format_version(self, current: int) -> int:
        """``format_version`` (default ``current``): refused when newer than this prefex reads."""
        version = self.integer("format_version", current, minimum=1)
        if version > current:
            raise self.error(
                "format_version",
                f"expected {current} or lower (this file is for a newer prefex)",
                version,
            )
        return version

    def finish(self) -> None:
        """Reject keys nobody asked for: they are usually typos of real keys."""
        for key in self.data:
            if key not in self._seen:
                known = ", ".join(sorted(self._seen)) or "none"
                raise self.error(str(key), f"unknown key (known keys here: {known})")


def check_number(
    section: Section,
    key: str,
    value: object,
    *,
    positive: bool = False,
    minimum: float | None = None,
    maximum: float | None = None,
) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        expected = "a positive number" if positive else "a number"
        raise section.error(key, f"expected {expected}", value)
    number = float(value)
    if positive and number <= 0:
        raise section.error(key, "expected a positive number", value)
    if minimum is not None and number < minimum:
        raise section.error(key, f"expected a number >= {minimum:g}", value)
    if maximum is not None and number > maximum:
        raise section.error(key, f"expected a number <= {maximum:g}", value)
    return number


def mapping_items(section: Section, key: str) -> Mapping[str, Any]:
    """The raw mapping under ``key`` (for keyed tables such as feature ranges)."""
    value = section.raw(key)
    if not isinstance(value, dict):
        raise section.error(key, "expected a mapping", value)
    return value
