"""From session files to the report: files and folders, subjects, segments, MVNX, outputs."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from dataclasses import replace
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from prefex_cli.analysis.pipeline import AnalysisResult, analyze_paths
from prefex_cli.analysis.summary_json import SUMMARY_SCHEMA
from prefex_cli.records.events import AnswerTaken
from prefex_cli.records.features import FEATURE_NAMES
from tests.support.mvnx_fixture import write_mvnx
from tests.support.schema_check import schema_errors
from tests.support.synthetic_files import write_session_file

from .conftest import SUBJECTS, build
from .test_mvnx import recording


def read_summary(result: AnalysisResult) -> dict[str, Any]:
    assert result.summary_json is not None
    document: dict[str, Any] = json.loads(result.summary_json.read_text())
    return document


class Collector(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))


@pytest.fixture(scope="module")
def report(written, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    steps: list[tuple[str, int, int]] = []
    result = analyze_paths([written.folder], out, progress=lambda *a: steps.append(a), workers=1)
    return result, out, steps


def test_report_renders_with_every_figure_inline(report) -> None:
    result, _out, steps = report
    assert result.ok and result.subjects == ("S1", "S2") and not result.problems
    assert len(result.analyzed) == 4
    parser = Collector()
    parser.feed(result.report_html.read_text(encoding="utf-8"))
    parser.close()
    images = [attrs["src"] for tag, attrs in parser.tags if tag == "img"]
    figures = [p for p in result.figures if p.suffix == ".png"]
    # Fig. 2C and 6 (one per subject), 3, 4, 5, 7, 8, 9
    assert len(figures) == 10 == len(images)
    assert all(src is not None and src.startswith("data:image/png;base64,") for src in images)
    assert not [
        src
        for tag, a in parser.tags
        for src in [a.get("src") or a.get("href")]
        if src and not src.startswith("data:")
    ]  # nothing to fetch: works offline
    for path in result.figures:
        assert path.exists() and path.stat().st_size > 5_000
        head = path.read_bytes()[:8]
        assert head == b"\x89PNG\r\n\x1a\n" if path.suffix == ".png" else head.startswith(b"<?xml")
    markdown = result.report_md.read_text(encoding="utf-8")
    for path in figures:
        assert f"(figures/{path.name})" in markdown
    assert steps[-1][1] == steps[-1][2] and [s[1] for s in steps] == sorted(s[1] for s in steps)


def test_summary_matches_its_schema_and_the_metrics(report, written) -> None:
    result, _out, _ = report
    summary = json.loads(result.summary_json.read_text(encoding="utf-8"))
    assert schema_errors(summary, SUMMARY_SCHEMA) == []
    s1 = summary["subjects"]["S1"]
    assert list(s1["final_features"]) == list(FEATURE_NAMES) == list(s1["final_weights"])
    assert s1["session_file"] == str(written.sessions[0])
    assert len(s1["comparisons"]) == 4
    assert set(s1["validation"]) == {"peak_torques", "peak_times", "rise_times"}
    assert s1["stance_swing_ratio_mean"] == pytest.approx(1.5, rel=0.01)
    assert summary["group"]["pr_test"]["n"] == 2
    assert summary["group"]["pr_test"]["status"] == "not informative"
    assert summary["group"]["pr_test"]["p_value"] is None
    broken = json.loads(json.dumps(summary))
    del broken["subjects"]["S1"]["final_weights"]["flexion_rise_time"]
    broken["group"]["pr_test"]["status"] = "fine"
    assert len(schema_errors(broken, SUMMARY_SCHEMA)) == 2


def test_tables_are_written_with_units_and_sources(report) -> None:
    result, out, _ = report
    names = {p.name for p in result.tables}
    assert {
        "table2_feature_distribution.csv",
        "comparisons.csv",
        "profile_power.csv",
        "stance_swing.csv",
        "validation.csv",
        "gait_agreement.csv",
    } <= names
    table2 = (out / "tables" / "table2_feature_distribution.csv").read_text().splitlines()
    assert table2[0] == "feature,unit,mean,std,n_subjects"
    assert [line.split(",")[0] for line in table2[1:]] == list(FEATURE_NAMES)
    features = (out / "tables" / "final_features.csv").read_text().splitlines()
    assert features[0].startswith(
        "subject,preferred_id,extension_peak_torque_nm,extension_peak_time_pct"
    )
    assert features[1].endswith(",s1.mcap")


def test_a_process_pool_gives_the_same_summary(report, written, tmp_path: Path) -> None:
    result, _, _ = report
    pooled = analyze_paths([*written.sessions, *written.validations], tmp_path, workers=2)
    one = read_summary(result)
    two = read_summary(pooled)
    for document in (one, two):
        document.pop("created_utc")
        document["inputs"]["analyzed"].sort()
    assert one == two
    # the figures' pool is forked after this process loaded the drawing code: same pictures
    assert [f.name for f in pooled.figures] == [f.name for f in result.figures]
    for mine, theirs in zip(result.figures, pooled.figures, strict=True):
        if mine.suffix == ".png":
            assert mine.read_bytes() == theirs.read_bytes(), mine.name


def test_the_pipeline_loads_matplotlib_only_to_draw() -> None:
    """matplotlib (0.3 s) is not imported with the pipeline: a pool's workers read the
    sessions while this process loads it, instead of waiting for it first."""
    done = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", "import prefex_cli.analysis.pipeline"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    modules = {line.split("|")[-1].strip() for line in done.stderr.splitlines() if "|" in line}
    assert "prefex_cli.analysis.render.plan" in modules
    assert not {m for m in modules if m.startswith("matplotlib")}


def test_resumed_segments_are_joined_on_the_host_clock(tmp_path: Path) -> None:
    data = build(SUBJECTS[0])
    whole = data.session
    cut_ns = whole.metadata.origin_ns + round(2 * 24.0 * 1e9)  # after comparison 2
    segments = tmp_path / "segments"
    segments.mkdir()
    first, second = _split(
        whole, cut_ns, str(segments / "s1.mcap"), str(segments / "s1-resumed.mcap")
    )
    write_session_file(first, first.path)
    write_session_file(second, second.path)
    joined = analyze_paths([segments], tmp_path / "out", workers=1)
    reference = analyze_paths(
        [write_session_file(whole, tmp_path / "whole.mcap")], tmp_path / "ref", workers=1
    )
    a = read_summary(joined)["subjects"]["S1"]
    b = read_summary(reference)["subjects"]["S1"]
    assert [c["pair"] for c in a["comparisons"]] == [c["pair"] for c in b["comparisons"]]
    assert a["final_features"] == b["final_features"]
    # cycles across the cut are lost, the others agree
    assert a["pr_chosen_mean"] == pytest.approx(b["pr_chosen_mean"], rel=0.05)
    assert len(joined.analyzed) == 2
    # a figure drawn from both segments names both (the SVG keeps its text as text)
    svg = (tmp_path / "out" / "figures" / "fig6_pairs_S1.svg").read_text()
    assert "Source: S1: s1.mcap + s1-resumed.mcap" in svg
    # and so do the tables and the report
    rows = (tmp_path / "out" / "tables" / "power_ratio.csv").read_text().splitlines()
    assert rows[1].endswith(",s1.mcap + s1-resumed.mcap"), rows
    report = (tmp_path / "out" / "report.md").read_text()
    assert "| s1.mcap + s1-resumed.mcap |" in report
    assert f"Session file: {segments / 's1.mcap'} + {segments / 's1-resumed.mcap'};" in report


def _split(session, cut_ns: int, path_a: str, path_b: str):
    """Two segments; the second's device clock restarts at 0 (only log times continue)."""
    tel = int(np.searchsorted(session.telemetry_log_time_ns, cut_ns))
    cap = int(np.searchsorted(session.mocap_log_time_ns, cut_ns))
    early = tuple(e for e in session.events if e.time_ns < cut_ns and e.kind != "session_end")
    late = tuple(e for e in session.events if e.time_ns >= cut_ns)
    answered = {e.data.comparison for e in early if isinstance(e.data, AnswerTaken)}
    first = replace(
        session,
        path=path_a,
        events=early,
        learning=tuple(r for r in session.learning if r.comparison in answered),
        telemetry=session.telemetry.slice(0, tel),
        mocap=session.mocap.slice(0, cap),
        telemetry_log_time_ns=session.telemetry_log_time_ns[:tel],
        mocap_log_time_ns=session.mocap_log_time_ns[:cap],
    )
    telemetry = session.telemetry.slice(tel, len(session.telemetry))
    restarted = replace(telemetry, time_s=telemetry.time_s - telemetry.time_s[0])
    segment = replace(session.metadata.segment, index=1, resumed_from=path_a)
    metadata = replace(session.metadata, origin_ns=cut_ns, segment=segment)
    second = replace(
        session,
        path=path_b,
        metadata=metadata,
        events=tuple(replace(e, device_time_s=None) for e in late),
        learning=tuple(r for r in session.learning if r.comparison not in answered),
        telemetry=restarted,
        mocap=session.mocap.slice(cap, len(session.mocap)),
        telemetry_log_time_ns=session.telemetry_log_time_ns[tel:],
        mocap_log_time_ns=session.mocap_log_time_ns[cap:],
    )
    return first, second


