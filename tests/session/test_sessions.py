"""Whole sessions and validations on the virtual clock, with simulated and scripted answers."""

from __future__ import annotations

import itertools
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from prefex_cli.answers import Answer
from prefex_cli.batch import Batch
from prefex_cli.errors import SessionAborted, SessionFileError, UsageError
from prefex_cli.exo.sim.walker import WalkerParams
from prefex_cli.log.chain import read_chain
from prefex_cli.log.reader import read_session
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.records.events import (
    Abort,
    AnswerChanged,
    EventData,
    Phase,
    PhaseStart,
    Reason,
    Repeat,
    Resume,
    SessionEnd,
    ValidationResult,
)
from prefex_cli.records.session import SegmentRecord, SessionData, SessionKind
from prefex_cli.session.frontend import RecordingObserver, ScriptedKeys
from prefex_cli.session.jobs import learner_for, run_session, run_validation
from prefex_cli.session.options import SessionOptions
from prefex_cli.session.resume import prepare_resume
from prefex_cli.session.session_settings import ParticipantKind

from .conftest import settings_for


def of_type(data: SessionData, kind: type) -> list[EventData]:
    return [e.data for e in data.events if isinstance(e.data, kind)]  # type: ignore[misc]


def test_whole_session_follows_the_protocol(tmp_path: Path, demo: ProtocolSpec) -> None:
    out = tmp_path / "s.mcap"
    outcome = run_session(settings_for(demo, out))
    data = read_session(out)
    assert not data.truncated
    assert [r.comparison for r in data.learning] == [1, 2, 3, 4]
    assert len(outcome.answers) == 4
    # phases of comparison 1 start exactly on their deadlines (host ns)
    starts = [
        (e.data.phase, e.time_ns)
        for e in data.events
        if isinstance(e.data, PhaseStart) and e.data.comparison == 1
    ]
    assert [p for p, _ in starts] == [Phase.TRIAL_A, Phase.GAP, Phase.TRIAL_B, Phase.ANSWER]
    gaps_s = [(b - a) / 1e9 for (_, a), (_, b) in itertools.pairwise(starts)]
    assert gaps_s == pytest.approx([5.0, 2.0, 5.0], abs=1e-6)
    # the telemetry covers the whole session at 500 Hz
    assert len(data.telemetry) == pytest.approx(4 * 14 * 500, abs=2)
    # the learner replayed from the recorded answers reaches the recorded conclusion
    batch = Batch.recorded(data.metadata.batch, data.metadata.seeds.batch or 0)
    learner = learner_for(demo, batch, data.metadata.seeds.learner or 0)
    for record in data.learning:
        assert learner.next_query() == record.pair
        learner.record(record.pair[0], record.pair[1], record.answer)
    preferred = learner.result().preferred_id
    assert preferred == data.learning[-1].preferred_id == outcome.preferred.id
    end = data.session_end()
    assert end is not None and end.completed and end.preferred_id == outcome.preferred.id
    assert end.p_best_preferred == data.learning[-1].p_best_preferred == outcome.p_best_preferred


def test_the_log_clock_is_the_session_clock(tmp_path: Path, demo: ProtocolSpec) -> None:
    """origin_ns is the clock's t = 0: the first phase starts at origin + 0 on the log axis."""
    out = tmp_path / "s.mcap"
    run_session(settings_for(demo, out))
    data = read_session(out)
    first = next(e for e in data.events if isinstance(e.data, PhaseStart))
    assert first.time_ns == data.metadata.origin_ns
    assert data.metadata.segment == SegmentRecord(0, None, 0, data.metadata.segment.session_id)
    assert len(data.metadata.segment.session_id) == 16


def test_validation_runs_every_group_in_random_order(tmp_path: Path, demo: ProtocolSpec) -> None:
    session = tmp_path / "s.mcap"
    outcome = run_session(settings_for(demo, session))
    chain = read_chain(session)
    validation = run_validation(settings_for(demo, tmp_path / "v.mcap"), chain)
    assert {r.trial.group for r in validation.results} == {
        "peak_torques",
        "peak_times",
        "rise_times",
    }
    data = read_session(tmp_path / "v.mcap")
    assert data.kind is SessionKind.VALIDATION
    source = data.metadata.validation
    assert source is not None and source.preferred_id == outcome.preferred.id
    assert source.session_id == chain.metadata.segment.session_id
    assert (source.answered, source.planned, source.incomplete_allowed) == (4, 4, False)
    results = of_type(data, ValidationResult)
    assert [r.group for r in results] == [r.trial.group for r in validation.results]  # type: ignore[union-attr]
    for result in validation.results:
        moved = [
            abs(a - b)
            for a, b in zip(
                result.trial.perturbed.features, outcome.preferred.features, strict=True
            )
        ]
        delta = 2.0 if result.trial.group == "peak_torques" else 7.0
        assert sorted(moved)[-2:] == pytest.approx([delta, delta])
        assert sorted(moved)[:4] == [0.0] * 4


