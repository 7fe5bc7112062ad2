"""A simulated study day: several subjects, each a session and a validation on the fast clock.

Subjects differ in their walker (stride time, stance-to-swing ratio, range of motion: drawn
from the subject's seed) and in how they choose (the participant models take turns: power,
linear, ideal). Subjects run in parallel processes; each writes
``<out>/sessions/<subject>-session.mcap`` and ``<subject>-validation.mcap``.
"""

from __future__ import annotations

import multiprocessing
import shutil
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from .errors import UsageError
from .log.chain import read_chain
from .protocol import ProtocolSpec
from .session.jobs import run_session, run_validation
from .session.session_settings import (
    ExoSettings,
    ParticipantKind,
    ParticipantSettings,
    SessionSettings,
)

MODELS = (ParticipantKind.POWER, ParticipantKind.LINEAR, ParticipantKind.IDEAL)


@dataclass(frozen=True)
class DemoSubject:
    subject: str
    participant: ParticipantKind
    seed: int
    beta: float = 5.0


@dataclass(frozen=True)
class DemoResult:
    subject: DemoSubject
    session: Path
    validation: Path
    preferred_id: int
    validated: dict[str, list[bool | None]]


def demo_subjects(count: int, seed: int = 0) -> list[DemoSubject]:
    return [DemoSubject(f"S{k + 1}", MODELS[k % len(MODELS)], seed + k + 1) for k in range(count)]


def run_subject(protocol: ProtocolSpec, subject: DemoSubject, directory: Path) -> DemoResult:
    """One simulated subject's session and validation, on the virtual clock."""
    directory.mkdir(parents=True, exist_ok=True)
    exo = ExoSettings("sim", None, subject.seed)
    participant = ParticipantSettings(subject.participant, subject.seed, subject.beta)
    session_path = directory / f"{subject.subject}-session.mcap"
    validation_path = directory / f"{subject.subject}-validation.mcap"
    settings = SessionSettings(
        protocol=protocol,
        subject=subject.subject,
        out=session_path,
        exo=exo,
        participant=participant,
        seed=subject.seed,
        fast=True,
        overwrite=True,
    )
    outcome = run_session(settings)
    validation = SessionSettings(
        protocol=protocol,
        subject=subject.subject,
        out=validation_path,
        exo=exo,
        participant=participant,
        seed=subject.seed,
        fast=True,
        overwrite=True,
    )
    checked = run_validation(validation, read_chain(session_path))
    return DemoResult(
        subject, session_path, validation_path, outcome.preferred.id, checked.by_group()
    )


def run_demo(
    protocol: ProtocolSpec,
    subjects: list[DemoSubject],
    directory: Path,
    jobs: int = 2,
    on_done: Callable[[DemoResult], None] | None = None,
) -> list[DemoResult]:
    """Every subject, ``jobs`` at a time; results in subject order.

    Ctrl-C (or SIGTERM) stops the day at once: the worker processes ignore SIGINT and are
    terminated by this one, which polls their results five times a second.
    """
    results: list[DemoResult] = []
    if jobs <= 1:
        for subject in subjects:
            results.append(run_subject(protocol, subject, directory))
            if on_done is not None:
                on_done(results[-1])
        return results
    pool = multiprocessing.get_context("fork").Pool(min(jobs, len(subjects)), _ignore_sigint)
    try:
        pending = [pool.apply_async(run_subject, (protocol, s, directory)) for s in subjects]
        while pending:
            ready = [job for job in pending if job.ready()]
            for job in ready:
                pending.remove(job)
                results.append(job.get())
                if on_done is not None:
                    on_done(results[-1])
            if not ready:
                time.sleep(0.2)
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()
    order = {s.subject: k for k, s in enumerate(subjects)}
    return sorted(results, key=lambda r: order[r.subject.subject])


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def prepare_folder(directory: Path, report: Path | None, overwrite: bool) -> None:
    """Refuse to mix a new day with an older one's files unless ``overwrite``, which removes
    them first (the session files of DIRECTORY and the REPORT folder)."""
    old = sorted(directory.glob("*.mcap*")) if directory.is_dir() else []
    stale_report = report is not None and report.is_dir() and any(report.iterdir())
    if (old or stale_report) and not overwrite:
        what = old[0] if old else report
        raise UsageError(
            f"--out: {what} is from an earlier run; choose another folder, or pass --overwrite "
            "to replace it"
        )
    for path in old:
        path.unlink()
    if stale_report and report is not None:
        shutil.rmtree(report)
