"""Which report figures to draw, as jobs a process pool can draw in parallel; no matplotlib.

The figures are the paper's (Fig. 2C, 3 to 9), in its order. Figures without data (no motion
capture: no synergies; no known foot-off: no stance/swing) are left out, and the report says
so. Fig. 2C and Fig. 6 are drawn once per subject with comparisons, ``PER_SUBJECT_JOB``
subjects to a job on one reused figure. Each job is one :class:`FigureJob`, so an executor (a
process pool) draws them in parallel, and a job is sent only the subjects it draws.

This module plans; figures.py draws (and dispatches the jobs to the pool). matplotlib (0.3 s
to import) is not loaded with this module.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..subject import SubjectMetrics

FigureStep = Callable[[str], None]

#: Fig. 2C or Fig. 6 of this many subjects is one job (one reused figure).
PER_SUBJECT_JOB = 4
PER_SUBJECT_KINDS = ("profiles", "pairs")


@dataclass(frozen=True)
class FigureJob:
    kind: str  # profiles | preferred | features | weights | pairs | synergies | ...
    label: str
    subject_indices: tuple[int, ...] = ()  # for the per-subject kinds
    stems: tuple[str, ...] = ()


def figure_jobs(subjects: Sequence[SubjectMetrics]) -> list[FigureJob]:
    """The figures to draw, in report order."""
    if not subjects:
        return []
    learned = [i for i, s in enumerate(subjects) if s.comparisons]
    jobs = _per_subject(subjects, learned, "profiles", "profiles tested")
    jobs += [
        FigureJob("preferred", "preferred torque and power"),
        FigureJob("features", "final features"),
    ]
    if learned:
        jobs.append(FigureJob("weights", "weights over comparisons"))
    jobs += _per_subject(subjects, learned, "pairs", "pairs and weights")
    jobs += [
        FigureJob("synergies", "synergies"),
        FigureJob("stance_swing", "stance/swing"),
        FigureJob("power_ratio", "power ratio"),
    ]
    return jobs


def _per_subject(
    subjects: Sequence[SubjectMetrics], indices: list[int], kind: str, what: str
) -> list[FigureJob]:
    stems = unique_stems([subjects[i] for i in indices])
    jobs = []
    for start in range(0, len(indices), PER_SUBJECT_JOB):
        chunk = tuple(indices[start : start + PER_SUBJECT_JOB])
        names = ", ".join(subjects[i].subject for i in chunk)
        stem = tuple(stems[start : start + PER_SUBJECT_JOB])
        jobs.append(FigureJob(kind, f"{what} {names}", chunk, stem))
    return jobs


def subjects_for(job: FigureJob, subjects: Sequence[SubjectMetrics]) -> list[SubjectMetrics]:
    """What ``job`` draws from: its own subjects, or all of them for a group figure."""
    if job.kind in PER_SUBJECT_KINDS:
        return [subjects[i] for i in job.subject_indices]
    return list(subjects)


def source_names(subjects: Sequence[SubjectMetrics]) -> list[str]:
    """``S1: s1.mcap + s1-2.mcap + s1-val.mcap`` per subject: every segment of its session
    (a resumed session's data come from all of them), then its validation files."""
    names = []
    for s in subjects:
        files = [f for f in (*(s.segments or (s.session_file,)), *s.validation_files) if f]
        names.append(f"{s.subject}: " + " + ".join(Path(f).name for f in files))
    return names


def unique_stems(subjects: Sequence[SubjectMetrics]) -> list[str]:
    """File-name-safe, distinct stems for the subjects' ids."""
    stems: list[str] = []
    for index, s in enumerate(subjects):
        safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in s.subject)
        stem = safe or f"subject{index + 1}"
        stems.append(stem if stem not in stems else f"{stem}_{index + 1}")
    return stems
