"""XDF recordings in the analysis: written by tests/support/xdf_writer.py (the XDF spec) as a
lab's LabRecorder would, read back with pyxdf, and the real example files of ../shared."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from prefex_cli.analysis.xdf import read_xdf
from prefex_cli.analysis.xdf_import import import_xdf
from prefex_cli.analysis.xdf_mocap import XdfOptions
from prefex_cli.cli.app import app
from prefex_cli.errors import SessionFileError, UsageError
from prefex_cli.log.reader import read_session
from tests.support.lab_recording import (
    MVN_LAYOUT,
    Host,
    Lab,
    marker_stream,
    mocap_stream,
    session_mocap,
    telemetry_stream,
)
from tests.support.xdf_writer import write_xdf

runner = CliRunner()
REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO.parent / "shared" / "data" / "xdf"
#: Three computers: prefex's 30 ppm fast and 12.5 s behind the recorder, the capture's 873 s
#: ahead and 40 ppm slow.
LAB = Lab(prefex=Host(12.5, 30e-6), mocap=Host(-873.25, -40e-6))
GENERIC = (
    ("right_hip_flexion", "right_hip"),
    ("left_hip_flexion", "left_hip"),
    ("RKneeFlexion", "right_knee"),
    ("LKneeFlexion", "left_knee"),
    ("right_foot_contact", "right_contact"),
    ("left_foot_contact", "left_contact"),
    ("pelvis_tilt", "other"),
)
PLAIN = (
    ("RHIP", "right_hip"),
    ("LHIP", "left_hip"),
    ("RKNEE", "right_knee"),
    ("LKNEE", "left_knee"),
)
VICON = (
    ("RHipAngles_X", "right_hip"),
    ("LHipAngles_X", "left_hip"),
    ("RKneeAngles_X", "right_knee"),
    ("LKneeAngles_X", "left_knee"),
)


def lab_file(path: Path, session, lab: Lab = LAB, markers: bool = True, **mocap) -> Path:
    streams = [mocap_stream(session_mocap(session), lab, **mocap)]
    if markers:
        streams = [marker_stream(session, lab), telemetry_stream(session, lab), *streams]
    return write_xdf(path, streams)


def test_prefex_markers_align_the_motion_capture_exactly(tmp_path: Path, subject_data) -> None:
    session = subject_data.session
    imported = import_xdf(lab_file(tmp_path / "lab.xdf", session), session, XdfOptions())
    truth = session_mocap(session)
    assert np.max(np.abs(imported.mocap.time_s - truth.time_s)) < 1e-6  # one sample is 10 ms
    np.testing.assert_allclose(imported.mocap.hip_flexion_deg, truth.hip_flexion_deg, atol=1e-4)
    np.testing.assert_allclose(imported.mocap.knee_flexion_deg, truth.knee_flexion_deg, atol=1e-4)
    np.testing.assert_array_equal(imported.mocap.foot_contact, truth.foot_contact)
    assert imported.source.startswith(
        "XDF lab.xdf, stream 'Xsens MVN joint angles' (recognized by its labels: jRightHip_z, "
        f"jLeftHip_z, jRightKnee_z, jLeftKnee_z), aligned by {len(session.events)} prefex markers"
    )
    assert "clock rate -30.0 ppm" in imported.source and "cross-correlation" not in imported.source
    assert imported.warnings == ()


@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    mapping=st.floats(-1e5, 1e5),
    prefex_lead=st.floats(-1e4, 1e4),
    mocap_lead=st.floats(-1e4, 1e4),
    drifts=st.tuples(st.floats(-1e-4, 1e-4), st.floats(-1e-4, 1e-4)),
)
def test_any_clocks_align_within_a_microsecond(
    tmp_path: Path, subject_data, mapping, prefex_lead, mocap_lead, drifts
) -> None:
    lab = Lab(mapping, Host(prefex_lead, drifts[0]), Host(mocap_lead, drifts[1]))
    session = subject_data.session
    imported = import_xdf(lab_file(tmp_path / "any.xdf", session, lab), session, XdfOptions())
    assert np.max(np.abs(imported.mocap.time_s - session_mocap(session).time_s)) < 1e-6


@pytest.mark.parametrize(
    ("layout", "units", "named"),
    [
        (MVN_LAYOUT, "deg", "jRightHip_z, jLeftHip_z, jRightKnee_z, jLeftKnee_z"),
        (GENERIC, "rad", "right_hip_flexion, left_hip_flexion, RKneeFlexion, LKneeFlexion"),
        (PLAIN, "degrees", "RHIP, LHIP, RKNEE, LKNEE"),
    ],
)
def test_supported_layouts_are_recognized_by_their_labels(
    tmp_path: Path, subject_data, layout, units: str, named: str
) -> None:
    session = subject_data.session
    path = lab_file(tmp_path / "l.xdf", session, layout=layout, units=units)
    imported = import_xdf(path, session, XdfOptions())
    assert f"(recognized by its labels: {named})" in imported.source
    truth = session_mocap(session)
    np.testing.assert_allclose(imported.mocap.hip_flexion_deg, truth.hip_flexion_deg, atol=1e-3)
    contacts = any(q.endswith("contact") for _, q in layout)
    assert imported.mocap.foot_contact.any() == contacts
    assert imported.warnings == (
        ()
        if contacts
        else (
            f"{path}: stream 'Xsens MVN joint angles' (recognized by its labels: {named}) has "
            "no foot contacts; no motion-capture cycles",
        )
    )


def test_unrecognized_channels_are_named_on_the_command_line(tmp_path: Path, subject_data) -> None:
    session = subject_data.session
    path = lab_file(tmp_path / "vicon.xdf", session, layout=VICON, name="Vicon")
    with pytest.raises(SessionFileError) as refused:
        import_xdf(path, session, XdfOptions())
    assert str(refused.value) == (
        f"{path}: holds no usable motion capture: no stream with both legs' hip and knee flexion "
        "(streams: 'prefex-markers' (Markers, 1 ch), 'prefex-telemetry' (Exoskeleton, 14 ch), "
        "'Vicon' (MoCap, 4 ch)); name them with --xdf-stream and --xdf-channels"
    )
    named = XdfOptions.parse(
        "Vicon", "right_hip=RHipAngles_X,left_hip=LHipAngles_X,right_knee=2,left_knee=lkneeangles_x"
    )
    imported = import_xdf(path, session, named)
    assert (
        "(named by --xdf-channels: RHipAngles_X, LHipAngles_X, RKneeAngles_X, LKneeAngles_X)"
        in (imported.source)
    )
    truth = session_mocap(session)
    np.testing.assert_allclose(imported.mocap.knee_flexion_deg, truth.knee_flexion_deg, atol=1e-3)


def test_a_named_stream_without_a_channel_gets_one_line(tmp_path: Path, subject_data) -> None:
    session = subject_data.session
    path = lab_file(tmp_path / "three.xdf", session, layout=PLAIN[:3], name="Legs")
    with pytest.raises(SessionFileError) as refused:
        import_xdf(path, session, XdfOptions("Legs"))
    assert str(refused.value) == (
        f"{path}: stream 'Legs' has no channel for the left knee flexion in degrees or radians "
        "(labels: RHIP, LHIP, RKNEE); name it with --xdf-channels left_knee=LABEL"
    )
    with pytest.raises(SessionFileError) as refused:
        import_xdf(path, session, XdfOptions("Legs", (("left_knee", "LANKLE"),)))
    assert str(refused.value) == (
        f"{path}: stream 'Legs' has no channel 'LANKLE' for left_knee (labels: RHIP, LHIP, "
        "RKNEE; or a channel number below 3)"
    )
    with pytest.raises(SessionFileError, match="no numeric stream named 'Arms'"):
        import_xdf(path, session, XdfOptions("Arms"))


def test_of_two_capture_streams_the_mocap_one_or_the_named_one(
    tmp_path: Path, subject_data
) -> None:
    session = subject_data.session
    mocap = session_mocap(session)
    streams = [
        mocap_stream(mocap, LAB, PLAIN, name="Goniometers", kind="EMG"),
        mocap_stream(mocap, LAB, name="Suit"),
    ]
    imported = import_xdf(write_xdf(tmp_path / "two.xdf", streams), session, XdfOptions())
    assert "stream 'Suit'" in imported.source
    streams[0].type = "MoCap"
    path = write_xdf(tmp_path / "both.xdf", streams)
    with pytest.raises(SessionFileError) as refused:
        import_xdf(path, session, XdfOptions())
    assert str(refused.value) == (
        f"{path}: several motion-capture streams ('Goniometers', 'Suit'); "
        "choose one with --xdf-stream"
    )
    assert "stream 'Goniometers'" in import_xdf(path, session, XdfOptions("Goniometers")).source


@pytest.mark.parametrize(
    ("header", "method"),
    [(True, "unix time + cross-correlation"), (False, "first heel strike + cross-correlation")],
)
def test_without_prefex_markers_the_mvnx_rules_apply(
    tmp_path: Path, subject_data, header: bool, method: str
) -> None:
    session = subject_data.session
    mocap = session_mocap(session)
    start = session.metadata.origin_ns / 1e9 + mocap.time_s[0]
    stamp = f"{np.datetime_as_string(np.datetime64(int(start), 's'))}+0000" if header else None
    path = write_xdf(tmp_path / "plain.xdf", [mocap_stream(mocap, LAB)], datetime_text=stamp)
    imported = import_xdf(path, session, XdfOptions())
    assert f"no prefex markers: aligned by {method}" in imported.source
    assert np.max(np.abs(imported.mocap.time_s - mocap.time_s)) <= 0.011  # one 100 Hz sample


def test_markers_of_another_session_refuse_the_file(tmp_path: Path, subject_data) -> None:
    session = subject_data.session
    other = replace(session, metadata=replace(session.metadata, subject="S7"))
    streams = [marker_stream(other, LAB), mocap_stream(session_mocap(session), LAB)]
    path = write_xdf(tmp_path / "other.xdf", streams)
    with pytest.raises(SessionFileError) as refused:
        import_xdf(path, session, XdfOptions())
    assert str(refused.value) == (
        f"{path}: its prefex markers are of subject S7, from 2023-11-14 22:13:20 UTC, "
        f"not of {session.path}"
    )


def test_bad_xdf_channel_options() -> None:
    with pytest.raises(UsageError) as bad:
        XdfOptions.parse(None, "right_hip=A,elbow=B")
    assert str(bad.value) == (
        "--xdf-channels: expected FIELD=LABEL pairs separated by commas, FIELD one of "
        "right_hip, left_hip, right_knee, left_knee, right_contact, left_contact; got 'elbow=B'"
    )
    with pytest.raises(UsageError, match="--xdf-channels: right_hip given twice"):
        XdfOptions.parse(None, "right_hip=A,right_hip=B")


def example(name: str) -> Path:
    path = EXAMPLES / name
    if not path.is_file():
        pytest.skip(f"the XDF example files are not here ({EXAMPLES} is absent)")
    return path


def test_the_example_files_read_with_their_resets_and_empty_streams() -> None:
    minimal = read_xdf(example("minimal.xdf"))
    assert [(s.name, s.channel_format, len(s)) for s in minimal.streams] == [
        ("SendDataC", "int16", 9),
        ("SendDataString", "string", 9),
    ]
    assert minimal.notes == ()
    empty = read_xdf(example("empty_streams.xdf"))
    assert [len(s) for s in empty.streams] == [0, 10, 1, 0]
    assert empty.notes == tuple(
        f"{empty.path}: stream '{name}' (data, 1 ch) holds no samples"
        for name in (
            "Empty data stream: test stream 0 counter",
            "Empty marker stream: test stream 0 counter",
        )
    )
    resets = read_xdf(example("clock_resets.xdf"))
    assert [s.clock_segments for s in resets.streams] == [2, 2]
    assert resets.notes[0] == (
        f"{resets.path}: stream 'MyMarkerStream' (Markers, 1 ch): its clock was reset during "
        "the recording (2 clock segments, each synchronized on its own)"
    )
    # the raw stamps jump back by 652,900 s at the restart; synchronized, one time line with
    # the host's downtime as a gap
    stamps = resets.streams[1].time_stamps
    assert np.all(np.diff(stamps) > 0) and 500 < np.ptp(stamps) < 600


@pytest.mark.parametrize("name", ["minimal.xdf", "empty_streams.xdf", "clock_resets.xdf"])
def test_analyze_refuses_each_example_with_one_line(written, tmp_path: Path, name: str) -> None:
    path = example(name)
    result = runner.invoke(
        app,
        [
            "analyze",
            str(written.sessions[0]),
            "--out",
            str(tmp_path / "r"),
            "--xdf",
            f"S1={path}",
            "--workers",
            "1",
        ],
    )
    assert result.exit_code == 0, result.output  # the session is analyzed all the same
    lines = result.stderr.splitlines()
    skipped = [line for line in lines if line.startswith("Skipped:")]
    assert len(skipped) == 1
    assert skipped[0].startswith(f"Skipped: {path}: holds no usable motion capture: no stream ")
    expected_notes = {"minimal.xdf": 0, "empty_streams.xdf": 2, "clock_resets.xdf": 2}[name]
    assert len([line for line in lines if line.startswith("Warning:")]) == expected_notes


def test_analyze_with_an_xdf_gives_the_session_files_own_gait_figures(
    written, tmp_path: Path
) -> None:
    """The report from the XDF's motion capture matches the one from the capture the session
    file recorded itself: same strikes, same agreement with the exoskeleton."""
    session = read_session(written.sessions[0])
    path = lab_file(tmp_path / "s1.xdf", session)
    reports = {}
    for label, extra in (("own", []), ("xdf", ["--xdf", f"S1={path}"])):
        out = tmp_path / label
        result = runner.invoke(
            app, ["analyze", str(written.sessions[0]), "--out", str(out), "--workers", "1", *extra]
        )
        assert result.exit_code == 0, result.output
        reports[label] = json.loads((out / "summary.json").read_text())["subjects"]["S1"]
    assert reports["own"]["mocap_source"] == "session file"
    assert reports["xdf"]["mocap_source"].startswith("XDF s1.xdf, stream 'Xsens MVN joint angles'")
    for xdf, own in zip(
        reports["xdf"]["gait_agreement"], reports["own"]["gait_agreement"], strict=True
    ):
        assert xdf == pytest.approx(own, abs=1e-6)  # ms: the strikes fall on the same samples
    assert reports["xdf"]["stance_swing_ratio_mean"] == pytest.approx(
        reports["own"]["stance_swing_ratio_mean"], abs=1e-9
    )


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--xdf", "S1"], "Error: --xdf: expected SUBJECT=FILE.xdf, got 'S1'"),
        (
            ["--xdf", "S1=a.xdf", "--mvnx", "S1=b.mvnx"],
            "Error: --mvnx and --xdf: subject S1 given both; one recording per subject",
        ),
    ],
)
def test_bad_xdf_options(tmp_path: Path, options: list[str], message: str) -> None:
    result = runner.invoke(app, ["analyze", str(tmp_path), "--out", str(tmp_path / "o"), *options])
    assert result.exit_code != 0
    assert result.stderr.strip() == message
