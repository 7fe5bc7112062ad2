"""Shell completion completes values, not only option names: --participant, --exo and the
protocol files (the real ``prefex`` process, asked as bash asks it: ``_PREFEX_COMPLETE``)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from tests.support.terminal import REPO

#: ``prefex`` as the installed console script runs it (the completion variable is named after
#: the program: ``_PREFEX_COMPLETE``)
PROGRAM = "import sys; sys.argv[0] = 'prefex'; from prefex_cli.cli.main import main; main()"


def _complete(line: str, cwd: Path = REPO) -> list[str]:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
        "_PREFEX_COMPLETE": "complete_bash",
        "COMP_WORDS": line,
        "COMP_CWORD": str(len(line.split(" ")) - 1),
    }
    done = subprocess.run(
        [sys.executable, "-c", PROGRAM], cwd=cwd, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.splitlines()


def test_participant_and_exo_values_complete() -> None:
    assert _complete("prefex session --participant sim") == [
        "sim:linear",
        "sim:power",
        "sim:ideal",
    ]
    assert _complete("prefex validate s.mcap --participant i") == ["interactive"]
    assert _complete("prefex session --exo ") == ["sim", "tcp://"]


def test_protocol_files_complete(tmp_path: Path) -> None:
    """Folders and YAML files of the folder typed (not other files), then the shipped ones."""
    (tmp_path / "lab").mkdir()
    (tmp_path / "lab" / "day.yaml").write_text("")
    (tmp_path / "lab" / "notes.txt").write_text("")
    (tmp_path / "lab" / "old").mkdir()
    assert _complete("prefex protocol check lab/", tmp_path) == [
        "lab/day.yaml",
        "lab/old/",
    ]
    shown = _complete("prefex session -p ", tmp_path)
    assert shown[0] == "lab/"
    assert any(line.endswith("prefex_cli/protocols/ramella2024.yaml") for line in shown)
