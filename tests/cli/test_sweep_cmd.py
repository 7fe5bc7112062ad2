"""``prefex sweep`` as a lab runs it: real processes, a real local cluster, a real scheduler,
a kill -9 in the middle, a signal, bad files."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.support.study_day import REPO, prefex
from tests.support.sweeps import write_sweep

pytestmark = pytest.mark.timeout(600)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny sweep run serially, to the end: the table every other run must equal."""
    folder = tmp_path_factory.mktemp("reference")
    sweep = write_sweep(folder)
    run = prefex("sweep", sweep, "--out", folder / "out", "--serial")
    assert run.returncode == 0, run.stderr
    return folder / "out"


def test_a_serial_sweep_says_what_it_did_and_writes_the_report(reference: Path) -> None:
    summary = json.loads((reference / "summary.json").read_text())
    assert summary["participants_per_cell"] == 6 and len(summary["cells"]) == 4
    assert summary["target"] == {"metric": "top1", "value": 0.5, "text": "top1 >= 0.5"}
    first = summary["cells"][0]
    assert first["label"] == "participant.model=linear, learning.stop=none"
    assert len(first["per_comparison"]) == 4
    assert first["final"] == first["per_comparison"][-1]
    assert set(first["final"]["top1"]) == {"value", "se"}
    report = (reference / "report.html").read_text()
    assert "Every figure here comes from simulated participants" in report
    assert "Comparisons needed for top1 &gt;= 0.5" in report
    assert report.count("<figure>") == 3
    for name in ("sweep_accuracy", "sweep_calibration", "sweep_alignment"):
        assert (reference / "figures" / f"{name}.png").stat().st_size > 1000
        assert (reference / "figures" / f"{name}.svg").stat().st_size > 1000


def test_the_screen_names_the_sweep_the_cells_and_the_files(tmp_path: Path) -> None:
    sweep = write_sweep(tmp_path)
    out = tmp_path / "out"
    run = prefex("sweep", sweep, "-o", out, "--serial")
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[0] == (
        f"Sweep tiny: 4 cell(s) x 6 simulated participants (24 runs), results in {out}"
    )
    assert lines[-1] == (
        f"Wrote {out / 'report.html'}, {out / 'summary.json'} and {out / 'results.parquet'}"
    )
    assert lines[-2].startswith("24 participant runs computed in this process in ")
    assert lines[-2].endswith(f" s, 0 found in {out}.")
    assert "Comparisons needed for top1 >= 0.5" in run.stdout
    assert run.stderr.splitlines() == [
        "cell 1 done, cells 1/4: participant.model=linear, learning.stop=none",
        "cell 2 done, cells 2/4: participant.model=linear, learning.stop={p_best: 0.3, "
        "min_comparisons: 2}",
        "cell 3 done, cells 3/4: participant.model=ideal, learning.stop=none",
        "cell 4 done, cells 4/4: participant.model=ideal, learning.stop={p_best: 0.3, "
        "min_comparisons: 2}",
    ]
    again = prefex("sweep", sweep, "-o", out, "--serial")
    assert again.returncode == 0 and again.stderr == ""
    assert "0 participant runs computed in this process in " in again.stdout
    assert f" s, 24 found in {out}." in again.stdout


def test_kill_9_mid_sweep_on_a_local_cluster_then_the_same_command_gives_the_same_table(
    tmp_path: Path, reference: Path
) -> None:
    sweep = write_sweep(tmp_path)
    out = tmp_path / "out"
    killed = prefex("sweep", sweep, "--out", out, "-j", "2", failpoint="sweep:chunk@3")
    assert killed.killed
    kept = sorted(out.glob("cells/*/p*.parquet"))
    assert len(kept) == 3 and not (out / "results.parquet").exists()
    resumed = prefex("sweep", sweep, "--out", out, "-j", "2")
    assert resumed.returncode == 0, resumed.stderr
    assert "on a local Dask cluster (2 processes)" in resumed.stdout
    assert (out / "results.parquet").read_bytes() == (reference / "results.parquet").read_bytes()
    assert _figures(out) == _figures(reference)


def _figures(out: Path) -> dict[str, object]:
    """summary.json without the sweep file's path (each test has its own folder)."""
    summary = json.loads((out / "summary.json").read_text())
    del summary["source"]
    return summary


