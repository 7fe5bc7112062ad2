"""`prefex protocol check`: the exact summary of the demo protocol (the feature table laid out
as rich lays out a table without a box)."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.cli.protocol_cmd import table_lines

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()


def test_check_prints_the_feature_table_and_the_summary() -> None:
    path = ROOT / "protocols" / "demo.yaml"
    result = runner.invoke(app, ["protocol", "check", str(path)])
    assert result.exit_code == 0, result.output
    assert result.stdout.splitlines()[:9] == [
        f"{path}: OK, protocol 'demo'",
        " feature                range     unit ",
        " extension_peak_torque  [5, 8]    Nm   ",
        " extension_peak_time    [10, 20]  %GC  ",
        " extension_rise_time    [10, 20]  %GC  ",
        " flexion_peak_torque    [5, 8]    Nm   ",
        " flexion_peak_time      [55, 65]  %GC  ",
        " flexion_rise_time      [10, 20]  %GC  ",
        "batch of 12 on a 0.1 grid (1e+11 distinct profiles); 4 comparisons of 5 s / 2 s / 5 s "
        "+ 2 s answer (about 0.9 min); familiarization 20 s; validation groups peak_torques, "
        "peak_times, rise_times; torque limit 12 Nm",
    ]


def test_a_column_is_as_wide_as_its_widest_cell() -> None:
    assert table_lines(("a", "bb"), [("ccc", "d"), ("", "")]) == [
        " a    bb ",
        " ccc  d  ",
        " " * 9,
    ]
