"""Study scripts: a whole study day from one YAML file (``prefex run SCRIPT.yaml``).

A script names the protocol, the subject, the device and the participant once, then lists
the steps in order: ``familiarize`` (the familiarization walk, run at the start of the next
session step), ``session``, ``rest`` (``{duration_s: N}``), ``validate`` and ``analyze``
(``{out: DIR}``). ``lsl: true`` publishes every session and validation step on Lab
Streaming Layer (``lsl_wait_s``: how long each waits for a recorder). Files go to ``out_dir``
as ``<subject>-session.mcap`` and ``<subject>-validation.mcap``. See
protocols/ramella2024-day.yaml.

Both folders are relative to the working directory. An ``out_dir`` given on the command line
(``prefex run --out-dir X``) takes everything the day writes: the files into X, and a
relative analyze ``out`` under X too (``X/report/S1``).

Continued (``--continue``), the day skips what it already did: a finished session or
validation, and a rest that a later step's file shows the day went past.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..clock import Clock, RealClock, VirtualClock
from ..errors import ProtocolError
from ..log.chain import read_chain
from ..log.reader import read_session
from ..protocol import ProtocolSpec, load_protocol
from ..yaml_section import Section, load_yaml_mapping
from .frontend import OperatorInput, SessionObserver
from .jobs import run_session, run_validation
from .options import SessionOptions
from .resume import ResumePlan, prepare_resume
from .session_settings import (
    ExoSettings,
    ParticipantKind,
    ParticipantSettings,
    SessionSettings,
    subject_walker_seed,
)

SCRIPT_FORMAT_VERSION = 1


class StepKind(enum.StrEnum):
    FAMILIARIZE = "familiarize"
    SESSION = "session"
    REST = "rest"
    VALIDATE = "validate"
    ANALYZE = "analyze"


@dataclass(frozen=True)
class Step:
    kind: StepKind
    duration_s: float = 0.0  # rest
    out: Path | None = None  # analyze


@dataclass(frozen=True)
class StudyScript:
    source: str
    protocol: ProtocolSpec
    out_dir: Path
    base: SessionSettings  # subject, device, participant, clock; out is set per step
    steps: tuple[Step, ...]
    #: the folder of ``--out-dir`` (None: the script's out_dir): relative analyze outs go there
    moved_to: Path | None = None

    def session_path(self) -> Path:
        return self.out_dir / f"{self.base.subject}-session.mcap"

    def validation_path(self) -> Path:
        return self.out_dir / f"{self.base.subject}-validation.mcap"

    def report_dir(self, step: Step) -> Path:
        """Where an analyze step writes: its ``out`` (default ``report``); a relative one
        under ``--out-dir`` when the day was moved there."""
        out = step.out or Path("report")
        if self.moved_to is None or out.is_absolute():
            return out
        return self.moved_to / out

    def existing_files(self) -> list[Path]:
        """The day's files already on disk (a day run before)."""
        kinds = {step.kind for step in self.steps}
        paths = [self.session_path()] if StepKind.SESSION in kinds else []
        paths += [self.validation_path()] if StepKind.VALIDATE in kinds else []
        return [path for path in paths if path.exists()]

    def went_past(self, index: int) -> bool:
        """A later step's file exists: the day already went past step ``index``."""
        for step in self.steps[index + 1 :]:
            if step.kind is StepKind.SESSION and self.session_path().exists():
                return True
            if step.kind is StepKind.VALIDATE and self.validation_path().exists():
                return True
        return False


Frontend = Callable[
    [SessionSettings], AbstractContextManager[tuple[SessionObserver, OperatorInput]]
]


