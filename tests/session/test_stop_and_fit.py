"""The learner's stopping rule and fit check in a whole session: honoured by the runner, shown on
the screen, written to the file, named by inspect, refused by resume, carried into the report."""

from __future__ import annotations

import html
import json
from pathlib import Path

from rich.console import Console

from prefex_cli.cli.live_display import learning_table
from prefex_cli.log.reader import read_session
from prefex_cli.records.events import SessionEnd
from prefex_cli.session.frontend import LearningShown
from tests.support.study_day import prefex

#: Stops once P(best) of the preferred profile reaches 0.2, after 3 comparisons at least and 8
#: at most (a batch of 10: P(best) 0.2 comes after a few answers).
STOPPING = """
name: stopping
batch: {size: 10}
comparisons: 6
familiarization: {duration_s: 30.0}
learning:
  prior_samples: 4000
  stop: {p_best: 0.2, min_comparisons: 3, max_comparisons: 8}
"""


def test_the_stopping_rule_ends_the_session_and_every_view_says_why(tmp_path: Path) -> None:
    protocol = tmp_path / "stopping.yaml"
    protocol.write_text(STOPPING)
    out = tmp_path / "s.mcap"
    run = prefex(
        "session",
        "-p",
        protocol,
        "--fast",
        "--participant",
        "sim:linear",
        "--sim-seed",
        "4",
        "--seed",
        "9",
        "-o",
        out,
    )
    assert run.returncode == 0, run.stderr
    data = read_session(out, telemetry=False)
    walked = len(data.learning)
    last = data.learning[-1]
    assert 3 <= walked < 8 and last.stop is not None and last.stop.stop
    assert last.stop.reason.startswith("P(best) of the preferred profile ")
    assert last.next_pair is None  # no pair chosen after the last answer
    assert all(r.stop is not None and not r.stop.stop for r in data.learning[:-1])
    end = data.session_end()
    assert isinstance(end, SessionEnd) and end.stop_reason == last.stop.reason
    assert f"{walked} comparisons answered (stopped early: {last.stop.reason})." in run.stdout

    inspected = prefex("inspect", out)
    assert f"Comparisons: {walked} of 8 answered in this file" in inspected.stdout
    assert f"the stopping rule ended the session: {last.stop.reason}" in inspected.stdout
    resumed = prefex("session", "--resume", out, "--out", tmp_path / "s-2.mcap")
    assert resumed.stderr == (
        f"Error: {out}: is complete (the stopping rule ended it after {walked} comparisons: "
        f"{last.stop.reason}); nothing to resume\n"
    )
    report = tmp_path / "report"
    analyzed = prefex("analyze", out, "--out", report)
    assert analyzed.returncode == 0, analyzed.stderr
    subject = json.loads((report / "summary.json").read_text())["subjects"]["S1"]
    assert subject["stop_reason"] == last.stop.reason and subject["misfit"] is None
    assert (
        html.escape(
            f"The stopping rule ended the session after {walked} comparison(s): {last.stop.reason}."
        )
        in (report / "report.html").read_text()
    )


#: Twenty comparisons with the linear model alone for a nearly noiseless ideal-point participant:
#: with these seeds the fit check flags the answers (an ideal-point preference explains them
#: better). A change to the learner may need other seeds; the assertions below hold for any.
MISFIT = """
name: misfit
comparisons: 20
familiarization: {duration_s: 30.0}
learning: {model: linear}
"""


def test_answers_that_do_not_fit_are_flagged_on_screen_in_the_file_and_the_report(
    tmp_path: Path,
) -> None:
    protocol = tmp_path / "misfit.yaml"
    protocol.write_text(MISFIT)
    out = tmp_path / "m.mcap"
    run = prefex(
        "session",
        "-p",
        protocol,
        "--fast",
        "--participant",
        "sim:ideal",
        "--sim-beta",
        "30",
        "--sim-seed",
        "2",
        "--seed",
        "1",
        "-o",
        out,
    )
    assert run.returncode == 0, run.stderr
    last = read_session(out, telemetry=False).learning[-1]
    assert last.model == "linear" and last.fit is not None and last.fit.misfit
    assert last.fit.message.startswith("the answers are not consistent with a linear preference")
    assert f"Warning: {last.fit.message}" in run.stdout
    assert f"Warning:     {last.fit.message}" in prefex("inspect", out).stdout
    report = tmp_path / "report"
    assert prefex("analyze", out, "--out", report).returncode == 0
    subject = json.loads((report / "summary.json").read_text())["subjects"]["S1"]
    assert subject["misfit"] == last.fit.message and subject["learning_model"] == "linear"
    assert (
        html.escape(f"The learner warned: {last.fit.message}.")
        in (report / "report.html").read_text()
    )


def test_the_live_panel_shows_the_warning_and_the_stop() -> None:
    shown = LearningShown(
        comparison=5,
        weights={f"w{i}": 0.1 * i for i in range(6)},
        top=[(3, 0.4), (1, 0.2)],
        preferred_id=3,
        p_best_preferred=0.4,
        model="average",
        misfit="the answers are not consistent with a linear preference; P(best) is unreliable",
        stop_reason="P(best) of the preferred profile 0.40 >= 0.4",
    )
    console = Console(width=200, record=True)
    console.print(learning_table(shown))
    text = " ".join(console.export_text().split())  # the lines wrap at the width
    assert "preferred #3 (lowest expected regret, its P(best) 40%)" in text
    assert "Warning: the answers are not consistent with a linear preference" in text
    assert "Stopping here: P(best) of the preferred profile 0.40 >= 0.4" in text
