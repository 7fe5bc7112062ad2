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
    names: tuple[str, ...]  # every field: equality and hash
    shown: tuple[str, ...]  # the repr's fields


_LAYOUTS: dict[type, _Layout] = {}


def _init(self: Any, *args: Any, **kwargs: Any) -> None:
    cls = type(self)
    layout = _LAYOUTS[cls]
    if len(args) > len(layout.init):
        raise TypeError(
            f"{cls.__qualname__}() takes {len(layout.init)} arguments but {len(args)} were given"
        )
    for name in kwargs:
        if name not in layout.names:
            raise TypeError(f"{cls.__qualname__}() got an unexpected argument {name!r}")
    for index, field in enumerate(layout.init):
        name = field.name
        if index < len(args):
            if name in kwargs:
                raise TypeError(f"{cls.__qualname__}() got multiple values for argument {name!r}")
            value = args[index]
        elif name in kwargs:
            value = kwargs[name]
        elif field.default is not dataclasses.MISSING:
            value = field.default
        elif field.default_factory is not dataclasses.MISSING:
            value = field.default_factory()
        else:
            raise TypeError(f"{cls.__qualname__}() missing required argument {name!r}")
        object.__setattr__(self, name, value)
    post_init = getattr(self, "__post_init__", None)
    if post_init is not None:
        post_init()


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
    _LAYOUTS[cls] = _Layout(
        tuple(field for field in fields if field.init),
        tuple(field.name for field in fields),
        tuple(field.name for field in fields if field.repr),
    )
    for name, method in _METHODS.items():
        if name not in cls.__dict__:  # a record's own method stays
            setattr(cls, name, method)
    return cls