def load_script(path: Path, out_dir: Path | None = None) -> StudyScript:
    source = str(path)
    top = Section(source, "", load_yaml_mapping(path))
    version = top.integer("format_version", SCRIPT_FORMAT_VERSION, minimum=1)
    if version > SCRIPT_FORMAT_VERSION:
        raise top.error("format_version", f"expected {SCRIPT_FORMAT_VERSION} or lower", version)
    protocol_name = top.string("protocol")
    protocol = load_protocol(
        (path.parent / protocol_name).resolve()
        if not Path(protocol_name).is_absolute()
        else Path(protocol_name)
    )
    subject = top.string("subject")
    written_dir = Path(top.string("out_dir", f"sessions/{subject}"))
    directory = out_dir or written_dir  # --out-dir wins over the script's out_dir
    participant_name = top.choice("participant", [k.value for k in ParticipantKind], "interactive")
    sim = top.section("sim")
    weights_raw = sim.raw("weights", None)
    if weights_raw is not None and (not isinstance(weights_raw, list) or len(weights_raw) != 6):
        raise sim.error("weights", "expected a list of 6 numbers", weights_raw)
    participant = ParticipantSettings(
        ParticipantKind(participant_name),
        seed=sim.integer("seed", 0, minimum=0),
        beta=sim.number("beta", 5.0, positive=True),
        weights=None if weights_raw is None else tuple(float(v) for v in weights_raw),
    )
    sim.finish()
    key_file = top.raw("key_file", None)
    walker = participant.seed if sim.has("seed") else subject_walker_seed(subject)
    key = None if key_file is None else Path(key_file)
    exo = ExoSettings(top.string("exo", "sim"), key, walker)
    fast = top.boolean("fast", False)
    lsl = top.boolean("lsl", False)
    if lsl and fast:
        raise top.error("lsl", "expected false with fast: true (LSL publishes in real time)", lsl)
    lsl_wait_s = top.number("lsl_wait_s", 60.0, minimum=0.0)
    seed = top.raw("seed", None)
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
        raise top.error("seed", "expected a whole number", seed)
    steps = _steps(top)
    top.finish()
    base = SessionSettings(
        protocol=protocol,
        subject=subject,
        out=directory / "unused.mcap",
        exo=exo,
        participant=participant,
        seed=seed,
        fast=fast,
        lsl=lsl,
        lsl_wait_s=lsl_wait_s,
    )
    return StudyScript(source, protocol, directory, base, steps, out_dir)


def _steps(top: Section) -> tuple[Step, ...]:
    raw = top.raw("steps")
    if not isinstance(raw, list) or not raw:
        raise top.error("steps", "expected a non-empty list of steps", raw)
    steps = []
    names = ", ".join(k.value for k in StepKind)
    for index, item in enumerate(raw):
        where = f"steps[{index}]"
        name, options = (item, {}) if isinstance(item, str) else _single(top, where, item)
        if name not in {k.value for k in StepKind}:
            raise top.error(where, f"expected one of {names}", name)
        section = Section(top.source, where + f".{name}", options)
        kind = StepKind(name)
        if kind is StepKind.REST:
            steps.append(Step(kind, duration_s=section.number("duration_s", positive=True)))
        elif kind is StepKind.ANALYZE:
            steps.append(Step(kind, out=Path(section.string("out", "report"))))
        else:
            steps.append(Step(kind))
        section.finish()
        if kind is StepKind.FAMILIARIZE and (
            index + 1 >= len(raw) or raw[index + 1] != StepKind.SESSION.value
        ):
            raise top.error(where, "expected familiarize to come right before a session step", name)
    return tuple(steps)


def _single(top: Section, where: str, item: Any) -> tuple[str, Any]:
    if not isinstance(item, dict) or len(item) != 1:
        raise top.error(where, "expected a step name or {name: {options}}", item)
    ((name, options),) = item.items()
    return str(name), options


@dataclass(frozen=True)
class StepHooks:
    """What the front end is told and asked while a script runs.

    started(index, step, note): a step begins (note says what it will do);
    finished(index, step, result): it ended, with one line of its result;
    rest(seconds, clock): walk the rest (default: sleep on the clock);
    analyze(paths, out): the analysis step (None: the step is skipped with a note).
    """

    started: Callable[[int, Step, str], None] = lambda index, step, note: None
    finished: Callable[[int, Step, str], None] = lambda index, step, result: None
    rest: Callable[[float, Clock], None] = lambda seconds, clock: clock.sleep_until(
        clock.now_s() + seconds
    )
    analyze: Callable[[list[Path], Path], str] | None = None


