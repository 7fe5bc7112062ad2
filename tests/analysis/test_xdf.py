"""XDF recordings in the analysis: written by tests/support/xdf_writer.py (the XDF spec) as a
lab's LabRecorder would, read back with pyxdf, and real example XDF files."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from prefex_cli.analysis.gait import contact_edges, match_strikes, strikes_from_flags
from prefex_cli.analysis.recording_fit import check_placed
from prefex_cli.analysis.timeline import on_session_clock
from prefex_cli.analysis.xdf import read_xdf
from prefex_cli.analysis.xdf_import import align_xdf, import_xdf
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


def _refused_line(path: Path, session, reason: str) -> str:
    return (
        f"{path}: not joined to subject {session.subject}'s session: {reason}; the report uses "
        "the motion capture recorded in the session file"
    )


@pytest.mark.parametrize("markers", [False, True])
def test_an_eeg_stream_named_as_legs_is_refused(
    tmp_path: Path, subject_data, markers: bool
) -> None:
    """EEG noise read as hip, knee and contact channels: thousands of "strikes", no gait."""
    session = subject_data.session
    mocap = session_mocap(session)
    noise = np.random.default_rng(7).normal(0.0, 1.0, (len(mocap), 8))
    eeg = mocap_stream(mocap, LAB, PLAIN, name="BioSemi", kind="EEG")
    # unitless channels, which --xdf-channels may name as angles in degrees
    eeg.labels, eeg.values, eeg.units = [f"A{i + 1}" for i in range(8)], noise, [""] * 8
    streams = [eeg, *([marker_stream(session, LAB)] if markers else [])]
    path = write_xdf(tmp_path / "eeg.xdf", streams)
    options = XdfOptions.parse(
        "BioSemi",
        "right_hip=0,left_hip=1,right_knee=2,left_knee=3,right_contact=4,left_contact=5",
    )
    with pytest.raises(SessionFileError) as refused:
        import_xdf(path, session, options)
    text = str(refused.value)
    assert text.startswith(f"{path}: not joined to subject S1's session: ")
    how = f"{len(session.events)} prefex markers" if markers else "first heel strike"
    assert re.search(
        rf"correlates with the exoskeleton's hip angle at r = -?0\.\d\d .*{how}|"
        rf"aligned by {how}, its hip flexion correlates with the exoskeleton's hip angle at "
        r"r = -?0\.\d\d \(at least 0\.5 needed\): not a recording of this walk",
        text,
    ), text
    assert text.endswith("the report uses the motion capture recorded in the session file")


def test_a_capture_stamped_late_is_not_aligned_by_the_markers(tmp_path: Path, subject_data) -> None:
    """The capture computer stamps every frame 300 ms late: the markers place it 300 ms late,
    its heel strikes miss the exoskeleton's, and the refusal says by how much it is off."""
    session = subject_data.session
    mocap = session_mocap(session)
    late = replace(mocap, time_s=mocap.time_s + 0.3)
    streams = [marker_stream(session, LAB), mocap_stream(late, LAB)]
    path = write_xdf(tmp_path / "late.xdf", streams)
    with pytest.raises(SessionFileError) as refused:
        import_xdf(path, session, XdfOptions())
    match = re.fullmatch(
        rf"{re.escape(str(path))}: not joined to subject S1's session: aligned by "
        rf"{len(session.events)} prefex markers, its hip flexion correlates with the "
        r"exoskeleton's hip angle at r = (-?\d\.\d\d) \(at least 0\.5 needed\); moved by "
        r"-0\.30 s it would correlate at r = (\d\.\d\d): its time stamps are off by that much; "
        "the report uses the motion capture recorded in the session file",
        str(refused.value),
    )
    assert match is not None, str(refused.value)
    assert float(match[1]) < 0.5 < 0.9 < float(match[2])


def _without(mocap, start_s: float, stop_s: float):
    keep = (mocap.time_s < start_s) | (mocap.time_s >= stop_s)
    return type(mocap)(
        mocap.time_s[keep],
        mocap.hip_flexion_deg[keep],
        mocap.knee_flexion_deg[keep],
        mocap.foot_contact[keep],
    )


