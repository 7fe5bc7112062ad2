"""Sweeps run for real: serially and on a Dask LocalCluster, interrupted, grown, damaged."""

from __future__ import annotations

from pathlib import Path

import pyarrow.parquet as pq
import pytest

from prefex_cli.sweep.runners import DaskCluster, SerialRunner, SweepProgress, run_sweep
from prefex_cli.sweep.store import SweepFolderError, open_store
from prefex_cli.sweep.sweep_file import load_sweep
from tests.support.sweeps import TINY, write_sweep


def sweep(folder: Path, out: Path, text: str = TINY, dask: bool = False) -> list[SweepProgress]:
    spec = load_sweep(write_sweep(folder, text))
    seen: list[SweepProgress] = []
    with open_store(out) as store:
        if dask:
            with DaskCluster(workers=2) as runner:
                run_sweep(spec, store, runner, seen.append)
        else:
            run_sweep(spec, store, SerialRunner(), seen.append)
    return seen


def test_a_local_cluster_gives_the_serial_table_byte_for_byte(tmp_path: Path) -> None:
    sweep(tmp_path, tmp_path / "serial")
    progress = sweep(tmp_path, tmp_path / "dask", dask=True)
    serial = (tmp_path / "serial" / "results.parquet").read_bytes()
    assert (tmp_path / "dask" / "results.parquet").read_bytes() == serial
    last = progress[-1]
    assert (last.cells_done, last.cells, last.participants_done, last.participants) == (
        4,
        4,
        24,
        24,
    )
    finished = sorted(p.finished_cell for p in progress if p.finished_cell is not None)
    assert finished == [0, 1, 2, 3]


def test_the_table_has_one_row_per_participant_per_cell(tmp_path: Path) -> None:
    sweep(tmp_path, tmp_path / "out")
    table = pq.read_table(tmp_path / "out" / "results.parquet")
    assert table.num_rows == 24
    assert table.column_names == [
        "cell",
        "cell_key",
        "participant.model",
        "learning.stop",
        "participant",
        "preference",
        "stopped_at",
        "linear_fit",
        "top1",
        "regret",
        "alignment",
        "p_best_preferred",
        "misfit",
    ]
    data = table.to_pydict()
    assert data["cell"] == [c for c in range(4) for _ in range(6)]
    assert data["participant"] == list(range(6)) * 4
    assert set(data["participant.model"]) == {"linear", "ideal"}
    assert all(len(trace) == 4 for trace in data["top1"])
    assert all(1 <= walked <= 4 for walked in data["stopped_at"])


def test_a_second_run_computes_nothing_and_more_participants_only_the_new(tmp_path: Path) -> None:
    first = sweep(tmp_path, tmp_path / "out")
    assert first[-1].computed == 24
    again = sweep(tmp_path, tmp_path / "out")
    assert [p.computed for p in again] == [0] and again[0].cells_done == 4
    grown = TINY.replace("participants: 6", "participants: 9")
    more = sweep(tmp_path, tmp_path / "out", grown)
    assert more[-1].computed == 12  # 3 new participants in each of the 4 cells
    sweep(tmp_path, tmp_path / "fresh", grown)
    assert (tmp_path / "out" / "results.parquet").read_bytes() == (
        tmp_path / "fresh" / "results.parquet"
    ).read_bytes()


def test_a_damaged_chunk_is_computed_again(tmp_path: Path) -> None:
    sweep(tmp_path, tmp_path / "out")
    reference = (tmp_path / "out" / "results.parquet").read_bytes()
    chunk = sorted((tmp_path / "out" / "cells").glob("*/p000000-000004.parquet"))[0]
    chunk.write_bytes(chunk.read_bytes()[:100])
    progress = sweep(tmp_path, tmp_path / "out")
    assert progress[-1].computed == 4
    assert (tmp_path / "out" / "results.parquet").read_bytes() == reference


def test_one_sweep_at_a_time_writes_a_folder(tmp_path: Path) -> None:
    with open_store(tmp_path / "out"), pytest.raises(SweepFolderError) as caught:
        sweep(tmp_path, tmp_path / "out")
    assert str(caught.value) == (
        f"{tmp_path / 'out'}: another prefex sweep is writing this folder; wait for it or "
        "choose another --out"
    )


def _environ(name: str) -> str | None:
    import os

    return os.environ.get(name)


def test_local_workers_run_without_dasks_malloc_trim_and_leave_this_environment_alone(
    monkeypatch,
) -> None:
    """Dask's default worker environment sets MALLOC_TRIM_THRESHOLD_=65536 (the learner then
    runs about 2.3x slower), and its nanny, which runs in this process, writes it into
    os.environ too. prefex's local cluster leaves it out and this process's environment as it
    was; a value the user set is passed on."""
    import os

    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    monkeypatch.setenv("PREFEX_TEST_MARK", "kept")
    before = dict(os.environ)
    with DaskCluster(workers=1) as runner:
        assert dict(os.environ) == before
        worker = runner.client.run(_environ, "MALLOC_TRIM_THRESHOLD_")
        assert list(worker.values()) == [None]
        assert list(runner.client.run(_environ, "PREFEX_TEST_MARK").values()) == ["kept"]
    assert dict(os.environ) == before
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "131072")
    with DaskCluster(workers=1) as runner:
        worker = runner.client.run(_environ, "MALLOC_TRIM_THRESHOLD_")
        assert list(worker.values()) == ["131072"]
