"""Which files to analyze, and whose they are: paths to per-subject groups of files.

Folders are searched recursively for ``*.mcap``. Each file is identified cheaply from the MCAP
Metadata record the writer adds (kind, subject, segment, session id: a summary lookup, no chunk
is decompressed); a file without a usable summary (crashed, foreign) is identified by reading
its metadata message. Files are then grouped per subject: the segments of one session share a
session id (files of an older prefex without one are chained by their ``resumed_from`` links),
and validation files. Several distinct sessions of one subject: the latest is analyzed, the
others are listed as warnings (and a validation of one of those is left out, subject_files.py).

A segment of a resumed session given as a file (``prefex analyze k1-2.mcap``) brings the other
segments of its chain from beside it (:func:`chain_segments`, log/chain.find_segments), with
one line saying so; when an earlier segment is not there, one line says which is missing and
that the result is partial. Files found in a given folder are not searched again: the folder
holds whatever is beside them.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import SessionFileError
from ..log.chain import SegmentIdentity, find_segments
from ..log.channels import METADATA_RECORD
from ..log.reader import read_metadata
from ..log.scan import summary_metadata
from ..records.session import SessionKind


@dataclass(frozen=True)
class FileInfo:
    path: str
    kind: SessionKind
    subject: str
    segment_index: int
    created_utc: str
    session_id: str = ""
    resumed_from: str | None = None


@dataclass
class SubjectFiles:
    """The files of one subject: the session's segments (in order) and the validations."""

    subject: str
    session: list[str] = field(default_factory=list)
    session_id: str = ""
    validations: list[str] = field(default_factory=list)
    earlier_sessions: list[str] = field(default_factory=list)  # left out (not the latest)
    earlier_ids: list[str] = field(default_factory=list)


def collect_files(paths: Iterable[Path | str]) -> tuple[list[str], list[tuple[str, str]]]:
    """(files in order without duplicates, problems as (path, problem))."""
    files: list[str] = []
    problems: list[tuple[str, str]] = []
    for given in paths:
        path = Path(given)
        if path.is_dir():
            found = sorted(str(p) for p in path.rglob("*.mcap") if p.is_file())
            if not found:
                problems.append((str(path), "a folder without .mcap files"))
            files += found
        elif path.exists():
            files.append(str(path))
        else:
            problems.append((str(path), "no such file or folder"))
    unique = list(dict.fromkeys(files))
    return unique, problems


def identify(path: str) -> FileInfo:
    """Kind, subject and place in its session of one file; raises SessionFileError (from the
    reader) if it is not a usable session file."""
    identity = SegmentIdentity.of(path)
    record = summary_metadata(path, METADATA_RECORD)
    created = record.get("created_utc", "") if record is not None else ""
    if record is None:
        created = read_metadata(path).created_utc
    return FileInfo(
        path,
        identity.kind,
        identity.subject,
        identity.index,
        created,
        identity.session_id,
        identity.resumed_from,
    )


def group_files(infos: Iterable[FileInfo]) -> tuple[dict[str, SubjectFiles], list[str]]:
    """Per subject (in order of first appearance) their files, and warnings."""
    groups: dict[str, SubjectFiles] = {}
    sessions: dict[str, list[FileInfo]] = {}
    for info in sorted(infos, key=lambda i: (i.created_utc, i.segment_index)):
        group = groups.setdefault(info.subject, SubjectFiles(info.subject))
        if info.kind is SessionKind.VALIDATION:
            group.validations.append(info.path)
        else:
            sessions.setdefault(info.subject, []).append(info)
    warnings: list[str] = []
    for subject, files in sessions.items():
        chains = []
        for chain in _chains(files):
            branch, fork = _continuing_branch(chain)
            chains.append(branch)
            if fork:
                warnings.append(f"subject {subject}: {fork}")
        latest = chains[-1]
        groups[subject].session = [i.path for i in latest]
        groups[subject].session_id = latest[0].session_id
        for older in chains[:-1]:
            groups[subject].earlier_sessions += [i.path for i in older]
            groups[subject].earlier_ids += [older[0].session_id] if older[0].session_id else []
            warnings.append(
                f"subject {subject}: {older[0].path} is an earlier session; analyzed the "
                f"latest, {latest[0].path}"
            )
    return groups, warnings


