"""`prefex session` and `prefex validate` as a user runs them: real processes, real files."""

from __future__ import annotations

import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.errors import SessionFileError
from prefex_cli.log.reader import read_session
from prefex_cli.records.features import FEATURE_NAMES, feature_value
from prefex_cli.records.session import LearningRecord
from tests.support.link_harness import wait_for

runner = CliRunner()
PREFEX = [sys.executable, "-m", "prefex_cli"]


def test_a_feature_value_has_at_least_the_grid_s_decimal() -> None:
    assert [feature_value(v) for v in (5.0, 7.3, 17.25, 0.0)] == ["5.0", "7.3", "17.25", "0.0"]


def test_fast_session_and_validation(tmp_path: Path, demo_protocol_path: Path) -> None:
    out, val = tmp_path / "s1.mcap", tmp_path / "s1-val.mcap"
    result = runner.invoke(
        app,
        [
            "session",
            "--protocol",
            str(demo_protocol_path),
            "--subject",
            "S1",
            "--exo",
            "sim",
            "--participant",
            "sim:power",
            "--fast",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    assert result.stdout.splitlines()[-1] == f"Session written to {out}"
    assert "4 comparisons answered" in result.stdout
    rows = re.findall(r"^ (\w+)\s+(\S+) (?:Nm|%GC)\s+[+-]\d\.\d\d *$", result.stdout, re.M)
    assert [name for name, _ in rows] == list(FEATURE_NAMES)
    assert all(re.fullmatch(r"\d+\.\d", value) for _, value in rows), rows  # "5.0", not "5"
    result = runner.invoke(
        app,
        [
            "validate",
            str(out),
            "--exo",
            "sim",
            "--participant",
            "sim:power",
            "--fast",
            "--out",
            str(val),
        ],
    )
    assert result.exit_code == 0, result.output
    assert result.stdout.splitlines()[-1] == f"Validation written to {val}"
    assert read_session(val).kind == "validation"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--fast"],
            "--fast needs a simulated participant (--participant sim:...): a person "
            "cannot answer on the virtual clock",
        ),
        (
            ["--participant", "bob", "--fast"],
            "--participant: expected one of interactive, "
            "sim:linear, sim:power, sim:ideal, got 'bob'",
        ),
        (
            ["--participant", "sim:linear", "--sim-weights", "1,2", "--fast"],
            "--sim-weights: expected 6 comma-separated numbers, got 2",
        ),
        (
            ["--participant", "sim:linear", "--sim-weights", "1,2,x,4,5,6", "--fast"],
            "--sim-weights: expected 6 comma-separated numbers, got '1,2,x,4,5,6'",
        ),
        (
            ["--participant", "sim:linear", "--sim-beta", "0", "--fast"],
            "--sim-beta: expected a positive number, got 0",
        ),
        (
            ["--exo", "udp://x", "--participant", "sim:linear"],
            "--exo udp: no plug-in named 'udp' is installed in prefex.exoskeletons (installed: "
            "hardware, sim, tcp; `prefex exo list` shows them)",
        ),
        (
            ["--exo", "tcp://127.0.0.1:9", "--fast", "--participant", "sim:linear"],
            "--fast runs on the virtual clock, which a networked device does not have; drop "
            "--fast to drive a device in real time",
        ),
    ],
)
def test_bad_options_are_one_line_errors(
    tmp_path: Path, demo_protocol_path: Path, args: list[str], message: str
) -> None:
    out = tmp_path / "x.mcap"
    result = runner.invoke(
        app, ["session", "-p", str(demo_protocol_path), "--out", str(out), *args]
    )
    assert result.exit_code == 1
    assert result.stderr == f"Error: {message}\n"
    assert not out.exists()


def test_existing_output_is_never_overwritten(tmp_path: Path, demo_protocol_path: Path) -> None:
    out = tmp_path / "s.mcap"
    out.write_bytes(b"precious")
    result = runner.invoke(
        app,
        [
            "session",
            "-p",
            str(demo_protocol_path),
            "--participant",
            "sim:linear",
            "--fast",
            "--out",
            str(out),
        ],
    )
    assert (
        result.stderr == f"Error: {out}: already exists; choose another file or remove it first\n"
    )
    assert out.read_bytes() == b"precious"