def test_scripted_keys_answer_change_repeat_pause(tmp_path: Path, demo: ProtocolSpec) -> None:
    keys = ScriptedKeys(
        [
            (12.5, "x"),
            (12.5, "a"),
            (13.0, "b"),  # comparison 1: change A->B
            (15.0, "r"),  # comparison 2 repeated during trial A
            (23.0, "p"),
            (25.0, "p"),  # paused 2 s during trial B
            (29.5, "="),
            (43.5, "A"),
            (57.5, "b"),
        ]
    )
    observer = RecordingObserver()
    out = tmp_path / "s.mcap"
    outcome = run_session(settings_for(demo, out, ParticipantKind.INTERACTIVE), observer, keys)
    data = read_session(out)
    assert [r.answer for r in data.learning] == [Answer.B, Answer.EQUAL, Answer.A, Answer.B]
    assert [a.answer for a in outcome.answers] == [Answer.B, Answer.EQUAL, Answer.A, Answer.B]
    pair = data.learning[0].pair
    assert of_type(data, AnswerChanged) == [AnswerChanged(1, Answer.A, Answer.B, pair[1])]
    assert of_type(data, Repeat) == [Repeat(2, Reason.KEY)]
    resumes = of_type(data, Resume)
    assert resumes[0] == Resume(pytest.approx(2.0))  # type: ignore[arg-type]
    assert "Key X does nothing; keys: A, B, = (about equal), R (repeat), P (pause), Q (stop)" in (
        observer.notices
    )
    assert observer.pauses == [True, False]
    trial_b = [
        e
        for e in data.events
        if isinstance(e.data, PhaseStart)
        and e.data.comparison == 2
        and e.data.phase in (Phase.TRIAL_B, Phase.ANSWER)
        and e.data.attempt == 1
    ]
    assert (trial_b[1].time_ns - trial_b[0].time_ns) / 1e9 == pytest.approx(7.0)  # 5 s + 2 s


def test_answer_keys_outside_the_answer_phase_say_when_answers_are_taken(
    tmp_path: Path, demo: ProtocolSpec
) -> None:
    keys = ScriptedKeys([(1.0, "a"), (6.0, "s"), (12.5, "a")])
    observer = RecordingObserver()
    demo2 = replace(demo, comparisons=1)
    run_session(
        settings_for(demo2, tmp_path / "s.mcap", ParticipantKind.INTERACTIVE), observer, keys
    )
    assert observer.notices[:2] == [
        "Key A: answers are taken in the Answer phase, after trial B (now: Trial A)",
        "Key S skips the familiarization walk only",
    ]


def test_a_key_right_after_r_is_not_lost(tmp_path: Path, demo: ProtocolSpec) -> None:
    """R then P in one poll: the comparison is repeated and the repeat starts paused."""
    keys = ScriptedKeys([(12.2, "r"), (12.2, "p"), (20.0, "p"), (32.5, "b")])
    observer = RecordingObserver()
    demo2 = replace(demo, comparisons=1)
    out = tmp_path / "s.mcap"
    run_session(settings_for(demo2, out, ParticipantKind.INTERACTIVE), observer, keys)
    data = read_session(out)
    assert of_type(data, Repeat) == [Repeat(1, Reason.KEY)]
    pause = next(e for e in data.events if e.kind == "pause")
    assert pause.data.phase is Phase.TRIAL_A and pause.data.comparison == 1  # type: ignore[union-attr]
    assert [r.answer for r in data.learning] == [Answer.B]


def test_keys_while_paused_are_answered(tmp_path: Path, demo: ProtocolSpec) -> None:
    keys = ScriptedKeys([(1.0, "p"), (2.0, "r"), (3.0, "p"), (14.5, "a")])
    observer = RecordingObserver()
    run_session(
        settings_for(
            replace(demo, comparisons=1), tmp_path / "s.mcap", ParticipantKind.INTERACTIVE
        ),
        observer,
        keys,
    )
    assert "Paused: key R not acted on; P continues, Q quits" in observer.notices


