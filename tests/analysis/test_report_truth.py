"""The report says what its data are and claims nothing they cannot support: simulated data on
its first screen and in the captions, axes that do not magnify noise, loops that do not hide
each other, the Methods text of the computation, Fig. 2C."""

from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from prefex_cli.analysis.kinematics import SynergyCurve, synergy_spread_deg
from prefex_cli.analysis.pipeline import analyze_paths
from prefex_cli.analysis.render.captions import describe_test
from prefex_cli.analysis.render.kinematic_figures import MIN_RATIO_SPAN, ratio_limits
from prefex_cli.analysis.render.profile_figures import tested_profiles as profiles_tested
from prefex_cli.analysis.render.report_text import METHOD_NOTES
from prefex_cli.analysis.subject import analyze_subject
from prefex_cli.records.session import ExoKind, ExoRecord, ParticipantRecord, SessionData
from tests.support.synthetic_files import write_session_file

from .conftest import SUBJECTS, build


@pytest.fixture(scope="module")
def simulated_report(written, tmp_path_factory):
    out = tmp_path_factory.mktemp("simulated")
    return analyze_paths([written.folder], out, workers=1)


def _real(data: SessionData, path: Path) -> SessionData:
    """The same session as if recorded on a networked device with a person answering."""
    metadata = replace(
        data.metadata,
        exo=ExoRecord(ExoKind.TCP, address="tcp://10.0.0.2:7700"),
        participant=ParticipantRecord("interactive"),
    )
    return replace(data, metadata=metadata, path=str(path))


@pytest.fixture(scope="module")
def real_report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("real")
    data = build(SUBJECTS[0])
    write_session_file(_real(data.session, folder / "s1.mcap"), str(folder / "s1.mcap"))
    return analyze_paths([folder], tmp_path_factory.mktemp("real-report"), workers=1)


def _first_screen(markdown: str) -> str:
    """What precedes the list of inputs: the title, the run line, the data source."""
    return markdown.split("## Inputs", 1)[0]


def test_the_first_screen_says_the_data_are_simulated(simulated_report) -> None:
    markdown = simulated_report.report_md.read_text(encoding="utf-8")
    first = _first_screen(markdown)
    assert "> **Simulated data: the data of every subject come from prefex's simulator" in first
    assert (
        "- SIMULATED: S1: exoskeleton the simulator; answers from a simulated participant "
        "(sim:linear)"
    ) in first
    html = simulated_report.report_html.read_text(encoding="utf-8")
    notice = html.index('<p class="notice">Simulated data')
    assert notice < html.index("<h2>")


def test_every_figure_caption_names_what_is_simulated(simulated_report) -> None:
    markdown = simulated_report.report_md.read_text(encoding="utf-8")
    captions = {
        found.group(1): line
        for line in markdown.splitlines()
        if (found := re.match(r"\*\*Figure \d+\. (.*)\.\*\* ", line))
    }
    assert len(captions) == 10
    participant = "Simulated data: S1, S2 (simulated participant)."
    both = "Simulated data: S1, S2 (simulated exoskeleton and simulated participant)."
    for title, line in captions.items():
        if title.startswith(("Profiles tested", "Pairs and weights")):
            name = title.rsplit(", ", 1)[1]
            assert f"Simulated data: {name} (simulated participant)." in line, title
        elif title.startswith(("Final preferred", "Reward weights")):
            assert participant in line, title
        elif title.startswith(("Preferred torque", "Power ratio")):
            assert both in line, title
        elif title.startswith("Hip-knee"):
            assert "Simulated data: S1, S2 (simulated motion capture)." in line, title
        else:
            assert title.startswith("Stance-to-swing"), title
            assert (
                "Simulated data: S1, S2 (simulated exoskeleton and simulated motion capture)."
                in line
            )


FLAT = (
    "The simulated gait of S1, S2 does not respond to the torque, by design (the paper found "
    "that the profiles did not alter joint kinematics): its kinematics are the same under every "
    "profile, and a flat figure here is the simulator's, not a finding."
)


def test_the_kinematic_figures_say_the_simulated_gait_ignores_the_torque(
    simulated_report, real_report
) -> None:
    markdown = simulated_report.report_md.read_text(encoding="utf-8")
    captions = [line for line in markdown.splitlines() if line.startswith("**Figure ")]
    flat = [line.split(".**", 1)[0] for line in captions if FLAT in line]
    assert len(flat) == 2 and "Hip-knee synergies" in flat[0] and "Stance-to-swing" in flat[1]
    real = real_report.report_md.read_text(encoding="utf-8")
    assert "does not respond to the torque" not in real


def test_a_real_session_is_not_called_simulated(real_report) -> None:
    markdown = real_report.report_md.read_text(encoding="utf-8")
    assert "imulated" not in markdown.replace("simulated_", "")
    assert (
        "- S1: exoskeleton a networked device (tcp); answers from the experimenter's keys "
        "(a person answering)"
    ) in _first_screen(markdown)


def test_the_stance_swing_axis_spans_at_least_half_a_ratio() -> None:
    # the walker's 1.000-1.037 of the issue: shown over 0.5 around its middle, not filling it
    low, high = ratio_limits([1.0, 1.037, 1.02])
    assert high - low == pytest.approx(MIN_RATIO_SPAN) == pytest.approx(0.5)
    assert (low + high) / 2 == pytest.approx(1.0185)
    # a real spread (the paper's subjects, 1.0 to 1.5) keeps its own padded range
    assert ratio_limits([1.0, 1.5, math.nan]) == pytest.approx((0.95, 1.55))


