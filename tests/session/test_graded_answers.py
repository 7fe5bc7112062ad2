"""Graded answers in a session (``learning.answers: graded``): the keys 1 to 5 on the virtual
clock, the grades in the file, the learner fed the grades, a resume replaying them, the keys
line and the refusals; and the no-preference notice on the screen, in the file, in ``prefex
inspect`` and in the report, for a scripted coin flipper."""

from __future__ import annotations

import csv
import html
import io
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import orjson
import pytest
from rich.console import Console

from prefex_cli.analysis.pipeline import analyze_paths
from prefex_cli.answers import Answer, answer_of_grade
from prefex_cli.batch import Batch
from prefex_cli.cli.live_display import LiveDisplay, keys_line, learning_table
from prefex_cli.errors import RecordError, SessionAborted
from prefex_cli.learning.fit import NO_PREFERENCE_MESSAGE
from prefex_cli.learning.graded import draw_grade
from prefex_cli.log.chain import read_chain
from prefex_cli.log.channels import EVENTS_TOPIC, LEARNING_TOPIC
from prefex_cli.log.inspect import inspect_file, inspection_lines
from prefex_cli.log.reader import read_session
from prefex_cli.log.scan import scan_file
from prefex_cli.protocol import ProtocolSpec, load_protocol
from prefex_cli.records.events import AnswerChanged, AnswerTaken, EventData, Phase
from prefex_cli.records.session import LearningRecord, SessionData
from prefex_cli.session.comparison import GRADED_ANSWER_PROMPT, LATE_ANSWER_PROMPT
from prefex_cli.session.frontend import PhaseInfo, RecordingObserver, ScriptedKeys
from prefex_cli.session.jobs import learner_for, run_session, run_validation
from prefex_cli.session.options import SessionOptions
from prefex_cli.session.parts import hidden_preference
from prefex_cli.session.phases import refusal
from prefex_cli.session.resume import prepare_resume
from prefex_cli.session.session_settings import ParticipantKind
from tests.support.schema_check import schema_errors

from .conftest import settings_for

#: The demo protocol's timing (an answer window from 14 k + 12 s to 14 k + 14 s for
#: comparison k + 1), graded answers, a smaller belief so that the test is quick.
GRADED = """
name: graded
batch: {size: 12}
comparisons: 4
timing: {trial_s: 5.0, gap_s: 2.0, answer_s: 2.0}
familiarization: {duration_s: 20.0}
validation: {groups: [peak_torques], repeats: 1}
learning:
  prior_samples: 4000
  answers: graded
"""
KEYS_WORDS = "1 A clearly, 2 A slightly, 3 about equal, 4 B slightly, 5 B clearly"


@pytest.fixture
def graded(tmp_path: Path) -> ProtocolSpec:
    path = tmp_path / "graded.yaml"
    path.write_text(GRADED)
    return load_protocol(path)


def of_type(data: SessionData, kind: type) -> list[EventData]:
    return [e.data for e in data.events if isinstance(e.data, kind)]  # type: ignore[misc]


def answers_taken(data: SessionData) -> list[AnswerTaken]:
    return [e.data for e in data.events if isinstance(e.data, AnswerTaken)]


def answer_at(k: int, key: str, into_s: float = 0.5) -> tuple[float, str]:
    """Key ``key`` ``into_s`` into the answer window of comparison ``k`` (1-based)."""
    return (14.0 * (k - 1) + 12.0 + into_s, key)


