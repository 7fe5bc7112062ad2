"""Study scripts: a study day from one YAML file, and exact errors for bad scripts."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.errors import ProtocolError
from prefex_cli.log.reader import read_session
from prefex_cli.records.events import Phase, PhaseEnd, PhaseStart
from prefex_cli.session.script import StepKind, load_script
from tests.support.study_day import prefex

runner = CliRunner()
REPO = Path(__file__).resolve().parents[2]


def script(tmp_path: Path, steps: str, extra: str = "") -> Path:
    path = tmp_path / "day.yaml"
    path.write_text(
        f"protocol: {REPO / 'protocols' / 'demo.yaml'}\nsubject: D1\n"
        f"out_dir: {tmp_path / 'out'}\nparticipant: sim:linear\nfast: true\n"
        f"sim: {{seed: 3, beta: 5.0}}\n{extra}steps:\n{steps}"
    )
    return path


def test_a_study_day_runs_in_order(tmp_path: Path) -> None:
    path = script(
        tmp_path, "  - familiarize\n  - session\n  - rest: {duration_s: 60}\n  - validate\n"
    )
    result = runner.invoke(app, ["run", str(path)])
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    out = tmp_path / "out"
    assert lines[0] == (
        "[1/4] familiarize: 20 s on the fixed profile at the start of step 2, the session "
        "(S skips it)"
    )
    assert lines[1] == f"[2/4] session: into {out / 'D1-session.mcap'}"
    assert lines[2].startswith("[2/4] session done: 4 comparisons; preferred #")
    assert lines[3:5] == ["[3/4] rest: 60 s, assistance off", "[3/4] rest done: rested"]
    assert lines[6].startswith("[4/4] validate done: profile #")
    session = read_session(tmp_path / "out" / "D1-session.mcap")
    phases = [e.data.phase for e in session.events if isinstance(e.data, PhaseStart)]
    assert phases[0] is Phase.FAMILIARIZATION
    familiar = [
        e
        for e in session.events
        if isinstance(e.data, PhaseStart | PhaseEnd) and e.data.phase is Phase.FAMILIARIZATION
    ]
    assert (familiar[1].time_ns - familiar[0].time_ns) / 1e9 == pytest.approx(20.0)
    validation = read_session(tmp_path / "out" / "D1-validation.mcap")
    assert validation.metadata.validation is not None
    assert validation.metadata.validation.source_session == str(
        tmp_path / "out" / "D1-session.mcap"
    )


def test_the_paper_day_script_loads() -> None:
    day = load_script(REPO / "protocols" / "ramella2024-day.yaml")
    assert [s.kind for s in day.steps] == [
        StepKind.FAMILIARIZE,
        StepKind.SESSION,
        StepKind.REST,
        StepKind.VALIDATE,
        StepKind.ANALYZE,
    ]
    assert day.protocol.name == "ramella2024" and day.steps[2].duration_s == 300


@pytest.mark.parametrize(
    ("steps", "message"),
    [
        (
            "  - dance\n",
            "steps[0]: expected one of familiarize, session, rest, validate, analyze, got 'dance'",
        ),
        (
            "  - rest: {duration_s: -1}\n",
            "steps[0].rest.duration_s: expected a positive number, got -1",
        ),
        ("  - rest: {}\n", "steps[0].rest.duration_s: missing required key"),
        (
            "  - familiarize\n  - validate\n",
            "steps[0]: expected familiarize to come right before a session step, got 'familiarize'",
        ),
        (
            "  - session: {speed: 3}\n",
            "steps[0].session.speed: unknown key (known keys here: none)",
        ),
        ("  []\n", "steps: expected a non-empty list of steps, got a list"),
    ],
)
def test_bad_scripts(tmp_path: Path, steps: str, message: str) -> None:
    path = script(tmp_path, steps)
    with pytest.raises(ProtocolError) as caught:
        load_script(path)
    assert str(caught.value) == f"{path}: {message}"


def test_out_dir_replaces_the_scripts_folder(tmp_path: Path) -> None:
    path = script(tmp_path, "  - session\n")
    elsewhere = tmp_path / "elsewhere"
    result = runner.invoke(app, ["run", str(path), "--out-dir", str(elsewhere)])
    assert result.exit_code == 0, result.output
    assert (elsewhere / "D1-session.mcap").exists() and not (tmp_path / "out").exists()


def test_a_stopped_day_continues_where_it_stopped(tmp_path: Path) -> None:
    """Killed in its session, the day is continued with --continue: the session resumed into
    its next segment, then the validation, and the analysis of both."""
    report = tmp_path / "report"
    path = script(tmp_path, f"  - session\n  - validate\n  - analyze: {{out: {report}}}\n")
    first = prefex("run", path, failpoint="mid:trial_b:2")
    assert first.killed
    again = prefex("run", path, "--continue")
    assert again.returncode == 0, again.stderr
    out = tmp_path / "out"
    lines = again.stdout.splitlines()
    assert lines[0] == (
        f"[1/3] session: continuing {out / 'D1-session.mcap'} into {out / 'D1-session-2.mcap'}"
    )
    assert lines[1].startswith("[1/3] session done: 4 comparisons")
    assert lines[1].endswith(str(out / "D1-session-2.mcap"))
    assert lines[3].startswith("[2/3] validate done: profile #")
    assert lines[-2] == f"[3/3] analyze done: 1 subject(s); {report / 'report.html'}"
    finished = prefex("run", path, "--continue")
    assert finished.returncode == 0, finished.stderr
    assert finished.stdout.splitlines()[1] == (
        f"[1/3] session done: already done ({out / 'D1-session.mcap'}, {out / 'D1-session-2.mcap'})"
    )


def test_q_in_a_script_says_how_to_continue_the_day(tmp_path: Path) -> None:
    path = script(tmp_path, "  - session\n", extra="fast: false\n").read_text()
    day = tmp_path / "day.yaml"
    day.write_text(path.replace("fast: true\n", ""))
    stopped = prefex("run", day, failpoint="mid:trial_a:1=term")
    assert stopped.returncode == 1
    assert stopped.stderr.startswith("Stopped: interrupted (SIGTERM). Assistance is off")
    assert stopped.stderr.rstrip().endswith(f"To continue the day: prefex run {day} --continue")


def test_a_continued_day_does_not_rest_again_after_it_went_past_the_rest(tmp_path: Path) -> None:
    """Killed in its validation (comparison 1 of the validation: the second trial B of
    comparison 1 that day), the day is continued: the session and the rest are not done again,
    and the validation's line names the file it writes."""
    path = script(
        tmp_path, "  - familiarize\n  - session\n  - rest: {duration_s: 300}\n  - validate\n"
    )
    first = prefex("run", path, failpoint="mid:trial_b:1@2")
    assert first.killed
    out = tmp_path / "out"
    again = prefex("run", path, "--continue")
    assert again.returncode == 0, again.stderr
    lines = again.stdout.splitlines()
    assert lines[:6] == [
        "[1/4] familiarize: skipped: the session it opens has already started",
        "[2/4] session: already done",
        f"[2/4] session done: already done ({out / 'D1-session.mcap'})",
        "[3/4] rest: 300 s: already done",
        "[3/4] rest done: skipped (the day went on past it)",
        f"[4/4] validate: {out / 'D1-validation.mcap'} did not finish: walked again into "
        f"{out / 'D1-validation-2.mcap'}",
    ]
    assert lines[6].startswith("[4/4] validate done: profile #")
    assert lines[6].endswith(str(out / "D1-validation-2.mcap"))