def test_a_signal_stops_the_sweep_with_one_line_and_it_continues(
    tmp_path: Path, reference: Path
) -> None:
    sweep = write_sweep(tmp_path)
    out = tmp_path / "out"
    stopped = prefex("sweep", sweep, "--out", out, "--serial", failpoint="sweep:chunk@2=term")
    assert stopped.returncode == 130
    assert stopped.stderr.splitlines()[-1] == (
        f"Stopped: interrupted (SIGTERM). 6 of 24 participant runs are kept in {out}; run the "
        "same command to continue."
    )
    resumed = prefex("sweep", sweep, "--out", out, "--serial")
    assert resumed.returncode == 0, resumed.stderr
    assert " s, 6 found in " in resumed.stdout
    assert (out / "results.parquet").read_bytes() == (reference / "results.parquet").read_bytes()


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.fixture
def dask_cluster(tmp_path: Path) -> Iterator[str]:
    """A real Dask scheduler and one worker on loopback, as a lab would run them."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    scheduler = subprocess.Popen(
        [*dask, "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    worker = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "distributed.cli.dask_worker",
            address,
            "--nthreads",
            "1",
            "--no-dashboard",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=REPO,
    )
    try:
        yield address
    finally:
        for process in (worker, scheduler):
            process.terminate()
        for process in (worker, scheduler):
            process.wait(timeout=60)


def test_the_same_command_runs_on_a_dask_scheduler_the_lab_runs(
    tmp_path: Path, reference: Path, dask_cluster: str
) -> None:
    sweep = write_sweep(tmp_path)
    out = tmp_path / "out"
    run = prefex(
        "sweep", sweep, "--out", out, "--scheduler", dask_cluster, "--connect-timeout", "60"
    )
    assert run.returncode == 0, run.stderr
    assert f"on the Dask cluster at {dask_cluster} (1 workers)" in run.stdout
    assert (out / "results.parquet").read_bytes() == (reference / "results.parquet").read_bytes()


def test_an_unreachable_scheduler_is_one_line(tmp_path: Path) -> None:
    address = f"tcp://127.0.0.1:{_free_port()}"
    started = time.monotonic()
    run = prefex(
        "sweep",
        write_sweep(tmp_path),
        "--out",
        tmp_path / "out",
        "--scheduler",
        address,
        "--connect-timeout",
        "1",
    )
    assert run.returncode == 1
    assert run.stderr.startswith(f"Error: cannot reach the Dask scheduler at {address} within 1 s")
    assert len(run.stderr.splitlines()) == 1
    assert time.monotonic() - started < 60


def test_a_bad_sweep_file_and_bad_options_are_one_line(tmp_path: Path) -> None:
    bad = write_sweep(tmp_path, "protocol: x.yaml\nparticipants: -1\ntarget: {top1: 0.5}\n")
    run = prefex("sweep", bad, "--out", tmp_path / "out")
    assert (run.returncode, run.stderr) == (
        1,
        f"Error: {bad}: participants: expected a whole number >= 1, got -1\n",
    )
    both = prefex("sweep", bad, "--out", tmp_path / "out", "--serial", "--scheduler", "tcp://x:1")
    assert both.stderr == "Error: --serial and --scheduler exclude each other; give one\n"
    missing = prefex("sweep", tmp_path / "none.yaml", "--out", tmp_path / "out")
    assert missing.stderr == f"Error: {tmp_path / 'none.yaml'}: no such file\n"
    assert not (tmp_path / "out").exists()


def test_the_shipped_example_runs_with_one_participant_per_cell(tmp_path: Path) -> None:
    out = tmp_path / "design"
    example = REPO / "protocols" / "ramella2024-sweep.yaml"
    run = prefex("sweep", example, "--out", out, "--participants", "1", "--serial")
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith(
        f"Sweep ramella2024-comparisons: 6 cell(s) x 1 simulated participants (6 runs), "
        f"results in {out}"
    )
    cells = json.loads((out / "summary.json").read_text())["cells"]
    assert [len(c["per_comparison"]) for c in cells] == [30, 16, 30, 16, 30, 16]  # stop: auto


def test_a_cell_finished_out_of_order_says_the_bars_count(tmp_path: Path) -> None:
    """On a cluster cell 2 can finish first: its line says cells 1/4, as the bar does."""
    from prefex_cli.cli.sweep_cmd import cell_done_line, cells_text
    from prefex_cli.sweep.runners import SweepProgress
    from prefex_cli.sweep.sweep_file import load_sweep

    spec = load_sweep(write_sweep(tmp_path))
    state = SweepProgress(1, 4, 6, 24, 6, 1.0, finished_cell=1)
    assert cells_text(state) == "cells 1/4"
    assert cell_done_line(spec, state) == (
        "cell 2 done, cells 1/4: participant.model=linear, learning.stop={p_best: 0.3, "
        "min_comparisons: 2}"
    )