def test_validate_needs_a_session_file(tmp_path: Path) -> None:
    bogus = tmp_path / "notes.mcap"
    bogus.write_text("not mcap")
    result = runner.invoke(
        app,
        [
            "validate",
            str(bogus),
            "--participant",
            "sim:linear",
            "--fast",
            "--out",
            str(tmp_path / "v.mcap"),
        ],
    )
    assert result.exit_code == 1
    assert result.stderr.startswith(f"Error: {bogus}: ")
    assert "Traceback" not in result.output


def _final(path: Path) -> LearningRecord:
    return read_session(path).learning[-1]


@pytest.mark.slow
def _started(path: Path) -> bool:
    """The session file is there with its metadata (a crash now leaves a file to resume)."""
    try:
        read_session(path)
    except SessionFileError:
        return False
    return True


def test_kill_9_then_resume_gives_the_uninterrupted_result(
    tmp_path: Path, paper_protocol_path: Path
) -> None:
    common = [
        "-p",
        str(paper_protocol_path),
        "--participant",
        "sim:linear",
        "--sim-seed",
        "4",
        "--seed",
        "9",
        "--fast",
    ]
    reference = tmp_path / "reference.mcap"
    subprocess.run(
        [*PREFEX, "session", *common, "--out", str(reference)], check=True, capture_output=True
    )
    expected = _final(reference)
    rng = random.Random(1)
    for attempt in range(2):
        crashed = tmp_path / f"crashed{attempt}.mcap"
        process = subprocess.Popen(
            [*PREFEX, "session", *common, "--out", str(crashed)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        # killed at a random moment of its comparisons (about 3 s of them), once it has
        # started writing (about 2 s to start on a quiet machine, much more on a busy one)
        wait_for(lambda: _started(crashed), timeout_s=120.0, step_s=0.05)  # noqa: B023
        time.sleep(rng.uniform(0.0, 2.0))
        process.send_signal(signal.SIGKILL)
        process.wait()
        answered = len(read_session(crashed).learning)
        resumed = tmp_path / f"resumed{attempt}.mcap"
        result = subprocess.run(
            [*PREFEX, "session", "--resume", str(crashed), "--out", str(resumed)],
            capture_output=True,
            text=True,
        )
        if answered == 12:
            assert "nothing to resume" in result.stderr
            final = _final(crashed)
        else:
            assert result.returncode == 0, result.stderr
            replayed = "1 answer replayed" if answered == 1 else f"{answered} answers replayed"
            assert replayed in result.stdout
            final = _final(resumed)
        for key in ("pair", "answer", "preferred_id", "weights_mean", "p_best"):
            assert getattr(final, key) == getattr(expected, key), (attempt, answered, key)


def test_demo_never_mixes_a_new_day_with_an_older_one(tmp_path: Path) -> None:
    out = tmp_path / "day"
    (out / "sessions").mkdir(parents=True)
    (out / "sessions" / "S1-session.mcap").write_bytes(b"an older day")
    result = runner.invoke(app, ["demo", "--out", str(out), "-n", "1"])
    assert result.exit_code == 1
    assert result.stderr == (
        f"Error: --out: {out / 'sessions' / 'S1-session.mcap'} is from an earlier run; choose "
        "another folder, or pass --overwrite to replace it\n"
    )
    assert (out / "sessions" / "S1-session.mcap").read_bytes() == b"an older day"


def test_a_missing_option_is_one_error_line() -> None:
    done = subprocess.run([*PREFEX, "session"], capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr == "Error: --out: expected a value (a required option)\n"


@pytest.mark.parametrize(
    "command",
    [
        [],
        ["session"],
        ["validate"],
        ["run"],
        ["demo"],
        ["analyze"],
        ["inspect"],
        ["batch"],
        ["simulate"],
        ["protocol", "check"],
        ["protocol", "show"],
        ["exo", "serve"],
        ["exo", "keygen"],
    ],
)
def test_help_shows_no_type_for_flags(command: list[str]) -> None:
    result = runner.invoke(app, [*command, "--help"])
    assert result.exit_code == 0, result.output
    assert "<bool>" not in result.output and "[required]" not in result.output.split("\n")[0]
