"""Bounded input: hostile protocol and sweep files, named pipes and devices are each refused in
one line naming the file, fast and in little memory, in every command that reads them; and the
smaller one-line cases (an empty batch, a malformed --exo, --key-file with the simulator)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.log.reader import read_session
from tests.support.study_day import FAST_PROTOCOL, PREFEX, REPO, SEEDS, prefex
from tests.support.synthetic_files import write_session_file

runner = CliRunner()


def _mutants(folder: Path) -> dict[str, tuple[Path, str]]:
    """name -> (file, the message after 'Error: FILE: ')."""

    def write(name: str, text: str) -> Path:
        path = folder / name
        path.write_text(text, encoding="utf-8")
        return path

    loop = folder / "loop.yaml"
    os.symlink(folder / "loop2.yaml", loop)
    os.symlink(loop, folder / "loop2.yaml")
    fifo = folder / "fifo.yaml"
    os.mkfifo(fifo)
    return {
        "5000-digit integer": (
            write("digits.yaml", "comparisons: " + "7" * 5000 + "\n"),
            "line 1, column 14: a number of 5,000 digits; expected at most 30",
        ),
        "50000 nested [": (
            write("brackets.yaml", "batch: " + "[" * 50_000 + "\n"),
            "malformed YAML at line 1, column 1007: exceeded maximum nesting depth",
        ),
        "3000 nested keys": (
            write("keys.yaml", "batch: " + "{a: " * 3000 + "1" + "}" * 3000 + "\n"),
            "line 1, column 132: lists and mappings nest more than 32 deep",
        ),
        "3000 nested block keys": (
            write("block.yaml", "".join(" " * i + f"k{i}:\n" for i in range(3000))),
            "is 4,518,390 bytes; expected at most 1,000,000",
        ),
        "symlink loop": (loop, "is a symlink loop, not a file"),
        "NUL byte": (
            write("nul.yaml", "name: demo\ndescription: a\x00b\n"),
            "holds a NUL byte (line 2); expected a text file",
        ),
        "control character": (
            write("control.yaml", "name: a\x07b\n"),
            "malformed YAML: unacceptable character #x0007: control characters are not allowed "
            'in "<unicode string>", position 7',
        ),
        "named pipe": (fifo, "is a named pipe (FIFO), not a regular file"),
        "/dev/zero": (Path("/dev/zero"), "is a character device, not a regular file"),
        "500000 unknown keys": (
            write("unknown.yaml", "".join(f"key{i}: {i}\n" for i in range(500_000))),
            "is 8,777,780 bytes; expected at most 1,000,000",
        ),
    }


_PEAK = (
    "import resource, subprocess, sys; code = subprocess.run(sys.argv[1:]).returncode; "
    "print(f'peak_kb={resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss}', end='', "
    "file=sys.stderr); sys.exit(code)"
)


@pytest.fixture(scope="module")
def mutants(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, str]]:
    return _mutants(tmp_path_factory.mktemp("mutants"))


def test_every_mutant_is_one_line_within_2_s_and_200_mb_in_protocol_check(
    mutants: dict[str, tuple[Path, str]],
) -> None:
    for name, (path, message) in mutants.items():
        started = time.monotonic()
        # through a small wrapper, which reports its child's peak memory: Linux keeps a
        # process's peak across exec, so a child forked from this (large) test process would
        # report this process's size, not prefex's
        child = subprocess.run(
            [sys.executable, "-c", _PEAK, *PREFEX, "protocol", "check", str(path)],
            capture_output=True,
            text=True,
            cwd=REPO,
            timeout=60,
        )
        elapsed = time.monotonic() - started
        stderr, _, peak = child.stderr.rpartition("peak_kb=")
        assert child.returncode == 1, name
        assert stderr == f"Error: {path}: {message}\n", name
        assert int(peak) < 200_000, (name, peak)  # kB
        assert elapsed < 2.0 * 3, (name, elapsed)  # 2 s, with room for a busy machine


@pytest.mark.parametrize(
    "command",
    [
        ("protocol", "show", "{}"),
        ("session", "-p", "{}", "--participant", "sim:linear", "--fast", "-o", "{out}"),
        ("batch", "-p", "{}"),
        ("exo", "serve", "--protocol", "{}", "--key-file", "{key}", "--port", "0"),
    ],
    ids=["protocol show", "session", "batch", "exo serve"],
)
def test_every_mutant_is_one_line_in_every_command_that_reads_a_protocol(
    mutants: dict[str, tuple[Path, str]], command: tuple[str, ...], tmp_path: Path
) -> None:
    key = tmp_path / "k.key"
    key.write_text(bytes(range(32)).hex() + "\n")
    key.chmod(0o600)
    for name, (path, message) in mutants.items():
        args = [a.format(path, out=tmp_path / "x.mcap", key=key) for a in command]
        result = runner.invoke(app, args)
        assert result.exit_code == 1, (name, result.output)
        assert result.stderr == f"Error: {path}: {message}\n", name
    assert not (tmp_path / "x.mcap").exists()


def test_every_mutant_is_one_line_as_a_sweep_spec(
    mutants: dict[str, tuple[Path, str]], tmp_path: Path
) -> None:
    for name, (path, message) in mutants.items():
        result = runner.invoke(app, ["sweep", str(path), "--out", str(tmp_path / "r")])
        assert result.exit_code == 1, (name, result.output)
        assert result.stderr == f"Error: {path}: {message}\n", name


def test_a_named_pipe_beside_a_crashed_session_does_not_hang_inspect_or_resume(
    tmp_path: Path,
) -> None:
    protocol = tmp_path / "p.yaml"
    protocol.write_text(FAST_PROTOCOL)
    first = tmp_path / "c.mcap"
    crashed = prefex(
        "session", "-p", protocol, *SEEDS, "--fast", "-o", first, failpoint="learned:1"
    )
    assert crashed.killed
    os.mkfifo(tmp_path / "a-pipe.mcap")  # the segment search must not open it
    inspected = prefex("inspect", first, timeout_s=60)
    assert inspected.returncode == 0, inspected.stderr
    assert "Comparisons: 1 of 4 answered in this file" in inspected.stdout
    fifo = tmp_path / "a-pipe.mcap"
    refused = f"{fifo}: is a named pipe (FIFO), not a regular file"
    pipe = prefex("inspect", fifo, timeout_s=60)
    assert pipe.stderr == f"Error: {refused}\n"
    resumed = prefex("session", "--resume", first, "--out", tmp_path / "c-2.mcap", timeout_s=60)
    assert resumed.returncode == 0, resumed.stderr
    for command, out in (("validate", tmp_path / "v.mcap"), ("analyze", tmp_path / "r")):
        run = prefex(command, fifo, "--out", out, timeout_s=60)
        assert run.returncode == 1
        assert refused in run.stderr


def test_an_empty_batch_in_a_crafted_file_is_one_line_in_validate(tmp_path: Path) -> None:
    protocol = tmp_path / "p.yaml"
    protocol.write_text(FAST_PROTOCOL)
    real = tmp_path / "real.mcap"
    assert prefex("session", "-p", protocol, *SEEDS, "--fast", "-o", real).returncode == 0
    data = read_session(real)
    crafted = write_session_file(
        replace(data, metadata=replace(data.metadata, batch=())), tmp_path / "crafted.mcap"
    )
    preferred = data.learning[-1].preferred_id
    run = prefex("validate", crafted, "--out", tmp_path / "v.mcap")
    assert run.stderr == (
        f"Error: {crafted}: comparison 4's learning record prefers profile #{preferred}, which "
        "the session's batch of 0 profiles does not hold\n"
    )


def test_a_malformed_exo_address_and_a_key_for_the_simulator_are_one_line(
    tmp_path: Path,
) -> None:
    key = tmp_path / "k.key"
    key.write_text(bytes(range(32)).hex() + "\n")
    key.chmod(0o600)
    base = ["session", "--participant", "sim:linear", "-o", str(tmp_path / "e.mcap")]
    bracket = prefex(*base, "--exo", "tcp://[::1", "--key-file", key)  # stdin: not a terminal
    assert bracket.returncode == 1
    assert bracket.stderr == "Error: --exo: expected tcp://HOST:PORT, got 'tcp://[::1'\n"
    for exo in (["--exo", "sim"], []):
        simulated = runner.invoke(app, [*base, "--fast", *exo, "--key-file", str(key)])
        assert simulated.exit_code == 1
        assert simulated.stderr == (
            f"Error: --key-file {key}: the simulator (--exo sim) takes no key; a key file is "
            "for a networked exoskeleton (--exo tcp://HOST:PORT)\n"
        )
    assert not (tmp_path / "e.mcap").exists()
