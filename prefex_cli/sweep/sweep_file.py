"""A sweep file: a base protocol, the settings to vary, the participants per cell, the target.

A sweep file (``protocols/ramella2024-sweep.yaml`` lists every key, commented) reads::

    format_version: 1
    name: comparisons-needed
    protocol: ramella2024.yaml        # the base protocol, relative to this file
    participants: 120                 # simulated participants per cell
    seed: 0                           # participant p's random streams: this seed and p
    chunk: 10                         # participants per unit of work (results do not depend on it)
    target: {top1: 0.5}               # top1 >= x, regret <= x or alignment >= x (median)
    set:                              # settings of every cell
      comparisons: 30
    axes:                             # every combination of these values is one cell
      participant.model: [linear, ideal, mixed]
      learning.stop: [none, auto]

A setting is either a key of the protocol file written as its dotted path (``comparisons``,
``batch.size``, ``learning.acquisition``, ``learning.stop``, any other), checked exactly as the
protocol loader checks it, or a setting of the simulated participants (``PARTICIPANT_KEYS``).
Every error is a ProtocolError naming the sweep file and the key (``axes.learning.beta``), or
the cell whose combination of values the protocol refuses.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import orjson

from .. import __version__
from ..errors import PrefexError, ProtocolError
from ..protocol import ProtocolSpec, parse_protocol
from ..simulate import PREFERENCES, SimulationConfig
from ..yaml_section import Section, check_number, load_yaml_mapping

SWEEP_FORMAT_VERSION = 1
MAX_PARTICIPANTS = 100_000
MAX_CELLS = 10_000
MAX_CHUNK = 1_000
TARGET_METRICS = ("top1", "regret", "alignment")

#: The simulated participants' settings (prefex simulate's options of the same names).
PARTICIPANT_KEYS: dict[str, str] = {
    "participant.model": "who the participants are: linear, ideal or mixed",
    "participant.beta": "their true rationality (softmax of the reward difference), > 0",
    "participant.ideal_share": "the share of ideal-point participants when mixed, in [0, 1]",
    "participant.equal_delta": "APReL's weak-comparison delta of their answers, >= 0",
    "participant.equal_threshold": "below this reward difference they answer 'about equal'",
    "participant.position_bias": "reward added to the second profile of a pair (order effect)",
}
PARTICIPANT_DEFAULTS: dict[str, Any] = {
    "participant.model": "linear",
    "participant.beta": 5.0,
    "participant.ideal_share": 0.5,
    "participant.equal_delta": 0.0,
    "participant.equal_threshold": 0.0,
    "participant.position_bias": 0.0,
}


@dataclass(frozen=True)
class Target:
    """The accuracy the lab asks for: ``metric`` (top1, regret, alignment) reaching ``value``
    (at least, except regret: at most)."""

    metric: str
    value: float

    @property
    def lower_is_better(self) -> bool:
        return self.metric == "regret"

    def reached(self, observed: float) -> bool:
        if math.isnan(observed):
            return False
        return observed <= self.value if self.lower_is_better else observed >= self.value

    def describe(self) -> str:
        sign = "<=" if self.lower_is_better else ">="
        name = "median alignment" if self.metric == "alignment" else self.metric
        return f"{name} {sign} {self.value:g}"


@dataclass(frozen=True)
class Cell:
    """One combination of the axes' values: its settings (``values``: axis key -> value, in
    the file's order), the simulated study it runs and the identity of its results."""

    index: int
    values: tuple[tuple[str, Any], ...]
    config: SimulationConfig
    key: str  # hash of everything the results depend on (settings, seed, prefex version)

    @property
    def label(self) -> str:
        return ", ".join(f"{name}={describe_value(value)}" for name, value in self.values) or "base"

    @property
    def participants(self) -> int:
        return self.config.participants

    def short_label(self, names: dict[str, str]) -> str:
        """The label with the axes' short names (:func:`short_names`)."""
        parts = (f"{names.get(n, n)}={describe_value(v)}" for n, v in self.values)
        return ", ".join(parts) or "base"


@dataclass(frozen=True)
class SweepSpec:
    name: str
    description: str
    source: str
    protocol_path: str
    participants: int
    seed: int
    chunk: int
    target: Target
    fixed: tuple[tuple[str, Any], ...]
    axes: tuple[tuple[str, tuple[Any, ...]], ...]
    cells: tuple[Cell, ...]

    @property
    def axis_names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.axes)

    @property
    def short_names(self) -> dict[str, str]:
        """Each axis by the last part of its key (``learning.stop``: stop), or by its whole
        key where two axes end alike (participant.model and learning.model)."""
        last = [name.rsplit(".", 1)[-1] for name in self.axis_names]
        return {
            name: short if last.count(short) == 1 else name
            for name, short in zip(self.axis_names, last, strict=True)
        }

    def to_dict(self) -> dict[str, Any]:
        return {
            "format_version": SWEEP_FORMAT_VERSION,
            "name": self.name,
            "description": self.description,
            "protocol": self.protocol_path,
            "participants": self.participants,
            "seed": self.seed,
            "chunk": self.chunk,
            "target": {self.target.metric: self.target.value},
            "set": dict(self.fixed),
            "axes": {name: list(values) for name, values in self.axes},
            "prefex": __version__,
            "cells": [
                {"index": c.index, "key": c.key, "label": c.label, "values": dict(c.values)}
                for c in self.cells
            ],
        }


