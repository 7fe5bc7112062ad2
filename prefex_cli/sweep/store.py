"""A sweep's folder: results written as they arrive, found again after any interruption.

Layout of DIR::

    cells/<key>/cell.json           the cell's settings and the prefex version (key: spec.cell_key)
    cells/<key>/p000000-000010.parquet   participants [0, 10) of the cell, one row each
    results.parquet                 every cell's rows, in sweep order (rewritten at the end)
    sweep.json, summary.json, report.html, figures/

Every file is written to a temporary name, fsync'ed and renamed, so a chunk file is either
whole or absent: a sweep killed at any moment (even kill -9) loses at most the chunks in
flight. A cell is found by its key, so another sweep file sharing a cell's settings, or the
same sweep with more participants, reuses the rows already computed. One sweep at a time
writes a folder (a lock file).
"""

from __future__ import annotations

import fcntl
import os
import re
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import orjson
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import PrefexError
from .rows import TRACE_COLUMNS, ChunkRows
from .sweep_file import Cell, SweepSpec, describe_value

_CHUNK_NAME = re.compile(r"^p(\d{6,})-(\d{6,})\.parquet$")
RESULTS = "results.parquet"


class SweepFolderError(PrefexError):
    """The sweep's folder cannot be used: another sweep writes it, or it cannot be written."""


class SweepStore:
    """The folder of one running sweep (use :func:`open_store`)."""

    def __init__(self, directory: Path) -> None:
        self.directory = directory
        self.notices: list[str] = []

    def cell_folder(self, cell: Cell) -> Path:
        return self.directory / "cells" / cell.key

    def prepare(self, cell: Cell) -> None:
        folder = self.cell_folder(cell)
        folder.mkdir(parents=True, exist_ok=True)
        settings = cell.config.to_dict()
        del settings["participants"], settings["jobs"]  # not what the rows depend on
        document = {"key": cell.key, "settings": settings, "values": dict(cell.values)}
        write_atomic(folder / "cell.json", _json(document))

    def done(self, cell: Cell) -> list[tuple[int, int]]:
        """The ranges of the cell's participants already on disk (whole files only; a file that
        does not read back is removed, with a notice, and its participants run again)."""
        folder = self.cell_folder(cell)
        if not folder.is_dir():
            return []
        ranges = []
        for path in sorted(folder.iterdir()):
            if path.name.startswith(".") and path.name.endswith(".tmp"):
                path.unlink(missing_ok=True)  # a write cut short
                continue
            match = _CHUNK_NAME.match(path.name)
            if match is None:
                continue
            start, stop = int(match[1]), int(match[2])
            try:
                rows = pq.read_metadata(path).num_rows
            except (OSError, pa.ArrowException):
                rows = -1
            if rows != stop - start:
                self.notices.append(f"{path}: unreadable, its participants run again")
                path.unlink(missing_ok=True)
                continue
            ranges.append((start, stop))
        return ranges

    def write_chunk(self, cell: Cell, rows: ChunkRows) -> Path:
        path = self.cell_folder(cell) / f"p{rows.start:06d}-{rows.stop:06d}.parquet"
        sink = pa.BufferOutputStream()
        pq.write_table(_chunk_table(rows), sink)
        write_atomic(path, sink.getvalue().to_pybytes())
        return path

    def read_cell(self, cell: Cell) -> ChunkRows:
        """The cell's participants 0..N-1, from whichever chunk files hold them."""
        wanted = cell.participants
        pieces: dict[int, ChunkRows] = {}
        for start, stop in self.done(cell):
            if start >= wanted or start in pieces:
                continue
            path = self.cell_folder(cell) / f"p{start:06d}-{stop:06d}.parquet"
            pieces[start] = _chunk_rows(pq.read_table(path), start, stop)
        return assemble(sorted(pieces.values(), key=lambda rows: rows.start), wanted)

    def write_results(self, spec: SweepSpec, cells: Sequence[ChunkRows]) -> Path:
        """results.parquet: one row per participant per cell, the cells in sweep order, each
        axis a column (numbers as numbers, other values as the sweep file writes them)."""
        tables = [
            _cell_table(spec, cell, rows) for cell, rows in zip(spec.cells, cells, strict=True)
        ]
        table = pa.concat_tables(tables) if tables else pa.table({})
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink)
        path = self.directory / RESULTS
        write_atomic(path, sink.getvalue().to_pybytes())
        return path

    def write_json(self, name: str, document: Any) -> Path:
        path = self.directory / name
        write_atomic(path, _json(document))
        return path


