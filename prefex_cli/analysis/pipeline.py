"""From session files to a report directory: the whole of ``prefex analyze``.

:func:`analyze_paths` collects the files (folders recursively), identifies and groups them per
subject (inputs.py), analyzes each subject (its session segments joined, its validation files,
an optional MVNX or XDF recording aligned to the session), then computes the group statistics
and writes report.html, report.md, summary.json, tables/*.csv and figures/*.png|svg.

Robustness: a file that cannot be used (missing, empty, not MCAP, not a prefex session, newer
format, corrupt) becomes one line in ``problems`` naming the file, and the other files are
still analyzed; a truncated file (the writer crashed) is analyzed as far as it is complete,
with a warning. The outputs are written when at least one subject could be analyzed.

Subjects and then figures are processed in one process pool (``workers``, default: the CPU
count up to 4; 1 runs everything in this process), one subject's telemetry in memory per
worker. The drawing code (matplotlib) is loaded before the pool is forked, so its workers
inherit it.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import ExitStack
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from ..errors import SessionFileError
from ..report.document import render_html, render_markdown
from .group import group_metrics
from .inputs import (
    FileInfo,
    SubjectFiles,
    chain_segments,
    collect_files,
    group_files,
    identify,
)
from .render.plan import figure_jobs
from .render.report_blocks import build_report
from .render.tables import build_tables, write_tables
from .subject import SubjectMetrics
from .subject_files import Problem, SubjectOutcome, analyze_subject_files, file_problem
from .summary_json import RunInfo, build_summary, write_summary
from .xdf_mocap import XdfOptions

#: progress(what is being done, steps done, steps in all): the total grows once files are
#: identified (then the subjects and figures are known).
Progress = Callable[[str, int, int], None]
MAX_WORKERS = 4


@dataclass(frozen=True)
class AnalysisResult:
    out_dir: Path
    subjects: tuple[str, ...]
    analyzed: tuple[str, ...]  # files whose data went into the report
    problems: tuple[str, ...]  # one line per file (or argument) that could not be used
    warnings: tuple[str, ...]
    report_html: Path | None = None
    report_md: Path | None = None
    summary_json: Path | None = None
    figures: tuple[Path, ...] = ()
    tables: tuple[Path, ...] = ()

    @property
    def ok(self) -> bool:
        """True when at least one subject was analyzed (the CLI exits 0 then)."""
        return bool(self.subjects)


def analyze_paths(
    paths: Iterable[Path | str],
    out_dir: Path,
    mvnx: Mapping[str, Path] | None = None,
    progress: Progress | None = None,
    workers: int | None = None,
    xdf: Mapping[str, Path] | None = None,
    xdf_options: XdfOptions | None = None,
) -> AnalysisResult:
    """Analyze session and validation files (or folders of them) into ``out_dir``; ``mvnx``
    and ``xdf`` map a subject to its motion-capture recording (MVNX export, XDF recording).

    A report that cannot be written (a full disk, a file-size limit, a read-only folder) is one
    SessionFileError naming the file: the inputs are only read, so nothing is lost, and the
    same command with another --out writes the report."""
    try:
        return _analyze_paths(paths, out_dir, mvnx, progress, workers, xdf, xdf_options)
    except OSError as exc:
        where = exc.filename if exc.filename else out_dir
        raise SessionFileError(
            str(where),
            f"cannot be written ({exc.strerror or exc}); the report in {out_dir} is incomplete "
            "and the session files are untouched (they are only read): run the same command "
            "again with --out on a disk with room",
        ) from None


def _analyze_paths(
    paths: Iterable[Path | str],
    out_dir: Path,
    mvnx: Mapping[str, Path] | None,
    progress: Progress | None,
    workers: int | None,
    xdf: Mapping[str, Path] | None,
    xdf_options: XdfOptions | None,
) -> AnalysisResult:
    tracker = _Tracker(progress)
    paths = list(paths)
    files, missing = collect_files(paths)
    problems: list[Problem] = list(missing)
    tracker.total = len(files) + 1
    infos: list[FileInfo] = []
    for path in files:
        try:
            infos.append(identify(path))
        except Exception as exc:  # any unreadable file is one line, never a traceback
            problems.append(file_problem(path, exc))
        tracker.step(f"identified {Path(path).name}")
    explicit = {str(Path(p).resolve()) for p in paths if Path(p).is_file()}
    beside, chained = chain_segments(infos, explicit)
    infos += beside
    problems.sort(key=lambda problem: problem[0])  # by file name, whatever found them
    groups, warnings = group_files(infos)
    warnings = [*chained, *warnings]
    recordings = (mvnx or {}, xdf or {}, xdf_options)
    warnings += [
        f"--{option} {subject}={path}: no session of subject {subject} among the inputs"
        for option, given in (("mvnx", mvnx or {}), ("xdf", xdf or {}))
        for subject, path in given.items()
        if subject not in groups
    ]
    tracker.total = len(files) + len(groups) + 2 * len(groups) + 5 + 1
    with ExitStack() as stack:
        pool = _executor(stack, workers, len(groups))
        outcomes = _analyze(groups, recordings, pool, tracker)
        subjects = [o.metrics for o in outcomes if o.metrics is not None]
        problems += [p for o in outcomes for p in o.problems]
        warnings += [w for o in outcomes for w in o.warnings]
        analyzed = tuple(f for o in outcomes for f in o.files)
        if not subjects:
            tracker.finish("nothing to analyze")
            return AnalysisResult(out_dir, (), analyzed, _lines(problems), tuple(warnings))
        tracker.total = tracker.done + len(figure_jobs(subjects)) + 1
        result = _write_outputs(subjects, out_dir, analyzed, problems, warnings, pool, tracker)
    tracker.finish("report written")
    return result


def _analyze(
    groups: Mapping[str, SubjectFiles],
    recordings: tuple[Mapping[str, Path], Mapping[str, Path], XdfOptions | None],
    pool: Executor | None,
    tracker: _Tracker,
) -> list[SubjectOutcome]:
    """Each subject's outcome, read in ``pool`` if given, in the subjects' order."""
    mvnx, xdf, options = recordings
    jobs = [
        (files, (_path(mvnx, s), _path(xdf, s), options if s in xdf else None))
        for s, files in groups.items()
    ]
    if pool is None:
        futures = None
    else:
        futures = [pool.submit(analyze_subject_files, f, *recording) for f, recording in jobs]
    outcomes = []
    for index, (files, recording) in enumerate(jobs):
        if futures is None:
            outcomes.append(analyze_subject_files(files, *recording))
        else:
            outcomes.append(futures[index].result())
        tracker.step(f"analyzed {files.subject}")
    return outcomes


def _write_outputs(
    subjects: list[SubjectMetrics],
    out_dir: Path,
    analyzed: tuple[str, ...],
    problems: list[Problem],
    warnings: list[str],
    executor: Executor | None,
    tracker: _Tracker,
) -> AnalysisResult:
    from .render.figures import render_figures  # matplotlib: only when a report is drawn

    out_dir.mkdir(parents=True, exist_ok=True)
    group = group_metrics(subjects)
    figures, failed = render_figures(
        subjects,
        group,
        out_dir / "figures",
        lambda label: tracker.step(f"drew {label}"),
        executor,
    )
    warnings = [*warnings, *failed]
    tables = write_tables(build_tables(subjects, group), out_dir / "tables")
    run = RunInfo(
        datetime.now(UTC).isoformat(timespec="seconds"), analyzed, tuple(problems), tuple(warnings)
    )
    summary = write_summary(build_summary(subjects, group, run), out_dir / "summary.json")
    blocks = build_report(subjects, group, figures, run)
    html_path, md_path = out_dir / "report.html", out_dir / "report.md"
    html_path.write_text(render_html(blocks, "prefex analysis report"), encoding="utf-8")
    md_path.write_text(render_markdown(blocks, out_dir), encoding="utf-8")
    tracker.step("wrote the report")
    return AnalysisResult(
        out_dir,
        tuple(s.subject for s in subjects),
        analyzed,
        _lines(problems),
        tuple(warnings),
        html_path,
        md_path,
        summary,
        tuple(p for f in figures for p in (f.png, f.svg)),
        tuple(tables),
    )


def _path(recordings: Mapping[str, Path], subject: str) -> str | None:
    return str(recordings[subject]) if subject in recordings else None


def _executor(stack: ExitStack, workers: int | None, tasks: int) -> Executor | None:
    count = workers if workers is not None else min(MAX_WORKERS, os.cpu_count() or 1)
    if count <= 1 or tasks == 0:
        return None
    from .render import figures  # noqa: F401  (matplotlib, loaded once: the workers inherit it)

    methods = multiprocessing.get_all_start_methods()
    # fork starts a worker in milliseconds (spawn re-imports numpy and matplotlib)
    context = multiprocessing.get_context("fork" if "fork" in methods else None)
    return stack.enter_context(ProcessPoolExecutor(max_workers=count, mp_context=context))


def _lines(problems: list[Problem]) -> tuple[str, ...]:
    return tuple(f"{file}: {problem}" for file, problem in problems)


class _Tracker:
    def __init__(self, progress: Progress | None) -> None:
        self.progress = progress
        self.done = 0
        self.total = 1

    def step(self, what: str) -> None:
        self.done += 1
        if self.progress is not None:
            self.progress(what, self.done, max(self.total, self.done))

    def finish(self, what: str) -> None:
        if self.progress is not None:
            self.progress(what, self.done, self.done)