def describe_value(value: Any) -> str:
    """A value as a sweep file writes it: ``auto``, ``5``, ``{p_best: 0.9}``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}: {describe_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(describe_value(v) for v in value) + "]"
    return str(value)


def load_sweep(path: Path | str, participants: int | None = None) -> SweepSpec:
    """Read and check a sweep file and every cell it defines; ProtocolError on any problem.
    ``participants``: per cell, instead of the file's."""
    source = str(path)
    top = Section(source, "", load_yaml_mapping(path))
    top.format_version(SWEEP_FORMAT_VERSION)
    name = top.string("name", Path(source).stem or "sweep")
    description = str(top.raw("description", ""))
    protocol_name = top.string("protocol")
    in_file = top.integer("participants", minimum=1, maximum=MAX_PARTICIPANTS)
    count = in_file if participants is None else min(participants, MAX_PARTICIPANTS)
    seed = top.integer("seed", 0, minimum=0)
    chunk = top.integer("chunk", 10, minimum=1, maximum=MAX_CHUNK)
    target = _target(top.section("target", required=True))
    fixed_section = top.section("set")
    axes_section = top.section("axes")
    top.finish()

    protocol_path = Path(source).parent / protocol_name
    document = _base_document(top, protocol_path)
    fixed = tuple((str(key), value) for key, value in fixed_section.data.items())
    for key, value in fixed:
        _check_setting(fixed_section, key, value, document, str(protocol_path))
    axes = _axes(axes_section, dict(fixed), document, str(protocol_path))
    cells = _cells(source, fixed, axes, document, str(protocol_path), count, seed)
    return SweepSpec(
        name=name,
        description=description,
        source=source,
        protocol_path=protocol_name,
        participants=count,
        seed=seed,
        chunk=chunk,
        target=target,
        fixed=fixed,
        axes=axes,
        cells=cells,
    )


def _target(section: Section) -> Target:
    given = [key for key in TARGET_METRICS if section.has(key)]
    if len(given) != 1:
        raise ProtocolError(
            section.source,
            section.path,
            "expected one of " + ", ".join(TARGET_METRICS) + " with the value to reach",
            section.data if section.data else None,
        )
    metric = given[0]
    value = section.number(metric, minimum=-1.0 if metric == "alignment" else 0.0, maximum=1.0)
    section.finish()
    return Target(metric, value)


def _base_document(top: Section, path: Path) -> dict[str, Any]:
    try:
        document = load_yaml_mapping(path)
        parse_protocol(copy.deepcopy(document), str(path))
    except ProtocolError as exc:
        raise top.error("protocol", f"the base protocol does not load ({exc.message})") from None
    return document


def _axes(
    section: Section, fixed: dict[str, Any], document: dict[str, Any], protocol: str
) -> tuple[tuple[str, tuple[Any, ...]], ...]:
    axes = []
    for key, values in section.data.items():
        key = str(key)
        if key in fixed:
            raise section.error(key, "is also under set; give a setting either a value or an axis")
        if not isinstance(values, list) or not values:
            raise section.error(key, "expected a list of the values to try", values)
        for value in values:
            _check_setting(section, key, value, document, protocol)
        labels = [_canonical(value) for value in values]
        if len(set(labels)) != len(labels):
            raise section.error(key, "expected distinct values", values)
        axes.append((key, tuple(values)))
    return tuple(axes)


def _check_setting(
    section: Section, key: str, value: Any, document: dict[str, Any], protocol: str
) -> None:
    """One setting alone on the base protocol: the same checks as the protocol loader's."""
    if key.startswith("participant."):
        _participant(section, key, value)
        return
    try:
        parse_protocol(_override(document, {key: value}), protocol)
    except ProtocolError as exc:
        raise _named(section, key, exc) from None
    except PrefexError as exc:
        raise section.error(key, exc.message) from None


def _participant(section: Section, key: str, value: Any) -> Any:
    if key not in PARTICIPANT_KEYS:
        known = ", ".join(PARTICIPANT_KEYS)
        raise section.error(key, f"unknown participant setting (known: {known})")
    if key == "participant.model":
        if value not in PREFERENCES:
            raise section.error(key, "expected one of " + ", ".join(PREFERENCES), value)
        return value
    if key == "participant.beta":
        return check_number(section, key, value, positive=True)
    if key == "participant.ideal_share":
        return check_number(section, key, value, minimum=0.0, maximum=1.0)
    if key == "participant.position_bias":
        return check_number(section, key, value)
    return check_number(section, key, value, minimum=0.0)


