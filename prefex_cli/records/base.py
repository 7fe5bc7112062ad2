"""``@frozen``: how every record of a session file is declared.

A record is a frozen dataclass with slots: immutable, compared and hashed by its fields' values,
and light (no per-instance ``__dict__``), so fields(), replace() and asdict() work on it and the
type checkers see a dataclass.
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar, dataclass_transform

T = TypeVar("T")


@dataclass_transform(frozen_default=True)
def frozen(cls: type[T]) -> type[T]:
    """Make ``cls`` a record: ``dataclass(frozen=True, slots=True)``."""
    made: type[Any] = dataclasses.dataclass(frozen=True, slots=True)(cls)
    return made