def test_a_day_stopped_before_its_rest_rests_on_continue(tmp_path: Path) -> None:
    path = script(tmp_path, "  - session\n  - rest: {duration_s: 300}\n  - validate\n")
    assert prefex("run", path, failpoint="mid:trial_b:2").killed
    again = prefex("run", path, "--continue")
    assert again.returncode == 0, again.stderr
    assert again.stdout.splitlines()[2:4] == [
        "[2/3] rest: 300 s, assistance off",
        "[2/3] rest done: rested",
    ]


def test_out_dir_takes_the_report_too(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A relative analyze out goes under --out-dir, as the files do (it went to the working
    directory's report/D1)."""
    path = script(tmp_path, "  - session\n  - validate\n  - analyze: {out: report/D1}\n")
    monkeypatch.chdir(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    result = runner.invoke(app, ["run", str(path), "--out-dir", str(elsewhere)])
    assert result.exit_code == 0, result.output
    report = elsewhere / "report" / "D1"
    assert result.stdout.splitlines()[-2] == (
        f"[3/3] analyze done: 1 subject(s); {report / 'report.html'}"
    )
    assert (report / "report.html").exists() and not (tmp_path / "report").exists()


def test_a_day_run_again_without_continue_says_how_to_continue(tmp_path: Path) -> None:
    path = script(tmp_path, "  - session\n")
    assert runner.invoke(app, ["run", str(path)]).exit_code == 0
    again = runner.invoke(app, ["run", str(path)])
    assert again.exit_code == 1
    session = tmp_path / "out" / "D1-session.mcap"
    assert again.stderr == (
        f"Error: {session} already exists: this day was run before. To carry on where it "
        f"stopped (finished steps skipped): prefex run {path} --continue; to run it again from "
        "the start, give another --out-dir or move its files away\n"
    )