def test_mvnx_recording_replaces_missing_motion_capture(tmp_path: Path) -> None:
    with_mocap = build(SUBJECTS[0]).session
    bare = build(replace(SUBJECTS[0], with_mocap=False), tmp_path).session
    path = write_session_file(bare, bare.path)
    origin_ms = bare.metadata.origin_ns / 1e6
    mvnx = write_mvnx(tmp_path / "s1.mvnx", recording(with_mocap, 1.0), origin_ms + 1000.0)
    result = analyze_paths([path], tmp_path / "out", {"S1": mvnx, "S7": mvnx}, workers=1)
    summary = read_summary(result)["subjects"]["S1"]
    assert summary["mocap_source"].startswith("MVNX s1.mvnx (aligned by unix time")
    assert summary["stance_swing_source"] == "motion capture"
    assert summary["stance_swing_ratio_mean"] == pytest.approx(1.5, rel=0.01)
    assert all(a["mean_abs_dt_ms"] < 15 for a in summary["gait_agreement"])
    assert result.warnings == (f"--mvnx S7={mvnx}: no session of subject S7 among the inputs",)
    assert str(mvnx) in result.analyzed


def test_a_folder_without_sessions_and_a_missing_path(tmp_path: Path, written) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    shutil.copy(written.validations[1], tmp_path / "only-validation.mcap")
    result = analyze_paths(
        [empty, tmp_path / "nope.mcap", tmp_path / "only-validation.mcap"],
        tmp_path / "out",
        workers=1,
    )
    assert result.problems == (
        f"{empty}: a folder without .mcap files",
        f"{tmp_path / 'nope.mcap'}: no such file or folder",
    )
    assert result.subjects == ("S2",)
    summary = read_summary(result)["subjects"]["S2"]
    assert summary["session_file"] is None and summary["comparisons"] == []
    assert set(summary["validation"]) == {"peak_torques", "peak_times", "rise_times"}


