"""``@frozen`` records behave as the standard library's frozen dataclasses do."""

from __future__ import annotations

import dataclasses
import pickle
from dataclasses import FrozenInstanceError, dataclass, field
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from prefex_cli.records import events, session
from prefex_cli.records.base import _LAYOUTS, frozen


@frozen
class Ours:
    a: int
    b: str = "b"
    c: list[int] | None = field(default_factory=list)
    d: float = field(default=0.5, repr=False)


@dataclass(frozen=True)
class Theirs:
    a: int
    b: str = "b"
    c: list[int] | None = field(default_factory=list)
    d: float = field(default=0.5, repr=False)


@frozen
class Checked:
    """A record with a __post_init__."""

    low: float
    high: float

    def __post_init__(self) -> None:
        if self.low > self.high:
            raise ValueError("low > high")
        object.__setattr__(self, "low", float(self.low))


def test_arguments_defaults_and_factories() -> None:
    record = Ours(1)
    assert (record.a, record.b, record.c, record.d) == (1, "b", [], 0.5)
    assert Ours(1).c is not Ours(1).c  # a fresh default per record
    assert Ours(2, "x", [3], d=1.5) == Ours(a=2, b="x", c=[3], d=1.5)
    assert Checked(1, 2).low == 1.0 and isinstance(Checked(1, 2).low, float)
    with pytest.raises(ValueError, match="low > high"):
        Checked(3, 2)


def test_wrong_arguments_name_the_class_and_argument() -> None:
    with pytest.raises(TypeError, match=r"^Ours\(\) missing required argument 'a'$"):
        Ours()  # type: ignore[call-arg]
    with pytest.raises(TypeError, match=r"^Ours\(\) got an unexpected argument 'z'$"):
        Ours(1, z=2)  # type: ignore[call-arg]
    with pytest.raises(TypeError, match=r"^Ours\(\) takes 4 arguments but 5 were given$"):
        Ours(1, "b", [], 0.5, 9)  # type: ignore[call-arg]
    with pytest.raises(TypeError, match=r"^Ours\(\) got multiple values for argument 'a'$"):
        Ours(1, a=2)  # type: ignore[misc]


def test_frozen() -> None:
    record = Ours(1)
    with pytest.raises(FrozenInstanceError, match="cannot assign to field 'a'"):
        record.a = 2  # type: ignore[misc]
    with pytest.raises(FrozenInstanceError, match="cannot delete field 'b'"):
        del record.b
    assert record.a == 1


values = st.tuples(st.integers(), st.text(max_size=5), st.lists(st.integers(), max_size=3))


@given(values, values)
def test_equality_hash_and_repr_as_the_standard_dataclass(x: Any, y: Any) -> None:
    ours_x, ours_y, theirs_x, theirs_y = Ours(*x), Ours(*y), Theirs(*x), Theirs(*y)
    assert (ours_x == ours_y) is (theirs_x == theirs_y)
    assert repr(ours_x).replace("Ours", "Theirs") == repr(theirs_x)
    assert hash(Ours(x[0], x[1], None, x[0])) == hash(Theirs(x[0], x[1], None, x[0]))
    assert ours_x != theirs_x  # another class is never equal
    with pytest.raises(TypeError, match="unhashable type: 'list'"):
        hash(ours_x)


def test_dataclass_functions_and_pickle() -> None:
    record = Ours(1, "x", [2])
    assert dataclasses.is_dataclass(record)
    assert [f.name for f in dataclasses.fields(record)] == ["a", "b", "c", "d"]
    assert dataclasses.replace(record, b="y") == Ours(1, "y", [2])
    assert dataclasses.asdict(record) == {"a": 1, "b": "x", "c": [2], "d": 0.5}
    assert pickle.loads(pickle.dumps(record)) == record
    assert Ours.__doc__ == "Ours(a, b, c, d)"
    assert Checked.__doc__ == "A record with a __post_init__."


def test_every_session_record_is_frozen_by_the_shared_methods() -> None:
    classes = [
        value
        for module in (events, session)
        for value in vars(module).values()
        if isinstance(value, type) and dataclasses.is_dataclass(value)
    ]
    assert len(classes) >= 30
    assert [c.__name__ for c in classes if c not in _LAYOUTS] == []
