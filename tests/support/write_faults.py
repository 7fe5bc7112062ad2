"""Running real ``prefex`` commands where files cannot be written: under a file-size limit, on
a full file system, into a read-only folder.

- A file-size limit is ``RLIMIT_FSIZE`` set in the child (Python ignores SIGXFSZ, so a write
  past it fails with EFBIG as on a quota).
- A full file system is a small tmpfs mounted in a private mount namespace of the child
  (``unshare -m``: nothing outside sees it, and it is gone when the child ends), where the
  machine allows it (root, or unprivileged user namespaces); what the command wrote there is
  copied out before the namespace ends, as a lab would move the files to a disk with room.
  Elsewhere the writer's ``write`` failpoint raises the same ENOSPC (prefex_cli/failpoints.py).
- A read-only folder is a read-only bind mount of a folder, in such a namespace too (root
  ignores file permissions, a read-only mount it does not).
"""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import tempfile
from functools import cache
from pathlib import Path
from typing import Any

from tests.support.study_day import PREFEX, REPO, Run

_UNSHARE = ["unshare", "-m", "--propagation", "private"]


def _env(failpoint: str | None = None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PREFEX_FAILPOINT"}
    if failpoint is not None:
        env["PREFEX_FAILPOINT"] = failpoint
    return env


def _run(command: list[str], env: dict[str, str], timeout_s: float, **options: Any) -> Run:
    done = subprocess.run(
        command,
        capture_output=True,
        text=True,
        env=env,
        cwd=REPO,
        timeout=timeout_s,
        **options,
    )
    return Run(tuple(command), done.returncode, done.stdout, done.stderr)


def with_file_size_limit(limit_bytes: int, *args: str | Path, timeout_s: float = 180.0) -> Run:
    """``prefex ARGS`` whose files may not grow past ``limit_bytes``."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    words = [str(a) for a in args]
    return _run([*PREFEX, *words], _env(), timeout_s, preexec_fn=limit)


@cache
def can_mount() -> bool:
    """A private mount namespace with a tmpfs works on this machine."""
    if shutil.which("unshare") is None:
        return False
    with tempfile.TemporaryDirectory() as folder:
        script = 'mount -t tmpfs -o size=16k tmpfs "$0" && touch "$0/x"'
        try:
            done = subprocess.run(
                [*_UNSHARE, "sh", "-c", script, folder], capture_output=True, timeout=30
            )
        except (OSError, subprocess.TimeoutExpired):
            return False
        return done.returncode == 0 and not Path(folder, "x").exists()


def on_full_disk(
    size_bytes: int, mount: Path, export: Path, *args: str | Path, timeout_s: float = 180.0
) -> Run:
    """``prefex ARGS`` with an empty tmpfs of ``size_bytes`` at the (empty) folder ``mount``;
    what was written there is copied to ``export`` afterwards. Without mounts: the same
    command with ``mount`` an ordinary folder and the writer's first write failing ENOSPC
    once ``size_bytes`` worth of writes (counted in writes, about 4 kB each) have passed."""
    mount.mkdir(parents=True, exist_ok=True)
    export.mkdir(parents=True, exist_ok=True)
    words = [str(a) for a in args]
    if not can_mount():
        run = _run([*PREFEX, *words], _env(f"write@{max(1, size_bytes // 4096)}=enospc"), timeout_s)
        for path in mount.iterdir():
            shutil.move(str(path), export / path.name)
        return run
    script = (
        'mount -t tmpfs -o size="$1" tmpfs "$0" || exit 99; shift; "$@"; code=$?; '
        'cp -a "$0"/. "$EXPORT"/; exit $code'
    )
    env = {**_env(), "EXPORT": str(export)}
    command = [*_UNSHARE, "sh", "-c", script, str(mount), str(size_bytes), *PREFEX, *words]
    return _run(command, env, timeout_s)


def read_only(folder: Path, *args: str | Path, timeout_s: float = 180.0) -> Run:
    """``prefex ARGS`` with ``folder`` mounted read-only (needs :func:`can_mount`)."""
    script = 'mount --bind "$0" "$0" && mount -o remount,bind,ro "$0" || exit 99; "$@"'
    command = [*_UNSHARE, "sh", "-c", script, str(folder), *PREFEX, *(str(a) for a in args)]
    return _run(command, _env(), timeout_s)
