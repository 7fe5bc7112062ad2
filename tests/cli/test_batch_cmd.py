"""`prefex batch`: distinct in-range grid profiles, byte-identical per seed, CSV and plot."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.protocol import ProtocolSpec

runner = CliRunner()


def test_batch_file_is_distinct_in_range_on_grid_and_reproducible(
    tmp_path: Path, paper_protocol_path: Path
) -> None:
    out1, out2, out3 = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "c.json"
    for out, seed in ((out1, "7"), (out2, "7"), (out3, "8")):
        result = runner.invoke(
            app,
            ["batch", "--protocol", str(paper_protocol_path), "--seed", seed, "--out", str(out)],
        )
        assert result.exit_code == 0, result.output
    assert out1.read_bytes() == out2.read_bytes()
    assert out1.read_bytes() != out3.read_bytes()
    document = json.loads(out1.read_text())
    assert set(document) == {"protocol", "seed", "profiles"}
    assert document["protocol"] == "ramella2024" and document["seed"] == 7
    profiles = document["profiles"]
    assert [p["id"] for p in profiles] == list(range(40))
    space = ProtocolSpec().features
    features = np.array([[p[k] for k in p if k != "id"] for p in profiles])
    assert len({tuple(row) for row in features}) == 40
    assert np.all(features >= space.low) and np.all(features <= space.high)
    assert all(space.on_grid(row) for row in features)
    assert all(round(v, 1) == v for v in features.ravel())


def test_batch_csv_and_plot(tmp_path: Path, demo_protocol_path: Path) -> None:
    plot = tmp_path / "batch.png"
    result = runner.invoke(
        app, ["batch", "-p", str(demo_protocol_path), "--format", "csv", "--plot", str(plot)]
    )
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0] == (
        "id,extension_peak_torque,extension_peak_time,extension_rise_time,"
        "flexion_peak_torque,flexion_peak_time,flexion_rise_time"
    )
    assert len([line for line in lines[1:] if line[0].isdigit()]) == 12
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and plot.stat().st_size > 10_000


def test_bad_protocol_is_one_line_error(tmp_path: Path) -> None:
    result = runner.invoke(app, ["batch", "-p", str(tmp_path / "missing.yaml")])
    assert result.exit_code == 1
    assert result.stderr == f"Error: {tmp_path / 'missing.yaml'}: no such file\n"


def test_help_lists_commands_with_help_text() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "prefex_cli", "--help"], capture_output=True, text=True, check=True
    )
    for command in ("batch", "protocol"):
        assert command in result.stdout
    listing = result.stdout.split("Commands")[1]
    for line in listing.splitlines():
        parts = line.strip("│ ").split(maxsplit=1)
        if parts and parts[0].isalpha() and parts[0].islower() and len(parts) == 1:
            # a command name must be followed by its help text on the same line
            raise AssertionError(f"command without help text: {line}")
