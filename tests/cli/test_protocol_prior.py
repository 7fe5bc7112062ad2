"""`prefex protocol prior`: the beta prior earlier sessions call for, from real session files,
with the exact lines the experimenter reads."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.learning.learner_settings import LearnerSettings
from prefex_cli.protocol import load_protocol

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()

#: long sessions of very consistent people: their answers call for a high beta
CONSISTENT = """
name: consistent
batch: {size: 10}
comparisons: 24
timing: {trial_s: 2.0, gap_s: 0.5, answer_s: 0.5}
learning: {prior_samples: 2000}
"""


@pytest.fixture(scope="module")
def consistent(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    folder = tmp_path_factory.mktemp("consistent")
    protocol = folder / "consistent.yaml"
    protocol.write_text(CONSISTENT)
    paths = []
    for number in (2, 3, 4):
        out = folder / f"T{number}.mcap"
        args = ["session", "-p", str(protocol), "--subject", f"T{number}", "--fast", "-o"]
        args += [str(out), "--participant", "sim:linear", "--sim-beta", "40"]
        args += ["--sim-seed", str(number), "--seed", str(number)]
        result = runner.invoke(app, args)
        assert result.exit_code == 0, result.output
        paths.append(out)
    return paths


def _prior(*paths: str | Path) -> tuple[int, list[str], str]:
    result = runner.invoke(app, ["protocol", "prior", *map(str, paths)])
    return result.exit_code, result.stdout.splitlines(), result.stderr


def test_consistent_people_call_for_a_high_beta_and_each_session_counts_once(
    consistent: list[Path],
) -> None:
    # the folder and its files: each session once
    code, lines, errors = _prior(*consistent, consistent[0].parent)
    assert code == 0 and errors == ""
    assert lines[0].startswith(
        "Beta across 3 session(s) (3 subject(s), 72 answers; 3 answered by a simulated participant)"
    )
    box = re.search(r"log beta is \[([\d.]+), ([\d.]+)\]\.$", lines[0])
    assert box, lines[0]
    low, high = float(box.group(1)), float(box.group(2))
    assert 2.0 < low < 20.0 < high <= 100.0
    assert lines[1:] == [
        "To use it, set in the protocol's learning section:",
        f"  beta_prior: [{low:g}, {high:g}]",
        "Note: sessions answered by a simulated participant are included; their beta is the "
        "simulator's, not a person's.",
    ]
    # the line it prints is a setting the protocol accepts
    protocol = consistent[0].parent / "with-prior.yaml"
    protocol.write_text(CONSISTENT.replace("prior_samples: 2000", lines[2].strip()))
    assert load_protocol(protocol).learning.beta_prior == (low, high)
    assert LearnerSettings().beta_prior == (0.5, 20.0)


def test_a_few_short_sessions_say_keep_the_default() -> None:
    code, lines, errors = _prior(ROOT / "sample_sessions")
    assert code == 0 and errors == ""
    assert re.fullmatch(
        r"Beta across 6 session\(s\) \(6 subject\(s\), 24 answers; 6 answered by a "
        r"simulated participant\): the next "
        r"participant's beta is about [\d.]+, and the log-uniform prior of the same mean and "
        r"spread of log beta is \[[\d.]+, [\d.]+\]\.",
        lines[0],
    ), lines[0]
    assert re.fullmatch(
        r"That is about as wide as the default \[0\.5, 20\] \(\d+% of its width in log beta\): "
        r"these answers say little yet; keep the default\.",
        lines[1],
    ), lines[1]
    assert lines[3] == "Passed over 6 validation file(s)."


def test_files_that_are_no_session_are_one_line_each(tmp_path: Path) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("not a recording")
    session = ROOT / "sample_sessions" / "S1-session.mcap"
    code, lines, errors = _prior(session, text, tmp_path / "missing")
    assert code == 0 and lines[0].startswith("Beta across 1 session(s)")
    assert errors.splitlines() == [
        f"Skipped {tmp_path / 'missing'}: no such file or folder",
        f"Skipped {text}: not an MCAP file (it does not start with the MCAP magic bytes)",
    ]
    code, _, errors = _prior(ROOT / "sample_sessions" / "S1-validation.mcap")
    assert code == 1
    assert errors == (
        "Error: no learning session with answers among the files given (only 1 validation "
        "file(s))\n"
    )
    code, _, errors = _prior(tmp_path)
    assert code == 1
    assert errors == (
        f"Error: no learning session with answers among the files given ({text}: not an MCAP "
        "file (it does not start with the MCAP magic bytes))\n"
    )
