"""Telemetry and motion-capture blocks to and from their JSON messages.

A block message holds columns: ``time_s`` (n,), ``clock_offset_ns``, per leg
(``right``/``left``) one list per field, plus the leg-independent columns. The host log time of
sample i is ``round(time_s[i] * 1e9) + clock_offset_ns``; the message's log time is that of its
first sample. Values are rounded at log time (channels.TELEMETRY_DECIMALS), so what the reader
returns equals ``np.round(value, decimals)`` exactly. NaN is written as null and read back as NaN.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import orjson
from numpy.typing import NDArray

from ..records.telemetry import MocapBlock, TelemetryBlock
from .channels import (
    BLOCK_SAMPLES,
    LEGS,
    MOCAP_DECIMALS,
    MOCAP_LEG_FIELDS,
    TELEMETRY_DECIMALS,
    TELEMETRY_LEG_FIELDS,
    UNKNOWN_UNTIL_STRIKE,
)

_OPTIONS = orjson.OPT_SERIALIZE_NUMPY
_TELEMETRY_LEG = tuple(name for name, _ in TELEMETRY_LEG_FIELDS)
_MOCAP_LEG = tuple(name for name, _ in MOCAP_LEG_FIELDS)

Message = tuple[int, bytes]  # (log_time_ns, JSON payload)


def log_time_ns(time_s: float, clock_offset_ns: int) -> int:
    """Host log time of a sample at device time ``time_s`` (already rounded)."""
    return round(time_s * 1e9) + clock_offset_ns


def _leg_columns(
    block: Any, names: tuple[str, ...], decimals: dict[str, int], flag: str, leg: int
) -> dict[str, NDArray[Any]]:
    columns = {name: np.round(getattr(block, name)[:, leg], decimals[name]) for name in names}
    columns[flag] = getattr(block, flag)[:, leg].astype(np.uint8)
    return columns


def telemetry_columns(block: TelemetryBlock) -> dict[str, Any]:
    """The rounded columns of a block, in the shape of a /exo/telemetry_block message."""
    columns: dict[str, Any] = {"time_s": np.round(block.time_s, TELEMETRY_DECIMALS["time_s"])}
    for leg, name in enumerate(LEGS):
        columns[name] = _leg_columns(block, _TELEMETRY_LEG, TELEMETRY_DECIMALS, "heel_strike", leg)
    columns["assistance"] = np.round(block.assistance, TELEMETRY_DECIMALS["assistance"])
    columns["profile_id"] = np.ascontiguousarray(block.profile_id, dtype=np.int32)
    return columns


def mocap_columns(block: MocapBlock) -> dict[str, Any]:
    """The rounded columns of a block, in the shape of a /mocap/frames_block message."""
    columns: dict[str, Any] = {"time_s": np.round(block.time_s, MOCAP_DECIMALS["time_s"])}
    for leg, name in enumerate(LEGS):
        columns[name] = _leg_columns(block, _MOCAP_LEG, MOCAP_DECIMALS, "foot_contact", leg)
    return columns


def block_message(columns: dict[str, Any], clock_offset_ns: int) -> Message:
    """One block message from rounded columns (at least one sample)."""
    payload = orjson.dumps({**columns, "clock_offset_ns": int(clock_offset_ns)}, option=_OPTIONS)
    return log_time_ns(float(columns["time_s"][0]), clock_offset_ns), payload


class Decimator:
    """Picks one sample per ``1 / rate_hz`` of device time, across blocks of any length.

    The first sample whose ``floor(time_s * rate_hz)`` differs from the previous pick is kept.
    A flag column (heel strike, foot contact) is reported as "any since the previous pick", so
    a heel strike between two picks still shows in the decimated channel.
    """

    def __init__(self, rate_hz: float) -> None:
        self.rate_hz = rate_hz
        self._last_bucket: float = -np.inf
        self._carry = np.zeros(2, dtype=np.int64)

    def pick(
        self, time_s: NDArray[np.float64], flags: NDArray[Any]
    ) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
        """Indices kept (k,) and, per kept sample, whether each leg's flag was set since the
        previous kept sample (k, 2). ``flags`` is (n, 2)."""
        buckets = np.floor(time_s * self.rate_hz + 1e-6)  # 8.04 s * 25 Hz may be 200.99999
        previous = np.concatenate(([self._last_bucket], buckets[:-1]))
        kept = np.flatnonzero(buckets != previous)
        counts = np.cumsum(flags.astype(np.int64), axis=0)
        totals = counts[kept] + self._carry
        since = np.diff(np.vstack([np.zeros((1, 2), np.int64), totals]), axis=0) > 0
        if kept.size:
            self._last_bucket = float(buckets[kept[-1]])
            self._carry = counts[-1] - counts[kept[-1]]
        elif len(time_s):
            self._carry = self._carry + counts[-1]
        return kept, since


def sample_messages(
    columns: dict[str, Any],
    flag: str,
    clock_offset_ns: int,
    decimator: Decimator,
    scalars: tuple[str, ...],
) -> list[Message]:
    """Decimated per-sample messages from a block's rounded columns."""
    time_s = columns["time_s"]
    flags = np.column_stack([columns[leg][flag] for leg in LEGS])
    kept, since = decimator.pick(time_s, flags)
    if kept.size == 0:
        return []
    keys = (*(name for name in columns[LEGS[0]] if name != flag), flag)
    rows = []
    for side, leg in enumerate(LEGS):
        values = [columns[leg][name][kept].tolist() for name in keys[:-1]]
        rows.append(
            [
                dict(zip(keys, row, strict=True))
                for row in zip(*values, since[:, side].tolist(), strict=True)
            ]
        )
    _drop_unknown(rows, keys)
    times = time_s[kept].tolist()
    shared = (
        [
            dict(zip(scalars, row, strict=True))
            for row in zip(*(columns[name][kept].tolist() for name in scalars), strict=True)
        ]
        if scalars
        else [{}] * len(times)
    )
    dumps = orjson.dumps
    return [
        (
            log_time_ns(t, clock_offset_ns),
            dumps({"time_s": t, LEGS[0]: right, LEGS[1]: left, **extra}),
        )
        for t, right, left, extra in zip(times, rows[0], rows[1], shared, strict=True)
    ]


