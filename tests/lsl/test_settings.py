"""Turning LSL on: the options of session and validate, the keys of a study script."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.errors import ProtocolError
from prefex_cli.session.script import load_script

runner = CliRunner()
REPO = Path(__file__).resolve().parents[2]


def day(tmp_path: Path, keys: str) -> Path:
    path = tmp_path / "day.yaml"
    path.write_text(
        f"protocol: {REPO / 'protocols' / 'demo.yaml'}\nsubject: D1\nout_dir: {tmp_path}\n"
        f"participant: sim:power\n{keys}steps:\n  - session\n"
    )
    return path


def test_a_script_turns_lsl_on_for_its_steps(tmp_path: Path) -> None:
    base = load_script(day(tmp_path, "lsl: true\nlsl_wait_s: 5\n")).base
    assert (base.lsl, base.lsl_wait_s, base.fast) == (True, 5.0, False)
    assert load_script(day(tmp_path, "")).base.lsl is False


@pytest.mark.parametrize(
    ("keys", "message"),
    [
        (
            "lsl: true\nfast: true\n",
            "lsl: expected false with fast: true (LSL publishes in real time), got true",
        ),
        ("lsl: yes please\n", "lsl: expected true or false, got 'yes please'"),
        ("lsl_wait_s: -2\n", "lsl_wait_s: expected a number >= 0, got -2"),
    ],
)
def test_bad_lsl_keys_name_the_file_and_key(tmp_path: Path, keys: str, message: str) -> None:
    path = day(tmp_path, keys)
    with pytest.raises(ProtocolError) as bad:
        load_script(path)
    assert str(bad.value) == f"{path}: {message}"


def test_validate_refuses_lsl_on_the_virtual_clock(tmp_path: Path) -> None:
    session = REPO / "sample_sessions" / "S1-session.mcap"
    out = tmp_path / "v.mcap"
    result = runner.invoke(
        app,
        [
            "validate",
            str(session),
            "--participant",
            "sim:power",
            "--fast",
            "--lsl",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 1
    assert result.stderr.strip() == "Error: --lsl publishes in real time: drop --fast to use it"
    assert not out.exists()