def test_a_graded_session_takes_the_keys_records_the_grades_and_learns_from_them(
    tmp_path: Path, graded: ProtocolSpec
) -> None:
    keys = ScriptedKeys(
        [
            (5.0, "1"),  # during trial A: refused
            answer_at(1, "a", 0.5),  # a binary key: refused, naming the graded ones
            answer_at(1, "x", 0.6),  # no key at all
            answer_at(1, "1", 0.7),  # A clearly ...
            answer_at(1, "2", 1.0),  # ... changed to A slightly (a change of grade alone)
            answer_at(2, "3"),  # about equal
            answer_at(3, "5"),  # B clearly
            answer_at(4, "4", 3.0),  # late (the window ended at 14 * 3 + 14 s): B slightly ...
            answer_at(4, "5", 4.0),  # ... changed within the 2 s grace to B clearly
        ]
    )
    observer = RecordingObserver()
    out = tmp_path / "g.mcap"
    outcome = run_session(settings_for(graded, out, ParticipantKind.INTERACTIVE), observer, keys)
    data = read_session(out, telemetry=False)

    # the file: the learning records and the answer events carry the grade beside its sign
    assert [r.grade for r in data.learning] == [1, 0, -2, -2]
    assert [r.answer for r in data.learning] == [Answer.A, Answer.EQUAL, Answer.B, Answer.B]
    assert [a.grade for a in outcome.answers] == [1, 0, -2, -2]
    assert [a.grade for a in data.answers()] == [1, 0, -2, -2]
    pairs = [r.pair for r in data.learning]
    assert [(t.answer, t.grade) for t in answers_taken(data)] == [
        (Answer.A, 2),
        (Answer.EQUAL, 0),
        (Answer.B, -2),
        (Answer.B, -1),
    ]
    assert of_type(data, AnswerChanged) == [
        AnswerChanged(1, Answer.A, Answer.A, pairs[0][0], 1, 2),
        AnswerChanged(4, Answer.B, Answer.B, pairs[3][1], -2, -1),
    ]

    # every answer and learning message validates against the schema the file carries, and a
    # record without the grade (a binary one, an older file's) reads as binary
    scan = scan_file(out)
    for channel in scan.channels.values():
        if channel.topic in (EVENTS_TOPIC, LEARNING_TOPIC):
            schema = json.loads(scan.schemas[channel.schema_id].data)
            messages = [orjson.loads(payload) for _, payload in scan.messages[channel.topic]]
            assert [e for m in messages for e in schema_errors(m, schema)] == []
            assert any("grade" in (m["data"] if "kind" in m else m) for m in messages)
    document = data.learning[0].to_json()
    assert document["grade"] == 1
    del document["grade"]
    assert LearningRecord.from_json(document).grade is None

    # the screen: the answer as taken, "changed from" for grades, the prompt, the refusals
    assert [(a.answer, a.changed_from) for a in observer.answers] == [
        ("A (clearly)", None),
        ("A (slightly)", "A (clearly)"),
        ("about equal", None),
        ("B (clearly)", None),
        ("B (slightly)", None),
        ("B (clearly)", "B (slightly)"),
    ]
    asked = f"Ask the participant: A or B, and how clearly? Keys {KEYS_WORDS}"
    assert asked == GRADED_ANSWER_PROMPT
    assert observer.prompts.count(GRADED_ANSWER_PROMPT) == 4
    assert LATE_ANSWER_PROMPT in observer.prompts
    assert observer.notices[:3] == [
        "Key '1': answers are taken in the Answer phase, after trial B (now: Trial A)",
        f"Key A: this session takes graded answers, keys {KEYS_WORDS}",
        f"Key X does nothing; keys: {KEYS_WORDS}, R (repeat), P (pause), Q (stop)",
    ]
    assert all(p.graded for p in observer.phases)

    # the learner: the same grades fed to it directly give the same records ...
    batch = Batch.recorded(data.metadata.batch, data.metadata.seeds.batch or 0)
    direct = learner_for(graded, batch, data.metadata.seeds.learner or 0)
    binary = learner_for(graded, batch, data.metadata.seeds.learner or 0)
    moved = 0.0
    for record in data.learning:
        assert direct.next_query() == record.pair
        direct.record(record.pair[0], record.pair[1], None, grade=record.grade)
        assert direct.result().p_best == pytest.approx(record.p_best, abs=1e-9)
        assert direct.result().preferred_id == record.preferred_id
        binary.next_query()  # ... and the grades count: their signs alone learn otherwise
        binary.record(record.pair[0], record.pair[1], record.answer)
        moved = max(
            moved, float(np.max(np.abs(np.subtract(binary.result().p_best, record.p_best))))
        )
    assert moved > 1e-3
    assert outcome.preferred.id == data.learning[-1].preferred_id

    # prefex inspect writes the grades
    lines = inspection_lines(inspect_file(out))
    (a, b), (c, d) = pairs[0], pairs[1]
    assert f"    1. {a} vs {b}: A (slightly) (profile {a})" in lines
    assert f"    2. {c} vs {d}: about equal" in lines

    # the report: the grades in the comparisons table and in summary.json
    report = tmp_path / "report"
    analyze_paths([out], report, workers=1)
    subject = json.loads((report / "summary.json").read_text())["subjects"]["T1"]
    assert [(c["answer"], c["grade"]) for c in subject["comparisons"]] == [
        ("A", 1),
        ("equal", 0),
        ("B", -2),
        ("B", -2),
    ]
    page = (report / "report.html").read_text()
    assert all(f"<td>{words}</td>" in page for words in ("A (slightly)", "B (clearly)"))
    with (report / "tables" / "comparisons.csv").open(newline="") as table:
        assert [row["grade"] for row in csv.DictReader(table)] == ["1", "0", "-2", "-2"]