def run_script(
    script: StudyScript,
    frontend: Frontend,
    hooks: StepHooks = StepHooks(),
    continuing: bool = False,
) -> list[Path]:
    """Run every step in order; returns the files written (a session's segments included).

    ``continuing``: the day was stopped before; steps whose files are finished are skipped, an
    unfinished session is resumed into its next segment, an unfinished validation is walked
    again into a new file.
    """
    script.out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    familiarize = False
    clock: Clock = VirtualClock() if script.base.fast else RealClock()
    for index, step in enumerate(script.steps):
        if step.kind is StepKind.FAMILIARIZE:
            started = continuing and script.session_path().exists()
            familiarize = not started
            walk = f"{script.protocol.familiarization.duration_s:g} s on the fixed profile"
            note = (
                "skipped: the session it opens has already started"
                if started
                else f"{walk} at the start of step {index + 2}, the session (S skips it)"
            )
            hooks.started(index, step, note)
            continue
        if step.kind is StepKind.SESSION:
            target = _session_target(script, familiarize, continuing)
            hooks.started(index, step, target.note)
            result = _session_step(target, frontend, written)
            familiarize = False
        elif step.kind is StepKind.REST:
            if continuing and script.went_past(index):
                hooks.started(index, step, f"{step.duration_s:g} s: already done")
                result = "skipped (the day went on past it)"
            else:
                hooks.started(index, step, f"{step.duration_s:g} s, assistance off")
                hooks.rest(step.duration_s, clock)
                result = "rested"
        elif step.kind is StepKind.VALIDATE:
            result = _validation_step(script, index, step, hooks, frontend, continuing, written)
        else:
            out = script.report_dir(step)
            hooks.started(index, step, f"into {out}")
            result = (
                "skipped (no analysis here)"
                if hooks.analyze is None
                else hooks.analyze(list(written), out)
            )
        hooks.finished(index, step, result)
    return written


@dataclass(frozen=True)
class _SessionTarget:
    """What a session step will do: the file it writes (or the finished chain it skips)."""

    note: str
    settings: SessionSettings
    plan: ResumePlan | None = None
    done: tuple[str, ...] = ()


def _session_target(script: StudyScript, familiarize: bool, continuing: bool) -> _SessionTarget:
    first = script.session_path()
    settings = replace(script.base, out=first, familiarize=familiarize)
    if not (continuing and first.exists()):
        return _SessionTarget(f"into {first}", settings)
    chain = read_chain(first)
    if chain.complete:
        return _SessionTarget("already done", settings, done=tuple(chain.paths))
    out = _next_free(first)
    plan = prepare_resume(first, out, SessionOptions(), overwrite=False)
    settings = replace(
        plan.settings,
        lsl=script.base.lsl,
        lsl_wait_s=script.base.lsl_wait_s,
        foxglove=script.base.foxglove,
    )
    return _SessionTarget(f"continuing {first} into {out}", settings, plan)


def _session_step(target: _SessionTarget, frontend: Frontend, written: list[Path]) -> str:
    if target.done:
        written += [Path(p) for p in target.done]
        return f"already done ({', '.join(target.done)})"
    settings = target.settings
    with frontend(settings) as (observer, keys):
        outcome = run_session(settings, observer, keys, resume=target.plan)
    chain = read_chain(settings.out)
    written += [Path(p) for p in chain.paths]
    return (
        f"{len(outcome.answers)} comparisons; preferred #{outcome.preferred.id} (its P(best) "
        f"{outcome.p_best_preferred:.0%}); {settings.out}"
    )


def _validation_step(
    script: StudyScript,
    index: int,
    step: Step,
    hooks: StepHooks,
    frontend: Frontend,
    continuing: bool,
    written: list[Path],
) -> str:
    if not script.session_path().exists():
        raise ProtocolError(
            script.source,
            f"steps[{index}]",
            "expected a session step before validate",
            show_got=False,
        )
    out = script.validation_path()
    if continuing and out.exists():
        done = read_session(out, telemetry=False).session_end()
        if done is not None and done.completed:
            hooks.started(index, step, "already done")
            written.append(out)
            return f"already done ({out})"
        stopped, out = out, _next_free(out)
        hooks.started(index, step, f"{stopped} did not finish: walked again into {out}")
    else:
        hooks.started(index, step, f"into {out}")
    settings = replace(script.base, out=out)
    chain = read_chain(script.session_path())
    with frontend(settings) as (observer, keys):
        outcome = run_validation(settings, chain, observer, keys)
    written.append(out)
    groups = ", ".join(
        f"{group} {'yes' if all(v) else 'no'}" for group, v in outcome.by_group().items()
    )
    return f"profile #{outcome.preferred.id}: {groups}; {out}"


def _next_free(path: Path) -> Path:
    """path-2.mcap, path-3.mcap, ...: the first that does not exist."""
    number = 2
    while (candidate := path.with_name(f"{path.stem}-{number}{path.suffix}")).exists():
        number += 1
    return candidate