def _chains(files: list[FileInfo]) -> list[list[FileInfo]]:
    """The sessions among one subject's session files, each as its segments in order, the
    sessions in the order they started."""
    chains: list[list[FileInfo]] = []
    by_id: dict[str, list[FileInfo]] = {}
    for info in files:
        if info.session_id:
            chain = by_id.get(info.session_id)
            if chain is None:
                chain = by_id[info.session_id] = []
                chains.append(chain)
            chain.append(info)
            continue
        previous = _linked(chains, info)
        if previous is not None:
            previous.append(info)
        else:
            chains.append([info])
    return [sorted(chain, key=lambda i: i.segment_index) for chain in chains]


def _continuing_branch(chain: list[FileInfo]) -> tuple[list[FileInfo], str]:
    """The branch of a forked session that continues (the longest from segment 0, the most
    recent of equal length), and one line saying what forked and what was left out ("" when
    the chain did not fork: two resumes of one file at once, before prefex locked sessions)."""
    indices = [info.segment_index for info in chain]
    if len(set(indices)) == len(indices):
        return chain, ""
    by_name = {Path(info.path).name: info for info in chain}

    def parent(info: FileInfo) -> FileInfo | None:
        found = by_name.get(Path(info.resumed_from).name) if info.resumed_from else None
        if found is None or found.segment_index != info.segment_index - 1:
            return None
        return found

    continued = {id(p) for info in chain if (p := parent(info)) is not None}
    branches = []
    for leaf in (info for info in chain if id(info) not in continued):
        branch = [leaf]
        while (up := parent(branch[0])) is not None:
            branch.insert(0, up)
        branches.append(branch)
    kept = max(branches, key=lambda b: (len(b), b[-1].created_utc, b[-1].path))
    left = [info for info in chain if all(info is not k for k in kept)]
    forks = [info for info in kept if sum(1 for c in chain if parent(c) is info) > 1] or kept[:1]
    at = forks[0]
    children = " and ".join(c.path for c in chain if parent(c) is at)
    return kept, (
        f"the session forked: {at.path} is continued by {children or 'two segments'} (two "
        f"resumes at once); analyzed the branch that continues ({', '.join(i.path for i in kept)})"
        f", left out {', '.join(i.path for i in left)}"
    )


def _linked(chains: list[list[FileInfo]], info: FileInfo) -> list[FileInfo] | None:
    """The chain an older file (no session id) continues: by its resumed_from link (path, else
    file name), else the latest chain whose last segment is the one before it."""
    if info.segment_index == 0:
        return None
    link = info.resumed_from
    for chain in reversed(chains):
        last = chain[-1]
        if last.session_id or last.segment_index != info.segment_index - 1:
            continue
        if link is None or Path(link).name == Path(last.path).name:
            return chain
    return None


def chain_segments(infos: list[FileInfo], explicit: set[str]) -> tuple[list[FileInfo], list[str]]:
    """(the segments of the chains of the session files in ``explicit`` that were not given,
    one line per chain completed or left partial): module docstring."""
    given = {_resolved(i.path) for i in infos}
    added: list[FileInfo] = []
    lines: list[str] = []
    searched: set[str] = set()
    for info in infos:
        if (
            info.kind is not SessionKind.SESSION
            or _resolved(info.path) not in explicit
            or (info.session_id and info.session_id in searched)
        ):
            continue
        searched.add(info.session_id)
        try:
            chain = find_segments(info.path)
        except SessionFileError as exc:
            lines.append(_partial(info, exc))
            continue
        missing = [s for s in chain if _resolved(s.path) not in given]
        if not missing:
            continue
        for segment in missing:
            added.append(identify(segment.path))
            given.add(_resolved(segment.path))
        names = ", ".join(Path(s.path).name for s in missing)
        lines.append(
            f"{info.path}: segment {info.segment_index + 1} of {len(chain)} of subject "
            f"{info.subject}'s session; analyzed with the other "
            f"{'segment' if len(missing) == 1 else 'segments'} beside it ({names})"
        )
    return added, lines


def _partial(info: FileInfo, exc: SessionFileError) -> str:
    """The line for a segment whose earlier segments cannot be found."""
    link = info.resumed_from or "its earlier segment"
    return (
        f"{info.path}: segment {info.segment_index + 1} of subject {info.subject}'s session; "
        f"its earlier segments are missing ({Path(link).name} is not beside it): the result is "
        f"partial, this file's comparisons only"
        if "which is missing" in str(exc)
        else f"{info.path}: the result is partial, this file's comparisons only "
        f"({str(exc).removeprefix(f'{exc.path}: ')})"
    )


def _resolved(path: str) -> str:
    return str(Path(path).resolve())