def test_a_resumed_graded_session_replays_the_grades(tmp_path: Path, graded: ProtocolSpec) -> None:
    grades = ["1", "4", "5", "2"]
    full = run_session(
        settings_for(graded, tmp_path / "full.mcap", ParticipantKind.INTERACTIVE),
        keys=ScriptedKeys([answer_at(k, key) for k, key in enumerate(grades, start=1)]),
    )
    first = tmp_path / "first.mcap"
    with pytest.raises(SessionAborted):  # interrupted during comparison 3 (Q)
        run_session(
            settings_for(graded, first, ParticipantKind.INTERACTIVE),
            keys=ScriptedKeys([answer_at(1, "1"), answer_at(2, "4"), (31.0, "q")]),
        )
    assert [r.grade for r in read_session(first, telemetry=False).learning] == [2, -1]
    second = tmp_path / "second.mcap"
    plan = prepare_resume(first, second, SessionOptions())
    assert [a.grade for a in plan.chain.answers()] == [2, -1]
    resumed = run_session(
        plan.settings,
        keys=ScriptedKeys([answer_at(1, "5"), answer_at(2, "2")]),  # the segment's clock
        resume=plan,
    )
    segment = read_session(second, telemetry=False)
    assert [(r.comparison, r.grade) for r in segment.learning] == [(3, -2), (4, 1)]
    final_full = read_session(tmp_path / "full.mcap", telemetry=False).learning[-1]
    assert replace(segment.learning[-1], compute_ms=0) == replace(final_full, compute_ms=0)
    assert [a.grade for a in read_chain(second).answers()] == [2, -1, -2, 1]
    assert resumed.preferred == full.preferred


def test_a_simulated_participant_grades_as_prefex_simulate_does(
    tmp_path: Path, graded: ProtocolSpec
) -> None:
    """sim:linear in a graded session: each grade is graded.draw_grade(z, u) of the person's
    latent preference z = beta (u_A - u_B) and the comparison's own uniform draw."""
    out = tmp_path / "sim.mcap"
    settings = settings_for(graded, out)  # sim:linear, beta 5
    run_session(settings)
    data = read_session(out, telemetry=False)
    batch = Batch.recorded(data.metadata.batch, data.metadata.seeds.batch or 0)
    hidden = hidden_preference(settings.participant, graded)
    w = np.asarray(hidden["weights"])
    expected = []
    for record in data.learning:
        a, b = (batch.profiles[i] for i in record.pair)
        z = 5.0 * float(
            w @ graded.features.scale(a.vector()) - w @ graded.features.scale(b.vector())
        )
        seed = np.random.SeedSequence([settings.participant.seed, record.comparison, 0])
        answers = np.random.SeedSequence(int(seed.generate_state(1)[0])).spawn(2)[1]
        expected.append(draw_grade(z, float(np.random.default_rng(answers).random())))
    assert [r.grade for r in data.learning] == expected
    assert all(r.answer == answer_of_grade(g) for r, g in zip(data.learning, expected, strict=True))


def test_the_validation_round_of_a_graded_session_stays_binary(
    tmp_path: Path, graded: ProtocolSpec
) -> None:
    session = tmp_path / "s.mcap"
    run_session(
        settings_for(graded, session, ParticipantKind.INTERACTIVE),
        keys=ScriptedKeys([answer_at(k, "1") for k in range(1, 5)]),
    )
    observer = RecordingObserver()
    validation = tmp_path / "v.mcap"
    run_validation(
        settings_for(graded, validation, ParticipantKind.INTERACTIVE),
        read_chain(session),
        observer,
        ScriptedKeys([answer_at(1, "1", 0.5), answer_at(1, "a", 0.7)]),
    )
    assert observer.notices[0] == (
        "Key '1' does nothing; keys: A, B, = (about equal), R (repeat), P (pause), Q (stop)"
    )
    taken = answers_taken(read_session(validation, telemetry=False))
    assert [(t.answer, t.grade) for t in taken] == [(Answer.A, None)]


