"""Frozen record dataclasses to and from JSON objects, checked field by field against their types.

Every record of a session file (metadata, events, learning records) is a frozen dataclass whose
field annotations say what each JSON value must be. :func:`decode` builds the record from a
parsed JSON object and raises :class:`~prefex_cli.errors.RecordError` naming the field path
(``metadata.segment.index``) and what was expected; :func:`encode` turns a record back into
JSON-able values (enums as their values, tuples as lists, nested records as objects).

Supported annotations: ``int``, ``float`` (an int is accepted), ``str``, ``bool``, a StrEnum,
``X | None``, ``tuple[X, ...]``, ``tuple[X, Y]``, ``list[X]``, ``dict[str, X]``, a nested
record dataclass, and ``Any`` (taken as it is). A field with a default may be missing; a key
the record does not declare goes to its ``extra`` field when it has one (so a newer writer's
additions survive a round trip), and is ignored otherwise.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from collections.abc import Callable, Mapping
from functools import cache
from typing import Any, TypeVar

from ..errors import RecordError

R = TypeVar("R")
EXTRA = "extra"


def decode(cls: type[R], value: object, where: str) -> R:
    """The record ``cls`` from the JSON object ``value``; RecordError naming ``where.field``."""
    result: R = _record_converter(cls)(value, where)  # type: ignore[arg-type]  # (hashable)
    return result


def encode(record: object) -> dict[str, Any]:
    """The JSON-able object of a record (the inverse of :func:`decode`)."""
    document: dict[str, Any] = {}
    for field in dataclasses.fields(record):  # type: ignore[arg-type]
        value = getattr(record, field.name)
        if field.name == EXTRA:
            document.update(value)
        else:
            document[field.name] = _plain(value)
    return document


def _plain(value: object) -> Any:
    if isinstance(value, enum.Enum):
        return value.value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return encode(value)
    if isinstance(value, tuple | list):
        return [_plain(item) for item in value]
    if isinstance(value, Mapping):
        return {str(key): _plain(item) for key, item in value.items()}
    return value


Converter = Callable[[object, str], Any]


@cache
def _record_converter(cls: type) -> Converter:
    """The converter of one record class, built once from its fields and their annotations
    (a session file decodes thousands of records of a few dozen classes)."""
    hints = typing.get_type_hints(cls)
    plan = [
        (
            field.name,
            _converter(hints[field.name]),
            field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING,
        )
        for field in dataclasses.fields(cls)
        if field.name != EXTRA
    ]
    has_extra = EXTRA in hints

    def convert(value: object, where: str) -> Any:
        if not isinstance(value, Mapping):
            raise RecordError(where, "an object", value)
        known: dict[str, Any] = {}
        for name, field_converter, required in plan:
            if name in value:
                known[name] = field_converter(value[name], f"{where}.{name}")
            elif required:
                raise RecordError(f"{where}.{name}", "a value (the field is required)", None)
        if has_extra:
            known[EXTRA] = {k: v for k, v in value.items() if k not in hints}
        return cls(**known)

    return convert


def _converter(hint: Any) -> Converter:
    """What checks and converts a JSON value against the annotation ``hint``."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is Any:
        return lambda value, where: value
    if origin in (typing.Union, types.UnionType):
        inner = [arg for arg in args if arg is not type(None)]
        some = _converter(inner[0] if len(inner) == 1 else Any)
        if type(None) not in args:
            return some
        return lambda value, where: None if value is None else some(value, where)
    if origin is tuple:
        return _tuple_converter(args)
    if origin is list:
        item = _converter(args[0])

        def as_list(value: object, where: str) -> list[Any]:
            if not isinstance(value, list):
                raise RecordError(where, "a list", value)
            return [item(entry, f"{where}[{i}]") for i, entry in enumerate(value)]

        return as_list
    if origin is dict:
        entry_converter = _converter(args[1])

        def as_dict(value: object, where: str) -> dict[str, Any]:
            if not isinstance(value, Mapping):
                raise RecordError(where, "an object", value)
            return {str(k): entry_converter(v, f"{where}.{k}") for k, v in value.items()}

        return as_dict
    if isinstance(hint, type):
        return _scalar_converter(hint)
    raise TypeError(f"unsupported record annotation {hint!r}")  # a bug, not input


def _tuple_converter(args: tuple[Any, ...]) -> Converter:
    if len(args) == 2 and args[1] is Ellipsis:
        item = _converter(args[0])

        def as_tuple(value: object, where: str) -> tuple[Any, ...]:
            if not isinstance(value, list | tuple):
                raise RecordError(where, "a list", value)
            return tuple(item(entry, f"{where}[{i}]") for i, entry in enumerate(value))

        return as_tuple
    items = [_converter(arg) for arg in args]

    def as_fixed(value: object, where: str) -> tuple[Any, ...]:
        if not isinstance(value, list | tuple):
            raise RecordError(where, "a list", value)
        if len(value) != len(items):
            raise RecordError(where, f"a list of {len(items)}", value)
        pairs = enumerate(zip(items, value, strict=True))
        return tuple(convert(entry, f"{where}[{i}]") for i, (convert, entry) in pairs)

    return as_fixed


def _scalar_converter(hint: type) -> Converter:
    if dataclasses.is_dataclass(hint):
        return lambda value, where: _record_converter(hint)(value, where)  # (built on first use)
    if issubclass(hint, enum.Enum):
        return _enum_converter(hint)
    if hint not in _PLAIN:
        raise TypeError(f"unsupported record annotation {hint!r}")  # a bug, not input
    return _PLAIN[hint]


def _enum_converter(hint: type[enum.Enum]) -> Converter:
    def as_member(value: object, where: str) -> Any:
        try:
            return hint(value)
        except ValueError:
            valid = ", ".join(str(member.value) for member in hint)
            raise RecordError(where, f"one of {valid}", value) from None

    return as_member


def _bool(value: object, where: str) -> bool:
    if not isinstance(value, bool):
        raise RecordError(where, "true or false", value)
    return value


def _int(value: object, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise RecordError(where, "a whole number", value)
    return value


def _float(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise RecordError(where, "a number", value)
    return float(value)


def _str(value: object, where: str) -> str:
    if not isinstance(value, str):
        raise RecordError(where, "a text", value)
    return value


_PLAIN: dict[type, Converter] = {bool: _bool, int: _int, float: _float, str: _str}


def finite_or_none(value: float | None) -> float | None:
    """NaN and infinities as None (JSON has neither; the writer would write null)."""
    return None if value is None or not math.isfinite(value) else value
