"""How the files of a session are named to the user: a segment beside the file the user gave
named the way that file was given (relative or absolute), and the command that continues an
unfinished session into the next free segment name."""

from __future__ import annotations

from pathlib import Path


def named_as_given(path: str | Path, given: str | Path) -> str:
    """``path`` (a segment found by the chain, often absolute) written as ``given`` was when
    both are in one folder (``s1-2.mcap`` for ``prefex inspect s1.mcap``); any other as is."""
    found, asked = Path(path), Path(given)
    if found.resolve().parent == asked.resolve().parent:
        return str(asked.parent / found.name)
    return str(path)


def next_segment_path(out: Path) -> Path:
    """A name for the next segment that does not exist yet (s2.mcap -> s2-2.mcap,
    s2-2.mcap -> s2-3.mcap, skipping names taken)."""
    stem, number = out.stem, 2
    base, _, tail = stem.rpartition("-")
    if base and tail.isdigit():
        stem, number = base, int(tail) + 1
    candidate = out.with_name(f"{stem}-{number}{out.suffix}")
    while candidate.exists():
        number += 1
        candidate = out.with_name(f"{stem}-{number}{out.suffix}")
    return candidate


def resume_command(out: Path) -> str:
    """The exact command that continues the session in ``out``."""
    return f"prefex session --resume {out} --out {next_segment_path(out)}"