def _named(section: Section, key: str, exc: ProtocolError) -> ProtocolError:
    """The protocol's refusal of ``key``, said of the sweep file's ``section.key``."""
    detail = exc.message.split(f"{exc.source}: ", 1)[-1]
    if exc.key and detail.startswith(f"{exc.key}: "):
        inner = detail[len(exc.key) + 2 :]
        where = section.key_path(key)
        if exc.key != key:
            where += f" ({exc.key})"
        return ProtocolError(section.source, where, inner, show_got=False)
    return ProtocolError(section.source, section.key_path(key), detail, show_got=False)


def _override(document: dict[str, Any], settings: Mapping[str, Any]) -> dict[str, Any]:
    """The base protocol document with each dotted key set to its value."""
    result = copy.deepcopy(document)
    for dotted, value in settings.items():
        if dotted.startswith("participant."):
            continue
        node = result
        *parents, last = dotted.split(".")
        for part in parents:
            child = node.get(part)
            if not isinstance(child, dict):
                child = {}
                node[part] = child
            node = child
        node[last] = copy.deepcopy(value)
    return result


def _cells(
    source: str,
    fixed: tuple[tuple[str, Any], ...],
    axes: tuple[tuple[str, tuple[Any, ...]], ...],
    document: dict[str, Any],
    protocol: str,
    participants: int,
    seed: int,
) -> tuple[Cell, ...]:
    combinations = list(itertools.product(*(values for _, values in axes)))
    if len(combinations) > MAX_CELLS:
        raise ProtocolError(
            source, "axes", f"expected at most {MAX_CELLS} cells, got {len(combinations)}"
        ) from None
    names = [name for name, _ in axes]
    cells = []
    for index, combination in enumerate(combinations):
        values = tuple(zip(names, combination, strict=True))
        settings = {**dict(fixed), **dict(values)}
        label = ", ".join(f"{n}={describe_value(v)}" for n, v in values) or "base"
        try:
            spec = parse_protocol(_override(document, settings), protocol)
            config = _config(spec, settings, participants, seed)
        except PrefexError as exc:
            detail = exc.message.split(f"{protocol}: ", 1)[-1]
            raise ProtocolError(source, f"cell {label}", detail, show_got=False) from None
        cells.append(Cell(index, values, config, cell_key(spec, settings, seed)))
    return tuple(cells)


def _config(
    spec: ProtocolSpec, settings: Mapping[str, Any], participants: int, seed: int
) -> SimulationConfig:
    who = participant_settings(settings)
    return SimulationConfig(
        protocol=spec,
        participants=participants,
        seed=seed,
        beta=who["participant.beta"],
        model_beta=spec.learning.beta,
        mode=spec.learning.mode.value,
        preference=who["participant.model"],
        ideal_share=who["participant.ideal_share"],
        equal_delta=who["participant.equal_delta"],
        equal_threshold=who["participant.equal_threshold"],
        position_bias=who["participant.position_bias"],
        jobs=1,
    )


def participant_settings(settings: Mapping[str, Any]) -> dict[str, Any]:
    """Every participant setting, defaults filled in, numbers as floats (5 and 5.0 are one
    setting)."""
    who = {**PARTICIPANT_DEFAULTS, **{k: v for k, v in settings.items() if k in PARTICIPANT_KEYS}}
    return {k: v if k == "participant.model" else float(v) for k, v in who.items()}


def cell_key(spec: ProtocolSpec, settings: Mapping[str, Any], seed: int) -> str:
    """What a cell's rows depend on, hashed: the resolved protocol (its name and description
    aside), the participants' settings, the seed and prefex's version. The participant count is
    not part of it: a cell grown from 100 to 200 participants keeps its first 100."""
    protocol = spec.to_dict()
    protocol.pop("name")
    protocol.pop("description")
    who = participant_settings(settings)
    identity = {"prefex": __version__, "protocol": protocol, "participant": who, "seed": seed}
    digest = hashlib.sha256(_canonical(identity).encode()).hexdigest()
    return digest[:16]


def _canonical(value: Any) -> str:
    return orjson.dumps(value, option=orjson.OPT_SORT_KEYS).decode()


def chunks(missing: Sequence[int], size: int) -> list[tuple[int, int]]:
    """Ranges [start, stop) of at most ``size`` participants covering the sorted indices
    ``missing``, cut at multiples of ``size`` (the same cuts however a sweep was interrupted)."""
    ranges: list[tuple[int, int]] = []
    for index in missing:
        if ranges and ranges[-1][1] == index and index % size != 0:
            ranges[-1] = (ranges[-1][0], index + 1)
        else:
            ranges.append((index, index + 1))
    return ranges