@contextmanager
def open_store(directory: Path) -> Iterator[SweepStore]:
    """The folder, created if needed and locked for this process until the block ends."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        lock: BinaryIO = (directory / ".lock").open("ab")
    except OSError as exc:
        raise SweepFolderError(f"{directory}: cannot write here ({exc.strerror})") from None
    with lock:
        try:
            fcntl.flock(lock.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise SweepFolderError(
                f"{directory}: another prefex sweep is writing this folder; wait for it or "
                "choose another --out"
            ) from None
        yield SweepStore(directory)


def assemble(pieces: Sequence[ChunkRows], wanted: int) -> ChunkRows:
    """Participants 0..wanted-1 from chunks sorted by start (overlaps allowed: a chunk size
    changed between runs; the rows of one participant are the same in every chunk)."""
    picks: list[tuple[ChunkRows, int]] = []  # (chunk, row) of each participant in order
    for rows in pieces:
        for offset, index in enumerate(range(rows.start, rows.stop)):
            if index == len(picks) and index < wanted:
                picks.append((rows, offset))
    if len(picks) < wanted:
        raise PrefexError(f"participant {len(picks)} of a cell is missing (internal error)")
    names = [name for name, _ in TRACE_COLUMNS]
    return ChunkRows(
        start=0,
        stop=wanted,
        preference=tuple(rows.preference[i] for rows, i in picks),
        stopped_at=np.array([rows.stopped_at[i] for rows, i in picks], dtype=np.int64),
        linear_fit=np.array([rows.linear_fit[i] for rows, i in picks], dtype=np.float64),
        traces={name: np.stack([rows.traces[name][i] for rows, i in picks]) for name in names},
    )


def write_atomic(path: Path, data: bytes) -> None:
    """``data`` at ``path``, whole or not at all: a temporary file, fsync, rename, fsync of
    the folder."""
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with temporary.open("wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
        folder = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(folder)
        finally:
            os.close(folder)
    except OSError as exc:
        temporary.unlink(missing_ok=True)
        raise SweepFolderError(f"{path}: cannot write ({exc.strerror})") from None


def _json(document: Any) -> bytes:
    return orjson.dumps(document, option=orjson.OPT_INDENT_2 | orjson.OPT_SERIALIZE_NUMPY) + b"\n"


def _chunk_table(rows: ChunkRows) -> pa.Table:
    columns: dict[str, pa.Array] = {
        "participant": pa.array(rows.participant, pa.int64()),
        "preference": pa.array(rows.preference, pa.string()),
        "stopped_at": pa.array(rows.stopped_at, pa.int64()),
        "linear_fit": pa.array(rows.linear_fit, pa.float64()),
    }
    for name, _ in TRACE_COLUMNS:
        columns[name] = _lists(rows.traces[name])
    return pa.table(columns)


def _lists(matrix: np.ndarray) -> pa.Array:
    count, width = matrix.shape
    offsets = pa.array(np.arange(0, count * width + 1, width, dtype=np.int32))
    return pa.ListArray.from_arrays(offsets, pa.array(matrix.ravel()))


def _chunk_rows(table: pa.Table, start: int, stop: int) -> ChunkRows:
    traces = {}
    for name, dtype in TRACE_COLUMNS:
        column = table.column(name).combine_chunks()
        values = column.flatten().to_numpy(zero_copy_only=False).astype(dtype)
        traces[name] = values.reshape(stop - start, -1)
    return ChunkRows(
        start=start,
        stop=stop,
        preference=tuple(table.column("preference").to_pylist()),
        stopped_at=table.column("stopped_at").to_numpy().astype(np.int64),
        linear_fit=table.column("linear_fit").to_numpy().astype(np.float64),
        traces=traces,
    )


def _cell_table(spec: SweepSpec, cell: Cell, rows: ChunkRows) -> pa.Table:
    count = len(rows)
    columns: dict[str, pa.Array] = {
        "cell": pa.array(np.full(count, cell.index, dtype=np.int64)),
        "cell_key": pa.array([cell.key] * count, pa.string()),
    }
    for name, values in spec.axes:
        value = dict(cell.values)[name]
        columns[name] = pa.array([_axis_value(values, value)] * count, _axis_type(values))
    chunk = _chunk_table(rows)
    for name in chunk.column_names:
        columns[name] = chunk.column(name).combine_chunks()
    return pa.table(columns)


def _axis_type(values: Sequence[Any]) -> pa.DataType:
    if all(isinstance(v, bool) for v in values):
        return pa.bool_()
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return pa.float64()
    return pa.string()


def _axis_value(values: Sequence[Any], value: Any) -> Any:
    kind = _axis_type(values)
    if kind == pa.string():
        return describe_value(value)
    return float(value) if kind == pa.float64() else value