@pytest.mark.parametrize("markers", [True, False])
def test_a_dropout_in_the_capture_moves_no_time_stamp(
    tmp_path: Path, subject_data, markers: bool
) -> None:
    """A 2 s dropout of the 100 Hz capture: pyxdf's default break (500 samples, 5 s) fitted one
    line across it and moved the stamps by up to a second; each part is fitted on its own, the
    dropout is noted, and every heel strike matches the exoskeleton's."""
    session = subject_data.session
    gapped = _without(session_mocap(session), 40.0, 42.0)
    stream = mocap_stream(gapped, LAB)
    streams = [marker_stream(session, LAB), stream] if markers else [stream]
    path = write_xdf(tmp_path / "gap.xdf", streams)
    imported = import_xdf(path, session, XdfOptions())
    assert np.max(np.abs(imported.mocap.time_s - gapped.time_s)) < (1e-6 if markers else 0.011)
    dropout = [w for w in imported.warnings if "dropout" in w]
    assert len(dropout) == 1
    assert re.fullmatch(
        rf"{re.escape(str(path))}: stream 'Xsens MVN joint angles' \(MoCap, 16 ch\): 1 dropout "
        r"\(the longest 2\.0\d s\); its time stamps are fitted part by part, none across a "
        "dropout",
        dropout[0],
    ), dropout[0]
    telemetry = on_session_clock(session).telemetry
    for leg in (0, 1):
        exo = strikes_from_flags(telemetry.time_s, telemetry.heel_strike[:, leg])
        own, _ = contact_edges(imported.mocap.time_s, imported.mocap.foot_contact[:, leg])
        truth, _ = contact_edges(gapped.time_s, gapped.foot_contact[:, leg])
        agreement = match_strikes(exo, own, leg)
        assert agreement.matched == match_strikes(exo, truth, leg).matched > 60
        assert agreement.mean_abs_dt_ms == pytest.approx(
            match_strikes(exo, truth, leg).mean_abs_dt_ms, abs=11.0 if not markers else 1e-3
        )


def test_the_heel_strike_rule_refuses_a_recording_a_bridged_dropout_moved(
    tmp_path: Path, subject_data
) -> None:
    """With one line fitted across a 2 s dropout (pyxdf's defaults), the markers alone would
    have joined a capture whose later strikes are up to a second off: the heel-strike rule
    refuses it."""
    session = subject_data.session
    gapped = _without(session_mocap(session), 40.0, 42.0)
    bridged = np.linspace(gapped.time_s[0], gapped.time_s[-1], len(gapped))
    moved = replace(gapped, time_s=bridged)
    refused = check_placed(moved, session, "39 prefex markers")
    assert refused is not None
    assert re.fullmatch(
        r"aligned by 39 prefex markers, its (hip flexion correlates .*|heel strikes match the "
        r"exoskeleton's within 150 ms for \d+ of \d+ right and \d+ of \d+ left strikes, out of "
        r"its own \d+ right and \d+ left \(at least half of each needed\))",
        refused.reason,
    ), refused.reason
    assert check_placed(gapped, session, "39 prefex markers") is None


MAGIC = b"XDF:"
#: A stream header chunk whose length (1) is shorter than its tag and stream id: pyxdf asks
#: Python to read -5 bytes ("read length must be non-negative or -1").
SHORT_CHUNK = MAGIC + b"\x01\x03\x02\x00\x01\x00\x00\x00<info/>"


@pytest.mark.parametrize(
    ("content", "problem"),
    [
        (SHORT_CHUNK, "damaged: a chunk's length does not fit the file (cut short or overwritten)"),
        (
            MAGIC + b"\x01\x0c\x01\x00<info><ver",
            "damaged: a stream header or the file header is not well-formed XML (line 1, "
            "column 6 of that header)",
        ),
        (
            MAGIC + b"\x08" + (1 << 62).to_bytes(8, "little") + b"\x01\x00abc",
            "damaged: a chunk's length does not fit the file (cut short or overwritten)",
        ),
    ],
)
def test_a_malformed_xdf_is_refused_in_the_users_words(
    tmp_path: Path, content: bytes, problem: str
) -> None:
    path = tmp_path / "bad.xdf"
    path.write_bytes(content)
    with pytest.raises(SessionFileError) as refused:
        read_xdf(path)
    assert str(refused.value) == f"{path}: {problem}"


def test_analyze_names_a_malformed_xdf_in_one_line(written, tmp_path: Path) -> None:
    path = tmp_path / "cut.xdf"
    path.write_bytes(SHORT_CHUNK)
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
    assert result.exit_code == 0, result.output
    skipped = [line for line in result.stderr.splitlines() if line.startswith("Skipped:")]
    assert skipped == [
        f"Skipped: {path}: damaged: a chunk's length does not fit the file (cut short or "
        "overwritten)"
    ]
    assert "read length" not in result.output


def test_the_real_eeg_stream_named_as_legs_is_refused(subject_data) -> None:
    """clock_resets.xdf's BioSemi EEG (8 unlabelled channels, 100 Hz) named as hip, knee and
    contact channels: joined on main at r = 0.01 with thousands of 'strikes'."""
    recording = read_xdf(example("clock_resets.xdf"))
    options = XdfOptions.parse(
        "BioSemi",
        "right_hip=0,left_hip=1,right_knee=2,left_knee=3,right_contact=4,left_contact=5",
    )
    with pytest.raises(SessionFileError) as refused:
        align_xdf(recording, subject_data.session, options)
    assert re.fullmatch(
        rf"{re.escape(recording.path)}: not joined to subject S1's session: its hip flexion "
        r"correlates with the exoskeleton's hip angle at r = -?0\.0\d at best \(aligned by first "
        r"heel strike \+ cross-correlation; at least 0\.5 needed\): not a recording of this "
        "walk; the report uses the motion capture recorded in the session file",
        str(refused.value),
    ), str(refused.value)