def _drop_unknown(rows: list[list[dict[str, Any]]], keys: tuple[str, ...]) -> None:
    """Leave out of the per-sample rows the fields that are still unknown (NaN): a schema
    number cannot be null (channels.UNKNOWN_UNTIL_STRIKE)."""
    for name in (k for k in keys if k in UNKNOWN_UNTIL_STRIKE):
        for leg_rows in rows:
            for row in leg_rows:
                if row[name] != row[name]:  # NaN
                    del row[name]


def _slice_columns(columns: dict[str, Any], start: int, stop: int) -> dict[str, Any]:
    return {
        name: (_slice_columns(value, start, stop) if isinstance(value, dict) else value[start:stop])
        for name, value in columns.items()
    }


class BlockEncoder:
    """Buffers incoming blocks of any length and encodes them as BLOCK_SAMPLES-sample block
    messages plus decimated sample messages.

    Encoding waits until ``buffer_samples`` are pending (or :meth:`drain`), so rounding and
    decimation run vectorized over many blocks at once; the writer drains at every flush, so
    buffering never holds back more than a flush interval.

    ``prompt_samples`` (a live viewer is attached, log/sink.py): the decimated sample messages
    of each incoming block are encoded at once, in :meth:`add`, instead of with its block
    messages. The messages are the same either way: the decimator runs on the sample stream
    whatever the block boundaries, and block messages are cut at the same samples.
    """

    def __init__(
        self,
        to_columns: Callable[[Any], dict[str, Any]],
        flag: str,
        scalars: tuple[str, ...],
        rate_hz: float,
        buffer_samples: int = 1000,
        prompt_samples: bool = False,
    ) -> None:
        self._to_columns = to_columns
        self._flag = flag
        self._scalars = scalars
        self._decimator = Decimator(rate_hz)
        self._buffer_samples = max(buffer_samples, BLOCK_SAMPLES)
        self._blocks: list[Any] = []
        self._count = 0
        self._offset_ns = 0
        self._prompt_samples = prompt_samples

    def add(self, block: Any, offset_ns: int) -> tuple[list[Message], list[Message]]:
        """Take ``block``; returns (block messages, sample messages) ready to be written."""
        blocks: list[Message] = []
        samples: list[Message] = []
        if len(block) == 0:
            return blocks, samples
        if self._count and offset_ns != self._offset_ns:
            blocks, samples = self.drain()
        self._blocks.append(block)
        self._count += len(block)
        self._offset_ns = offset_ns
        if self._prompt_samples:
            samples += sample_messages(
                self._to_columns(block), self._flag, offset_ns, self._decimator, self._scalars
            )
        if self._count >= self._buffer_samples:
            more_blocks, more_samples = self._encode(full_only=True)
            blocks += more_blocks
            samples += more_samples
        return blocks, samples

    def drain(self) -> tuple[list[Message], list[Message]]:
        """Encode everything pending, the last block message possibly short."""
        return self._encode(full_only=False)

    def _encode(self, full_only: bool) -> tuple[list[Message], list[Message]]:
        if not self._count:
            return [], []
        joined = (
            self._blocks[0]
            if len(self._blocks) == 1
            else type(self._blocks[0]).concat(self._blocks)
        )
        stop = (len(joined) // BLOCK_SAMPLES) * BLOCK_SAMPLES if full_only else len(joined)
        rest = joined.slice(stop, len(joined))
        self._blocks = [rest] if len(rest) else []
        self._count = len(rest)
        if stop == 0:
            return [], []
        columns = self._to_columns(joined.slice(0, stop))
        blocks = [
            block_message(_slice_columns(columns, start, start + BLOCK_SAMPLES), self._offset_ns)
            for start in range(0, stop, BLOCK_SAMPLES)
        ]
        if self._prompt_samples:  # encoded as they came in (add)
            return blocks, []
        samples = sample_messages(
            columns, self._flag, self._offset_ns, self._decimator, self._scalars
        )
        return blocks, samples


class _Columns:
    """Accumulates decoded block messages column by column (list.extend is the fast path)."""

    def __init__(self, leg_names: tuple[str, ...], flag: str, shared: tuple[str, ...]) -> None:
        self.leg_names = leg_names
        self.flag = flag
        self.shared = shared
        self.time_s: list[float] = []
        self.legs: dict[str, dict[str, list[Any]]] = {
            leg: {name: [] for name in (*leg_names, flag)} for leg in LEGS
        }
        self.columns: dict[str, list[Any]] = {name: [] for name in shared}
        self.offsets: list[int] = []
        self.counts: list[int] = []

    def add(self, message: dict[str, Any]) -> None:
        time_s = message["time_s"]
        self.time_s.extend(time_s)
        self.offsets.append(int(message["clock_offset_ns"]))
        self.counts.append(len(time_s))
        for leg in LEGS:
            side, mine = message[leg], self.legs[leg]
            for name, values in mine.items():
                values.extend(side[name])
        for name, values in self.columns.items():
            values.extend(message[name])

    def pair(self, name: str, dtype: type) -> NDArray[Any]:
        right = _array(self.legs["right"][name], dtype)
        left = _array(self.legs["left"][name], dtype)
        return np.column_stack([right, left]) if right.size else np.zeros((0, 2), dtype)

    def times(self) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        time_s = _array(self.time_s, np.float64)
        offsets = np.repeat(np.array(self.offsets, dtype=np.int64), self.counts)
        return time_s, np.rint(time_s * 1e9).astype(np.int64) + offsets


class TelemetryColumns(_Columns):
    """Decoded /exo/telemetry_block messages -> one TelemetryBlock and the host log times."""

    def __init__(self) -> None:
        super().__init__(_TELEMETRY_LEG, "heel_strike", ("assistance", "profile_id"))

    def finish(self) -> tuple[TelemetryBlock, NDArray[np.int64]]:
        time_s, log_ns = self.times()
        block = TelemetryBlock(
            time_s=time_s,
            **{name: self.pair(name, np.float64) for name in self.leg_names},
            heel_strike=self.pair("heel_strike", np.bool_),
            assistance=_array(self.columns["assistance"], np.float64),
            profile_id=_array(self.columns["profile_id"], np.int32),
        )
        return _in_time_order(block, log_ns)


class MocapColumns(_Columns):
    """Decoded /mocap/frames_block messages -> one MocapBlock and the host log times."""

    def __init__(self) -> None:
        super().__init__(_MOCAP_LEG, "foot_contact", ())

    def finish(self) -> tuple[MocapBlock, NDArray[np.int64]]:
        time_s, log_ns = self.times()
        block = MocapBlock(
            time_s=time_s,
            **{name: self.pair(name, np.float64) for name in self.leg_names},
            foot_contact=self.pair("foot_contact", np.bool_),
        )
        return _in_time_order(block, log_ns)


def _array(values: list[Any], dtype: type) -> NDArray[Any]:
    """A list of numbers as an array; null (written for NaN) becomes NaN."""
    try:
        return np.fromiter(values, dtype=dtype, count=len(values))
    except TypeError:
        return np.array(values, dtype=dtype)


def _in_time_order(block: Any, log_ns: NDArray[np.int64]) -> Any:
    """Sorted by host log time (stable), which a file written in order already is."""
    if log_ns.size < 2 or bool(np.all(log_ns[1:] >= log_ns[:-1])):
        return block, log_ns
    order = np.argsort(log_ns, kind="stable")
    sorted_block = type(block)(**{name: column[order] for name, column in vars(block).items()})
    return sorted_block, log_ns[order]
