"""The README tells the truth: its commands run as written (the fast ones here; `prefex demo`
and the test command in .ci/run)."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text(encoding="utf-8")


def shell_lines() -> list[str]:
    lines = []
    for block in re.findall(r"```sh\n(.*?)```", README, flags=re.S):
        for line in block.splitlines():
            command = line.split("  #")[0].strip()
            if command:
                lines.append(command)
    return lines


def runnable(line: str) -> bool:
    """Commands that finish on their own in seconds: no real-time session, no server."""
    if not line.startswith("prefex "):
        return False
    words = shlex.split(line)
    if words[1] in ("session", "validate"):
        return "--fast" in words and "--resume" not in words
    return words[1] in ("protocol", "batch", "inspect", "analyze", "simulate") or words[1:3] == [
        "exo",
        "keygen",
    ]


def test_the_top_commands_are_the_install_and_test_commands() -> None:
    lines = shell_lines()
    assert lines[0].endswith("pip install . && prefex demo")
    assert lines[1].endswith("pip install '.[test]' && pytest")
    assert "pytest" in (REPO / ".ci" / "run").read_text()


@pytest.mark.slow
def test_readme_commands_run(tmp_path: Path) -> None:
    (tmp_path / "protocols").symlink_to(REPO / "protocols")
    (tmp_path / "sample_sessions").symlink_to(REPO / "sample_sessions")
    ran = []
    for line in shell_lines():
        if not runnable(line):
            continue
        words = shlex.split(line)
        inputs = [
            w
            for w in words[2:]
            if w.endswith(".mcap")
            and not w.startswith("-")
            and words[words.index(w) - 1] not in ("--out", "-o")
        ]
        if not all((tmp_path / w).exists() for w in inputs):
            continue  # made by a real-time command this test does not run
        result = subprocess.run(
            [sys.executable, "-m", "prefex_cli", *words[1:]],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert result.returncode == 0, f"{line}\n{result.stdout}\n{result.stderr}"
        ran.append(words[1])
    assert {"protocol", "session", "validate", "inspect", "analyze"} <= set(ran)
    assert (tmp_path / "report" / "report.html").exists()


def test_the_readme_is_short() -> None:
    assert len(README.splitlines()) <= 150