@given(st.lists(st.floats(0.3, 3.0), min_size=1, max_size=40))
@settings(max_examples=80, deadline=None)
def test_ratio_limits_hold_every_value_and_never_magnify(values) -> None:
    low, high = ratio_limits(values)
    assert high - low >= MIN_RATIO_SPAN - 1e-12
    assert low <= min(values) and max(values) <= high


def _loop(hip_shift_deg: float) -> SynergyCurve:
    t = np.linspace(0.0, 2 * np.pi, 101)
    return SynergyCurve(1, "trial_a", 3, 5, 20 * np.sin(t) + hip_shift_deg, 30 * np.cos(t))


def test_synergy_spread_is_the_largest_rms_distance_from_the_mean_loop() -> None:
    # loops 3 deg apart in hip: the mean lies 1.5 deg from each
    assert synergy_spread_deg([_loop(0.0), _loop(3.0)]) == pytest.approx(1.5)
    # three loops at 0, 0 and 6 deg: the mean is at 2, the farthest loop 4 deg away
    assert synergy_spread_deg([_loop(0.0), _loop(0.0), _loop(6.0)]) == pytest.approx(4.0)
    assert math.isnan(synergy_spread_deg([]))


def test_synergy_rows_say_how_far_the_loops_lie_apart(simulated_report) -> None:
    svg = (simulated_report.out_dir / "figures" / "fig7_synergies.svg").read_text()
    # the short protocol: 4 comparisons of two trials, each trial its own slot and label
    assert "S1: 8 trials; largest RMS distance of a loop from the mean loop" in svg
    assert all(f">{k}{t}<" in svg for k in range(1, 5) for t in "AB")


def test_methods_say_pr_is_computed_from_the_raw_samples() -> None:
    pr = next(note for note in METHOD_NOTES if note.startswith("PR = "))
    assert "from the cycle's raw telemetry samples at the controller rate (500 Hz" in pr
    assert "not from the 101 resampled points" in pr
    assert "(100 points)" not in " ".join(METHOD_NOTES)


def test_fig2c_shows_each_subjects_tested_profiles_and_the_preferred(
    subject_data, simulated_report
) -> None:
    metrics = analyze_subject(subject_data.session, [subject_data.validation])
    tested = profiles_tested(metrics)
    expected = list(dict.fromkeys(p for c in metrics.comparisons for p in c.pair))
    assert tested == expected and len(tested) >= 2
    markdown = simulated_report.report_md.read_text(encoding="utf-8")
    assert (
        f"**Figure 1. Profiles tested, S1.** Subject S1: the nominal torque of each of the "
        f"{len(tested)} profiles tested in the comparisons (grey) and of the preferred profile "
        f"at the end, #{metrics.preferred_id} (bold blue)"
    ) in markdown
    figures = simulated_report.out_dir / "figures"
    assert (figures / "fig2c_profiles_S1.png").stat().st_size > 5_000
    assert (figures / "fig2c_profiles_S2.svg").exists()


@pytest.mark.parametrize("count", [1, 2])
def test_fig9s_title_fits_the_figure_when_the_test_is_not_informative(
    tmp_path: Path, monkeypatch, count: int
) -> None:
    """n < 6: the title is the long 'not informative' sentence, wrapped inside the figure."""
    from prefex_cli.analysis.group import group_metrics
    from prefex_cli.analysis.render import gait_figures

    drawn = []
    real_save = gait_figures.save

    def keep(figure, *args):
        drawn.append(figure)
        return real_save(figure, *args)

    monkeypatch.setattr(gait_figures, "save", keep)
    subjects = [analyze_subject(build(s).session, [], None, "") for s in SUBJECTS[:count]]
    group = group_metrics(subjects)
    assert "not informative" in describe_test(group)
    gait_figures.power_ratio_figure(subjects, group, tmp_path, ["test"])
    figure = drawn[0]
    renderer = figure.canvas.get_renderer()
    title = figure.axes[0].title
    box, whole = title.get_window_extent(renderer), figure.bbox
    assert whole.x0 <= box.x0 and box.x1 <= whole.x1 and box.y1 <= whole.y1, (box, whole)
    assert title.get_text().replace("\n", " ") == describe_test(group)
    axes_top = figure.axes[0].get_window_extent(renderer).y1
    assert box.y0 >= axes_top  # above the axes, not over the points


def test_the_validation_table_uses_the_reports_numbers_and_words(simulated_report) -> None:
    markdown = simulated_report.report_md.read_text(encoding="utf-8")
    header = next(line for line in markdown.splitlines() if "validation comparison" in line)
    assert header == (
        "| validation comparison | preferred profile | against it | answer | preferred chosen |"
    )
    lines = markdown.splitlines()
    start = lines.index(header) + 2
    rows = [line.split(" | ") for line in lines[start:] if line.startswith("| ")]
    rows = rows[: next(i for i, r in enumerate(rows) if not r[0].strip("| ").isdigit())] or rows
    numbers = [int(r[0].strip("| ")) for r in rows if r[0].strip("| ").isdigit()]
    assert numbers[:3] == [1, 2, 3]
    assert not re.search(r"\b20\d\d\b", "\n".join(lines[start : start + len(numbers)]))
    assert all(
        re.fullmatch(
            r"the preferred, (peak torques (raised|lowered)|peak times (later|earlier)|rise "
            r"times (longer|shorter))",
            r[2],
        )
        for r in rows[: len(numbers)]
    ), rows
    assert {r[4].strip(" |") for r in rows[: len(numbers)]} <= {"yes", "no", "about equal"}
    summary = next(line for line in lines if "validation (preferred chosen)" in line)
    assert "peak_" not in summary and "rise_" not in summary
    assert re.search(r"\| (peak torques|peak times|rise times): (yes|no)", markdown)
