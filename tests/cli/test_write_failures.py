"""A session file that cannot be written: one line, assistance off, what was flushed kept."""

from __future__ import annotations

import resource
import subprocess
from pathlib import Path

from prefex_cli.log.chain import read_chain
from prefex_cli.log.reader import read_session
from tests.support.study_day import FAST_PROTOCOL, PREFEX, REPO, SEEDS, prefex


def test_a_full_disk_is_one_line(tmp_path: Path) -> None:
    protocol = tmp_path / "p.yaml"
    protocol.write_text(FAST_PROTOCOL)
    run = prefex("session", "-p", protocol, *SEEDS, "--fast", "-o", "/dev/full", "--overwrite")
    assert run.returncode == 1
    assert run.stderr == (
        "Error: /dev/full: cannot be written (No space left on device); assistance is off and "
        "nothing was recorded: run the command again with --out on a disk with room\n"
    )


def test_a_file_size_limit_mid_session_is_one_line_and_the_session_resumes(tmp_path: Path) -> None:
    protocol = tmp_path / "p.yaml"
    protocol.write_text(FAST_PROTOCOL)
    out = tmp_path / "s.mcap"

    def limit() -> None:  # in the child: files may not grow past 1.5 MB
        resource.setrlimit(resource.RLIMIT_FSIZE, (1_500_000, 1_500_000))

    done = subprocess.run(
        [
            *PREFEX,
            "session",
            "-p",
            str(protocol),
            "--subject",
            "W1",
            *SEEDS,
            "--fast",
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
        preexec_fn=limit,
        cwd=REPO,
        timeout=120,
    )
    assert done.returncode == 1
    learned = len(read_session(out, telemetry=False).learning)
    assert done.stderr == (
        f"Error: {out}: cannot be written (File too large); assistance is off and what was "
        f"answered is kept ({learned} of 4 comparisons). Once there is room, continue: prefex "
        f"session --resume {out} --out {tmp_path / 's-2.mcap'} (or --out on a disk with room)\n"
    )
    assert 0 < learned < 4
    second = tmp_path / "s-2.mcap"
    resumed = prefex("session", "--resume", out, "--out", second)
    assert resumed.returncode == 0, resumed.stderr
    chain = read_chain(second)
    assert chain.complete and chain.subject == "W1"
    assert [r.comparison for r in chain.learning] == [1, 2, 3, 4]
