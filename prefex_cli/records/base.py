"""``@frozen``: a record, a frozen dataclass whose methods are shared, not compiled per class.

Every record of a session file is a frozen dataclass (fields(), replace(), asdict() and the
type checkers see one). The standard decorator compiles six methods from source for each class
(``__init__``, ``__repr__``, ``__eq__``, ``__hash__``, ``__setattr__``, ``__delattr__``): for
the 36 session records that is 216 compilations and about 20 ms at import, a third of what
``prefex inspect`` adds to ``prefex --help``. A record instead takes the standard field
processing without generated code, and these methods written once in this module, which
behave as the generated ones do: positional or keyword arguments in field order, defaults and
default factories, ``__post_init__``, equality and hash over the fields' values for two records
of the same class, ``Name(field=value, ...)`` as repr, and FrozenInstanceError on assignment.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple, TypeVar, dataclass_transform

T = TypeVar("T", bound=type)


class _Layout(NamedTuple):
    """A record class's fields, as its shared methods need them."""

    init: tuple[dataclasses.Field[Any], ...]  # the __init__ arguments, in order
    accepted: frozenset[str]  # their names
    names: tuple[str, ...]  # every field: equality and hash
    shown: tuple[str, ...]  # the repr's fields
    post_init: bool  # the class has a __post_init__


_LAYOUTS: dict[type, _Layout] = {}
_ABSENT = object()


def _init(self: Any, *args: Any, **kwargs: Any) -> None:
    cls = type(self)
    layout = _LAYOUTS[cls]
    if args:
        kwargs = _as_keywords(cls.__qualname__, layout, args, kwargs)
    if not kwargs.keys() <= layout.accepted:
        unexpected = next(name for name in kwargs if name not in layout.accepted)
        raise TypeError(f"{cls.__qualname__}() got an unexpected argument {unexpected!r}")
    for field in layout.init:
        value = kwargs.get(field.name, _ABSENT)
        if value is _ABSENT:
            if field.default is not dataclasses.MISSING:
                value = field.default
            elif field.default_factory is not dataclasses.MISSING:
                value = field.default_factory()
            else:
                raise TypeError(f"{cls.__qualname__}() missing required argument {field.name!r}")
        object.__setattr__(self, field.name, value)
    if layout.post_init:
        self.__post_init__()


def _as_keywords(
    name: str, layout: _Layout, args: tuple[Any, ...], kwargs: dict[str, Any]
) -> dict[str, Any]:
    """The positional arguments named after the fields, merged with the keyword ones."""
    if len(args) > len(layout.init):
        raise TypeError(f"{name}() takes {len(layout.init)} arguments but {len(args)} were given")
    merged = {field.name: value for field, value in zip(layout.init, args, strict=False)}
    for key in kwargs:
        if key in merged:
            raise TypeError(f"{name}() got multiple values for argument {key!r}")
    return merged | kwargs


def _values(record: Any) -> tuple[Any, ...]:
    return tuple(getattr(record, name) for name in _LAYOUTS[type(record)].names)


def _eq(self: Any, other: object) -> bool:
    if other.__class__ is not self.__class__:
        return NotImplemented
    return _values(self) == _values(other)


def _hash(self: Any) -> int:
    return hash(_values(self))


def _repr(self: Any) -> str:
    inner = ", ".join(f"{name}={getattr(self, name)!r}" for name in _LAYOUTS[type(self)].shown)
    return f"{type(self).__qualname__}({inner})"


def _setattr(self: Any, name: str, value: object) -> None:
    raise dataclasses.FrozenInstanceError(f"cannot assign to field {name!r}")


def _delattr(self: Any, name: str) -> None:
    raise dataclasses.FrozenInstanceError(f"cannot delete field {name!r}")


_METHODS = {
    "__init__": _init,
    "__eq__": _eq,
    "__hash__": _hash,
    "__repr__": _repr,
    "__setattr__": _setattr,
    "__delattr__": _delattr,
}


@dataclass_transform(frozen_default=True, field_specifiers=(dataclasses.field,))
def frozen(cls: T) -> T:
    """The class as a frozen record: a dataclass with the shared methods above."""
    undocumented = not cls.__doc__
    if undocumented:  # else the decorator works one out from inspect.signature (10 ms, once)
        cls.__doc__ = cls.__name__
    dataclasses.dataclass(init=False, repr=False, eq=False)(cls)  # the fields, in place
    fields = dataclasses.fields(cls)
    if undocumented:
        cls.__doc__ = f"{cls.__name__}({', '.join(field.name for field in fields)})"
    init = tuple(field for field in fields if field.init)
    _LAYOUTS[cls] = _Layout(
        init,
        frozenset(field.name for field in init),
        tuple(field.name for field in fields),
        tuple(field.name for field in fields if field.repr),
        hasattr(cls, "__post_init__"),
    )
    for name, method in _METHODS.items():
        if name not in cls.__dict__:  # a record's own method stays
            setattr(cls, name, method)
    return cls