def test_abort_keeps_answers_and_resume_gives_the_same_result(
    tmp_path: Path, demo: ProtocolSpec
) -> None:
    answer_keys = ["a", "b", "b", "a"]
    full = run_session(
        settings_for(demo, tmp_path / "full.mcap", ParticipantKind.INTERACTIVE),
        keys=ScriptedKeys([(14 * k + 12.5, key) for k, key in enumerate(answer_keys)]),
    )
    first = tmp_path / "first.mcap"
    with pytest.raises(SessionAborted) as aborted:
        run_session(
            settings_for(demo, first, ParticipantKind.INTERACTIVE),
            keys=ScriptedKeys([(12.5, "a"), (26.5, "b"), (31.0, "q")]),
        )
    assert str(aborted.value) == (
        f"Stopped: aborted by the experimenter (Q). Assistance is off and {first} is closed "
        f"(2 of 4 comparisons answered). To continue: prefex session --resume {first} --out "
        f"{tmp_path / 'first-2.mcap'}"
    )
    partial = read_session(first)
    assert not partial.truncated and len(partial.learning) == 2
    assert of_type(partial, Abort) == [Abort("aborted by the experimenter (Q)")]
    end = partial.session_end()
    assert end is not None and end.completed is False
    second = tmp_path / "second.mcap"
    plan = prepare_resume(first, second, SessionOptions())
    assert plan.settings.participant.kind is ParticipantKind.INTERACTIVE
    assert plan.settings.subject == "T1" and plan.settings.fast
    resumed = run_session(plan.settings, keys=ScriptedKeys([(12.5, "b"), (26.5, "a")]), resume=plan)
    segment = read_session(second)
    assert segment.metadata.segment == SegmentRecord(
        1,
        str(first),
        2,
        partial.metadata.segment.session_id,
        plan.segment.previous_end_ns,
    )
    assert [r.comparison for r in segment.learning] == [3, 4]
    final_full = read_session(tmp_path / "full.mcap").learning[-1]
    final = segment.learning[-1]
    assert replace(final, compute_ms=0) == replace(final_full, compute_ms=0)
    assert resumed.preferred == full.preferred
    # the resumed segment's virtual time continues after the first segment's last record
    assert segment.metadata.origin_ns > (plan.segment.previous_end_ns or 0)


def test_resume_refuses_options_that_contradict_the_record(
    tmp_path: Path, demo: ProtocolSpec
) -> None:
    first = tmp_path / "first.mcap"
    with pytest.raises(SessionAborted):
        run_session(
            settings_for(demo, first, ParticipantKind.LINEAR),
            keys=ScriptedKeys([(20.0, "q")]),
        )
    cases = [
        (SessionOptions(subject="S9"), "--subject S9 contradicts the session's T1"),
        (
            SessionOptions(participant=ParticipantKind.POWER),
            "--participant sim:power contradicts the session's sim:linear",
        ),
        (SessionOptions(sim_seed=7), "--sim-seed 7 contradicts the session's 2"),
        (SessionOptions(seed=1), "--seed 1 contradicts the session's 5"),
    ]
    for options, start in cases:
        with pytest.raises(UsageError) as error:
            prepare_resume(first, tmp_path / "next.mcap", options)
        assert str(error.value) == (
            f"{start} (recorded in {first}); resume with --resume and --out only"
        )
    with pytest.raises(UsageError) as error:
        prepare_resume(first, tmp_path / "next.mcap", SessionOptions(fast=False))
    assert str(error.value) == (
        f"--real-time: the session ran on the virtual clock (--fast) (recorded in {first}); "
        "resume with --resume and --out only"
    )
    # the same values as recorded are fine
    plan = prepare_resume(first, tmp_path / "next.mcap", SessionOptions(subject="T1", seed=5))
    assert plan.settings.subject == "T1"


def test_perturbed_torque_never_exceeds_the_limit() -> None:
    import numpy as np

    from prefex_cli.profiles import TorqueProfile
    from prefex_cli.protocol import SignRule, ValidationSpec
    from prefex_cli.session.validation import plan_validation

    preferred = TorqueProfile((7.5, 12.0, 15.0, 7.9, 60.0, 15.0), id=3)
    spec = ValidationSpec(groups=("peak_torques",), signs=SignRule.PLUS)
    (trial,) = plan_validation(preferred, spec, np.random.default_rng(0), torque_limit_nm=9.0)
    assert trial.perturbed["extension_peak_torque"] == 9.0
    assert trial.perturbed["flexion_peak_torque"] == 9.0
    assert trial.perturbed.id == 2000


def test_a_session_resumed_twice_replays_every_answer(tmp_path: Path, demo: ProtocolSpec) -> None:
    answers = ["a", "b", "b", "a"]
    full = run_session(
        settings_for(demo, tmp_path / "full.mcap", ParticipantKind.INTERACTIVE),
        keys=ScriptedKeys([(14 * k + 12.5, key) for k, key in enumerate(answers)]),
    )
    first, second, third = (tmp_path / f"{n}.mcap" for n in ("first", "second", "third"))
    with pytest.raises(SessionAborted):
        run_session(
            settings_for(demo, first, ParticipantKind.INTERACTIVE),
            keys=ScriptedKeys([(12.5, "a"), (20.0, "q")]),
        )
    plan = prepare_resume(first, second, SessionOptions())
    with pytest.raises(SessionAborted):
        run_session(plan.settings, keys=ScriptedKeys([(12.5, "b"), (20.0, "q")]), resume=plan)
    plan = prepare_resume(first, third, SessionOptions())  # given the first segment
    assert [r.comparison for r in plan.chain.learning] == [1, 2]
    assert plan.chain.paths == (str(first), str(second))
    resumed = run_session(plan.settings, keys=ScriptedKeys([(12.5, "b"), (26.5, "a")]), resume=plan)
    assert read_session(third).metadata.segment.index == 2
    assert resumed.preferred == full.preferred
    final = read_session(third).learning[-1]
    assert final.p_best == read_session(tmp_path / "full.mcap").learning[-1].p_best


