"""One subject from files to metrics: read, join segments, import MVNX or XDF, analyze.

Runs in a worker process of the pipeline; returns only small things (the metrics and one-line
messages), so a subject's telemetry never leaves its worker.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import PrefexError, SessionFileError
from ..log.join import read_joined
from ..log.reader import read_session
from ..records.session import SessionData
from ..records.telemetry import MocapBlock
from .inputs import SubjectFiles
from .mvnx import read_mvnx
from .recording_fit import Refused, fit_recording, instead_of
from .subject import SubjectMetrics, analyze_subject
from .xdf import read_xdf
from .xdf_import import align_xdf
from .xdf_mocap import XdfOptions

Problem = tuple[str, str]  # (file, what is wrong with it)


@dataclass(frozen=True)
class SubjectOutcome:
    subject: str
    metrics: SubjectMetrics | None
    files: tuple[str, ...] = ()  # the files whose data went into the metrics
    problems: tuple[Problem, ...] = ()
    warnings: tuple[str, ...] = field(default_factory=tuple)


def analyze_subject_files(
    files: SubjectFiles,
    mvnx_path: str | None,
    xdf_path: str | None = None,
    xdf_options: XdfOptions | None = None,
) -> SubjectOutcome:
    """The subject's metrics from its files."""
    problems: list[Problem] = []
    warnings: list[str] = []
    session = _read(files.session, problems, warnings) if files.session else None
    if session is not None and not session.events:
        problems.append((session.path, "holds no session: only its metadata"))
        session = None
    validations = [
        v
        for v in (_read([p], problems, warnings) for p in files.validations)
        if v is not None and _of_this_session(v, files, warnings)
    ]
    used = [
        *((session.segments or (session.path,)) if session else ()),
        *(v.path for v in validations),
    ]
    for data in (session, *validations):
        if data is not None and data.damage:  # a chain's already names its segments
            named = len(data.segments) > 1
            warnings.append(data.damage if named else f"{data.path}: {data.damage}")
        for lost in () if data is None else data.lost_ends:
            warnings.append(
                f"{lost}: its end was lost (cut short by a crash, or damaged); analyzing what "
                "was recorded"
            )
    if session is None and not validations:
        return SubjectOutcome(files.subject, None, (), tuple(problems), tuple(warnings))
    mocap, source = None, ""
    recording = mvnx_path or xdf_path
    if recording is not None:
        if session is None:
            warnings.append(
                f"{recording}: subject {files.subject} has no session file to "
                "align the recording to; not used"
            )
        else:
            mocap, source = (
                _mvnx(mvnx_path, session, problems, warnings)
                if mvnx_path is not None
                else _xdf(recording, session, xdf_options or XdfOptions(), problems, warnings)
            )
            if mocap is not None:
                used.append(recording)
    try:
        metrics = analyze_subject(session, validations, mocap, source)
    except Exception as exc:  # a bug or an odd file must not stop the other subjects
        problems.append((files.subject, f"subject analysis failed ({type(exc).__name__}: {exc})"))
        return SubjectOutcome(files.subject, None, (), tuple(problems), tuple(warnings))
    return SubjectOutcome(files.subject, metrics, tuple(used), tuple(problems), tuple(warnings))


def _of_this_session(validation: SessionData, files: SubjectFiles, warnings: list[str]) -> bool:
    """False (with a warning) for a validation of an earlier session of the subject: matched by
    session id, else (older files) by path, else by file name (folders may have moved)."""
    source = validation.metadata.validation
    if source is None or not files.earlier_sessions:
        return True
    if source.session_id and (files.session_id or files.earlier_ids):
        if source.session_id in files.earlier_ids:
            warnings.append(
                f"{validation.path}: validates {source.source_session}, an earlier session; "
                "not used"
            )
            return False
        return True
    for key in (_resolved, lambda path: Path(path).name):
        current = {key(p) for p in files.session}
        earlier = {key(p) for p in files.earlier_sessions}
        if key(source.source_session) in current:
            return True
        if key(source.source_session) in earlier:
            warnings.append(
                f"{validation.path}: validates {source.source_session}, an earlier session; "
                "not used"
            )
            return False
    return True


def _resolved(path: str) -> str:
    return str(Path(path).resolve())


def file_problem(path: str, exc: BaseException) -> Problem:
    """A one-line (file, problem) for an exception raised while reading ``path``."""
    if isinstance(exc, SessionFileError):
        text, prefix = str(exc), f"{exc.path}: "
        return exc.path, _flat(text[len(prefix) :] if text.startswith(prefix) else text)
    if isinstance(exc, PrefexError):
        return path, _flat(str(exc))
    return path, _flat(f"cannot be read ({type(exc).__name__}: {exc})")


def _read(paths: list[str], problems: list[Problem], warnings: list[str]) -> SessionData | None:
    """One file, or a session's segments joined on one time axis (log/join.py)."""
    try:
        if len(paths) == 1:
            return read_session(paths[0])
        session, notes = read_joined(paths)
    except Exception as exc:  # decoders raise more than SessionFileError
        problems.append(file_problem(paths[0], exc))
        return None
    warnings.extend(notes)
    return session


def _mvnx(
    path: str, session: SessionData, problems: list[Problem], warnings: list[str]
) -> tuple[MocapBlock | None, str]:
    """The recording on the session clock and how the report names it, or (None, "") with one
    problem line when it cannot be read or does not belong to the session (recording_fit.py)."""
    try:
        recording = read_mvnx(path)
    except Exception as exc:  # XML parsers raise several kinds
        problems.append(file_problem(path, exc))
        return None, ""
    fitted = fit_recording(recording.mocap, recording.start_unix_ms, session)
    if isinstance(fitted, Refused):
        problems.append(
            (
                path,
                f"not joined to subject {session.subject}'s session: {fitted.reason}; "
                f"the report uses {instead_of(session)}",
            )
        )
        return None, ""
    if len(session.mocap):
        warnings.append(f"{path}: replaces the motion capture recorded in {session.path}")
    return fitted.mocap, f"MVNX {Path(path).name} ({fitted.source})"


def _xdf(
    path: str,
    session: SessionData,
    options: XdfOptions,
    problems: list[Problem],
    warnings: list[str],
) -> tuple[MocapBlock | None, str]:
    try:
        recording = read_xdf(path)
    except Exception as exc:  # any unreadable file is one line
        problems.append(file_problem(path, exc))
        return None, ""
    warnings.extend(recording.notes)
    try:
        imported = align_xdf(recording, session, options)
    except Exception as exc:
        problems.append(file_problem(path, exc))
        return None, ""
    warnings.extend(imported.warnings)
    if len(session.mocap):
        warnings.append(f"{path}: replaces the motion capture recorded in {session.path}")
    return imported.mocap, imported.source


def _flat(text: str) -> str:
    return " ".join(text.split())