def test_of_two_sessions_of_a_subject_the_latest_is_analyzed(tmp_path: Path) -> None:
    later = tmp_path / "later"
    later.mkdir()
    old = build(SUBJECTS[0], tmp_path)
    new = build(replace(SUBJECTS[0], seed=11), later)
    metadata = replace(
        new.session.metadata,
        created_utc="2024-01-02T00:00:00Z",
        segment=replace(new.session.metadata.segment, session_id="synthetic-newer"),
    )
    newer = replace(new.session, metadata=metadata)
    paths = [
        write_session_file(old.session, old.session.path),
        write_session_file(old.validation, old.validation.path),
        write_session_file(newer, newer.path),
    ]
    result = analyze_paths(paths, tmp_path / "out", workers=1)
    summary = read_summary(result)["subjects"]["S1"]
    assert summary["session_file"] == newer.path and summary["validation_files"] == []
    assert result.warnings == (
        f"subject S1: {old.session.path} is an earlier session; analyzed the latest, {newer.path}",
        f"{old.validation.path}: validates {old.session.path}, an earlier session; not used",
    )


def _two_segments(tmp_path: Path) -> tuple[Path, Path, Path]:
    data = build(SUBJECTS[0])
    whole = data.session
    cut_ns = whole.metadata.origin_ns + round(2 * 24.0 * 1e9)  # after comparison 2
    folder = tmp_path / "segments"
    folder.mkdir()
    first, second = _split(whole, cut_ns, str(folder / "k1.mcap"), str(folder / "k1-2.mcap"))
    write_session_file(first, first.path)
    write_session_file(second, second.path)
    return folder / "k1.mcap", folder / "k1-2.mcap", write_session_file(whole, tmp_path / "w.mcap")


def test_one_segment_brings_the_others_from_beside_it(tmp_path: Path) -> None:
    first, second, whole = _two_segments(tmp_path)
    reference = read_summary(analyze_paths([whole], tmp_path / "ref", workers=1))["subjects"]
    for given in (second, first):
        result = analyze_paths([given], tmp_path / given.stem, workers=1)
        other = first if given == second else second
        index = 2 if given == second else 1
        assert result.warnings == (
            f"{given}: segment {index} of 2 of subject S1's session; analyzed with the other "
            f"segment beside it ({other.name})",
        )
        assert sorted(result.analyzed) == sorted([str(first), str(second)])
        summary = read_summary(result)["subjects"]["S1"]
        assert [c["pair"] for c in summary["comparisons"]] == [
            c["pair"] for c in reference["S1"]["comparisons"]
        ]
    # given both (or their folder): nothing to say
    assert analyze_paths([first, second], tmp_path / "both", workers=1).warnings == ()


def test_a_segment_without_its_earlier_ones_says_the_result_is_partial(tmp_path: Path) -> None:
    first, second, _ = _two_segments(tmp_path)
    first.unlink()
    result = analyze_paths([second], tmp_path / "out", workers=1)
    assert result.warnings == (
        f"{second}: segment 2 of subject S1's session; its earlier segments are missing "
        "(k1.mcap is not beside it): the result is partial, this file's comparisons only",
    )
    assert result.subjects == ("S1",)