def test_validate_refuses_an_unfinished_session_unless_allowed(
    tmp_path: Path, demo: ProtocolSpec
) -> None:
    first = tmp_path / "first.mcap"
    with pytest.raises(SessionAborted):
        run_session(settings_for(demo, first), keys=ScriptedKeys([(20.0, "q")]))
    chain = read_chain(first)
    assert len(chain.learning) == 1
    with pytest.raises(SessionFileError) as error:
        run_validation(settings_for(demo, tmp_path / "v.mcap"), chain)
    assert str(error.value) == (
        f"{first}: the session is not finished (1 of 4 comparisons answered); finish it with "
        f"`prefex session --resume {first} --out NEW.mcap`, or pass --allow-incomplete to "
        "validate what was learned so far"
    )
    assert not (tmp_path / "v.mcap").exists()
    run_validation(settings_for(demo, tmp_path / "v.mcap"), chain, allow_incomplete=True)
    source = read_session(tmp_path / "v.mcap").metadata.validation
    assert source is not None and source.incomplete_allowed and source.answered == 1


def test_validation_of_any_segment_validates_the_finished_session(
    tmp_path: Path, demo: ProtocolSpec
) -> None:
    first, second = tmp_path / "s.mcap", tmp_path / "s-2.mcap"
    with pytest.raises(SessionAborted):
        run_session(settings_for(demo, first), keys=ScriptedKeys([(30.0, "q")]))
    plan = prepare_resume(first, second, SessionOptions())
    outcome = run_session(plan.settings, resume=plan)
    for given in (first, second):
        chain = read_chain(given)
        assert chain.paths == (str(first), str(second)) and chain.complete
        final = chain.final
        assert final is not None and final.preferred_id == outcome.preferred.id
    end = read_session(second).session_end()
    assert isinstance(end, SessionEnd) and end.preferred_id == outcome.preferred.id


def test_subjects_without_a_sim_seed_walk_differently(tmp_path: Path, demo: ProtocolSpec) -> None:
    """The walker's seed defaults to one derived from the subject (CRC-32 modulo 100,000:
    S1 70,834, S2 34,600, S7 37,639) and is recorded; --sim-seed still sets it."""
    ratios, hips = {}, {}
    for subject, seed in (("S1", 70_834), ("S2", 34_600), ("S7", 37_639)):
        out = tmp_path / f"{subject}.mcap"
        options = SessionOptions(subject=subject, participant=ParticipantKind.LINEAR, fast=True)
        settings = options.new_session(demo, out, overwrite=False)
        assert settings.exo.walker_seed == seed and settings.participant.seed == 0
        run_session(settings)
        data = read_session(out)
        assert data.metadata.seeds.walker == seed
        walker = WalkerParams.random(np.random.default_rng([seed, 7]))
        ratios[subject] = walker.stance_swing_ratio
        hips[subject] = data.telemetry.hip_angle_deg[:5000, 0]
    assert len(set(ratios.values())) == 3, ratios  # S1 1.335, S2 1.267, S7 1.668 (seed 0: 1.035)
    assert not np.allclose(hips["S1"], hips["S2"]) and not np.allclose(hips["S2"], hips["S7"])
    given = SessionOptions(subject="S1", sim_seed=4).new_session(demo, tmp_path / "g", False)
    assert given.exo.walker_seed == given.participant.seed == 4


def test_a_fast_validation_is_placed_after_the_session_it_validates(
    tmp_path: Path, demo: ProtocolSpec
) -> None:
    """On the virtual clock the session's minutes pass in seconds: its validation's log times
    start after the session's last one, so the two do not interleave when opened together."""
    session = tmp_path / "s.mcap"
    run_session(settings_for(demo, session))
    chain = read_chain(session)
    run_validation(settings_for(demo, tmp_path / "v.mcap"), chain)
    data = read_session(tmp_path / "v.mcap")
    last = chain.last_log_time_ns
    assert last is not None and last - chain.metadata.origin_ns > 50e9  # 4 comparisons of 14 s
    assert data.metadata.origin_ns >= last + 1_000_000
    first = min(e.time_ns for e in data.events)
    assert first >= data.metadata.origin_ns > last
    assert int(data.telemetry_log_time_ns[0]) > last