def test_the_keys_line_and_the_refusals_name_the_graded_keys() -> None:
    answer = PhaseInfo(Phase.ANSWER, "Comparison 1 of 4", 1, 4, "off", 0.0, 2.0, graded=True)
    assert keys_line(answer, False) == (
        "Keys: 1 A clearly, 2 A slightly, 3 about equal, 4 B slightly, 5 B clearly, "
        "R repeat, P pause, Q stop"
    )
    assert keys_line(replace(answer, graded=False), False) == (
        "Keys: A, B, = (about equal), R repeat, P pause, Q stop"
    )
    assert refusal("=", answer) == f"Key '=': this session takes graded answers, keys {KEYS_WORDS}"
    assert refusal("9", answer) == (
        f"Key '9' does nothing; keys: {KEYS_WORDS}, R (repeat), P (pause), Q (stop)"
    )
    trial = replace(answer, phase=Phase.TRIAL_B)
    assert refusal("5", trial) == (
        "Key '5': answers are taken in the Answer phase, after trial B (now: Trial B)"
    )


#: A coin flipper's protocol with the no-preference component and the predictive check on
#: (the recommended settings, docs/learner-checks.md).
COIN = """
name: coin
batch: {size: 12}
comparisons: 12
timing: {trial_s: 5.0, gap_s: 2.0, answer_s: 2.0}
familiarization: {duration_s: 20.0}
learning:
  prior_samples: 4000
  no_preference: 0.5
  predictive_z: 2
"""
#: The coin's seed: with it the random answers are flagged from comparison 5 on (a change to
#: the learner may need another seed; the assertions hold for any seed that flags the last).
COIN_SEED = 2


def test_a_coin_flipper_is_told_on_the_screen_in_the_file_inspect_and_the_report(
    tmp_path: Path,
) -> None:
    path = tmp_path / "coin.yaml"
    path.write_text(COIN)
    protocol = load_protocol(path)
    coin = np.random.default_rng(COIN_SEED)
    keys = ScriptedKeys([answer_at(k, str(coin.choice(["a", "b"]))) for k in range(1, 13)])
    console = Console(file=io.StringIO(), width=108, color_system=None)
    display = LiveDisplay(console, "T1")
    out = tmp_path / "coin.mcap"
    with display:
        run_session(settings_for(protocol, out, ParticipantKind.INTERACTIVE), display, keys)

    # the file: every record's fit check, the last one flagged with its P(no preference)
    learning = read_session(out, telemetry=False).learning
    fit = learning[-1].fit
    assert fit is not None and fit.misfit and fit.no_preference is not None
    assert fit.message.startswith(
        f"{NO_PREFERENCE_MESSAGE} (P(no preference) {fit.no_preference:.2f}, Bayes factor "
    )
    assert fit.message.endswith("); P(best) is near chance")
    assert (learning[-1].p_best_preferred or 1.0) < 0.25
    assert [r.fit.misfit for r in learning if r.fit is not None][4:] == [True] * 8

    # the screen: the live panel's learning lines after the last answer
    assert display.learning is not None and display.learning.misfit == fit.message
    with console.capture() as capture:
        console.print(display.render())
    assert f"Warning: {fit.message}" in " ".join(capture.get().replace("│", " ").split())
    panel = Console(width=300, record=True)
    panel.print(learning_table(display.learning))
    assert f"Warning: {fit.message}" in panel.export_text()

    # prefex inspect, and the report per subject
    assert f"Warning:     {fit.message}" in inspection_lines(inspect_file(out))
    report = tmp_path / "report"
    analyze_paths([out], report, workers=1)
    subject = json.loads((report / "summary.json").read_text())["subjects"]["T1"]
    assert subject["misfit"] == fit.message
    assert (
        html.escape(f"The learner warned: {fit.message}.") in (report / "report.html").read_text()
    )


def test_a_file_with_a_grade_out_of_range_is_refused_naming_the_field(
    tmp_path: Path, graded: ProtocolSpec
) -> None:
    out = tmp_path / "g.mcap"
    run_session(
        settings_for(graded, out, ParticipantKind.INTERACTIVE),
        keys=ScriptedKeys([answer_at(k, "1") for k in range(1, 5)]),
    )
    document = read_session(out, telemetry=False).learning[0].to_json()
    with pytest.raises(RecordError) as refused:
        LearningRecord.from_json({**document, "grade": 3}, "learning message 0")
    assert str(refused.value) == (
        "learning message 0.grade: expected a grade of 2, 1, 0, -1 or -2, got 3"
    )
