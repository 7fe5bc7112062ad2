"""Figures drawn ahead from the records alone are kept only when the full analysis agrees."""

from __future__ import annotations

import multiprocessing
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

from prefex_cli.analysis.group import group_metrics
from prefex_cli.analysis.inputs import collect_files, group_files, identify
from prefex_cli.analysis.render.plan import (
    RECORD_KINDS,
    FigureFile,
    draw_ahead,
    figure_jobs,
    record_view,
    render_figures,
)
from prefex_cli.analysis.subject import SubjectMetrics
from prefex_cli.analysis.subject_files import analyze_subject_files

from .conftest import WrittenFiles


class CountingPool(ProcessPoolExecutor):
    """A real process pool that counts the jobs it was given."""

    submitted = 0

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
        self.submitted += 1
        return super().submit(fn, *args, **kwargs)


def _subjects(written: WrittenFiles, telemetry: bool) -> list[SubjectMetrics]:
    files, _ = collect_files([*written.sessions, *written.validations])
    groups, _ = group_files([identify(path) for path in files])
    outcomes = [analyze_subject_files(g, None, telemetry=telemetry) for g in groups.values()]
    return [o.metrics for o in outcomes if o.metrics is not None]


def test_the_records_alone_give_the_record_view_of_the_full_analysis(
    written: WrittenFiles,
) -> None:
    early, full = _subjects(written, telemetry=False), _subjects(written, telemetry=True)
    assert [record_view(s) for s in early] == [record_view(s) for s in full]
    assert all(not s.profile_power for s in early)  # no telemetry was read


def _drawn_with(
    early: list[SubjectMetrics], subjects: list[SubjectMetrics], directory: Path
) -> tuple[list[FigureFile], int, int]:
    """The figures of ``subjects`` with those of ``early`` drawn ahead, in a real pool; the
    jobs sent ahead and the jobs sent after."""
    directory.mkdir()
    with CountingPool(max_workers=2, mp_context=multiprocessing.get_context("fork")) as pool:
        ahead = draw_ahead(early, group_metrics(early), directory, pool)
        sent_ahead = pool.submitted
        figures, problems = render_figures(
            subjects, group_metrics(subjects), directory, executor=pool, ahead=ahead
        )
    assert problems == []
    return figures, sent_ahead, pool.submitted - sent_ahead


def _same_pictures(figures: list[FigureFile], reference: list[FigureFile]) -> None:
    assert [f.name for f in figures] == [f.name for f in reference]
    for mine, theirs in zip(figures, reference, strict=True):
        assert mine.png.read_bytes() == theirs.png.read_bytes(), mine.name


def test_figures_drawn_ahead_from_the_same_records_are_kept(
    written: WrittenFiles, tmp_path: Path
) -> None:
    early, subjects = _subjects(written, telemetry=False), _subjects(written, telemetry=True)
    reference, _ = render_figures(subjects, group_metrics(subjects), tmp_path / "reference")
    figures, ahead, after = _drawn_with(early, subjects, tmp_path / "figures")
    jobs = figure_jobs(subjects)
    assert ahead == len([job for job in jobs if job.kind in RECORD_KINDS]) == 4
    assert after == len(jobs) - ahead  # only the telemetry's figures were left to draw
    _same_pictures(figures, reference)


def test_a_figure_whose_records_changed_is_drawn_again_and_one_left_out_is_removed(
    written: WrittenFiles, tmp_path: Path
) -> None:
    subjects = _subjects(written, telemetry=True)
    first, second = subjects
    assert first.final_features is not None
    changed = replace(first, final_features={k: v + 0.5 for k, v in first.final_features.items()})
    gone = replace(second, subject="S9")  # read early, not in the analysis
    reference, _ = render_figures(subjects, group_metrics(subjects), tmp_path / "reference")
    figures, ahead, after = _drawn_with([changed, second, gone], subjects, tmp_path / "figures")
    # every job drawn ahead had the changed subject or S9 in it: all drawn again
    assert (ahead, after) == (4, len(figure_jobs(subjects)))
    _same_pictures(figures, reference)
    written_files = sorted(p.name for p in (tmp_path / "figures").iterdir())
    assert written_files == sorted(p.name for f in reference for p in (f.png, f.svg))
    assert not [name for name in written_files if "S9" in name]
