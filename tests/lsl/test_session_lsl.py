"""``prefex session --lsl`` as a lab runs it: a real-clock session in a real process, received
by real LSL inlets in this process over loopback, then recorded into an XDF and analyzed."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from prefex_cli.analysis.timeline import on_session_clock
from prefex_cli.cli.app import app
from prefex_cli.log.reader import read_session
from prefex_cli.lsl.layout import TELEMETRY_CHANNELS, parse_marker, telemetry_rows
from prefex_cli.records.events import LslClock, UnknownEvent, event_message
from prefex_cli.records.session import SessionData
from tests.support.lab_recording import Host, Lab, mocap_stream, session_mocap
from tests.support.lsl_inlets import Received, connect, unique_subject
from tests.support.xdf_writer import XdfStreamData, regular_offsets, write_xdf

REPO = Path(__file__).resolve().parents[2]
PREFEX = [sys.executable, "-m", "prefex_cli"]
runner = CliRunner()


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--lsl", "--fast"], "Error: --lsl publishes in real time: drop --fast to use it"),
        (["--lsl-wait", "-1"], "Error: --lsl-wait: expected seconds >= 0, got -1"),
    ],
)
def test_lsl_options_are_checked(tmp_path: Path, options: list[str], message: str) -> None:
    result = runner.invoke(
        app,
        ["session", "--participant", "sim:power", "--out", str(tmp_path / "s.mcap"), *options],
    )
    assert result.exit_code == 1
    assert result.stderr.strip() == message
    assert not (tmp_path / "s.mcap").exists()


def record(process: subprocess.Popen[str], subject: str) -> tuple[Received, Received]:
    """What a recorder gets: both streams from before the first marker to the last sample."""
    markers_in = connect(f"prefex:{subject}:sim:markers", timeout_s=120)
    telemetry_in = connect(f"prefex:{subject}:sim:telemetry", timeout_s=120)
    markers, telemetry = Received(), Received()
    deadline = time.monotonic() + 300
    while process.poll() is None and time.monotonic() < deadline:
        markers.pull(markers_in, 0.05)
        telemetry.pull(telemetry_in, 0.0)
    quiet_since = time.monotonic()
    while time.monotonic() - quiet_since < 2.0:  # what was in flight when the outlets closed
        if markers.pull(markers_in, 0.1) + telemetry.pull(telemetry_in, 0.0):
            quiet_since = time.monotonic()
    return markers, telemetry


@pytest.mark.slow
def test_a_real_clock_session_reaches_a_recorder_and_its_xdf_aligns_exactly(
    tmp_path: Path,
) -> None:
    subject = unique_subject("L")
    out = tmp_path / "s.mcap"
    # the demo protocol cut to 2 comparisons of 3 s trials: every marker kind, in 18 s
    protocol = tmp_path / "short.yaml"
    demo = (REPO / "protocols" / "demo.yaml").read_text(encoding="utf-8")
    short = demo.replace("comparisons: 4 ", "comparisons: 2 ").replace(
        "trial_s: 5.0", "trial_s: 3.0"
    )
    assert short != demo
    protocol.write_text(short.replace("gap_s: 2.0", "gap_s: 1.0"), encoding="utf-8")
    process = subprocess.Popen(
        [
            *PREFEX,
            "session",
            "--protocol",
            str(protocol),
            "--subject",
            subject,
            "--participant",
            "sim:power",
            "--seed",
            "3",
            "--lsl",
            "--lsl-wait",
            "120",
            "--out",
            str(out),
        ],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        markers, telemetry = record(process, subject)
        stdout, stderr = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == 0, stderr
    assert "INFO" not in stderr and "LSL: a recorder is connected to both streams." in stdout
    session = read_session(out)
    mapping = next(e.data for e in session.events if isinstance(e.data, LslClock))
    lsl_minus = mapping.lsl_minus_session_s
    assert mapping.uncertainty_s < 1e-3 and mapping.session_file == "s.mcap"
    check_markers(session, markers, lsl_minus)
    check_telemetry(session, telemetry, lsl_minus)
    check_analysis(tmp_path, out, session, markers, telemetry, lsl_minus)


def check_markers(session: SessionData, markers: Received, lsl_minus: float) -> None:
    """Every event of the file, in order, stamped at its session time on LSL's clock."""
    decoded = [parse_marker(sample[0]) for sample in markers.samples]
    known = [e for e in session.events if not isinstance(e.data, UnknownEvent)]
    assert len(known) == len(session.events)
    assert [(m.kind, m.time_ns, m.data) for m in decoded if m] == [
        (e.kind, e.time_ns, event_message(e.data, None)["data"])  # type: ignore[arg-type]
        for e in known
    ]
    origin = session.metadata.origin_ns
    expected = [(e.time_ns - origin) / 1e9 + lsl_minus for e in session.events]
    np.testing.assert_allclose(markers.stamps, expected, rtol=0, atol=1e-6)
    kinds = {e.kind for e in session.events}
    assert {"session_start", "lsl_clock", "phase_start", "answer", "session_end"} <= kinds


def check_telemetry(session: SessionData, telemetry: Received, lsl_minus: float) -> None:
    """Every tick at the nominal rate, no gap, stamped as the file logs it."""
    stamps = np.array(telemetry.stamps)
    assert len(stamps) == len(session.telemetry) > 8_000  # about 18 s at 500 Hz
    np.testing.assert_allclose(np.diff(stamps), 0.002, rtol=0, atol=1e-6)
    logged = (session.telemetry_log_time_ns - session.metadata.origin_ns) / 1e9 + lsl_minus
    np.testing.assert_allclose(stamps, logged, rtol=0, atol=1e-6)
    values = np.array(telemetry.samples)
    rows = telemetry_rows(session.telemetry)
    labels = [c.label for c in TELEMETRY_CHANNELS]
    for column in ("right_hip_angle", "left_torque_command", "profile_id"):
        k = labels.index(column)
        np.testing.assert_allclose(values[:, k], rows[:, k], atol=1e-3)


def check_analysis(
    folder: Path,
    out: Path,
    session: SessionData,
    markers: Received,
    telemetry: Received,
    lsl_minus: float,
) -> None:
    """The recording as LabRecorder would write it, with a capture computer's stream of the
    simulated XSens: ``prefex analyze --xdf`` aligns it without cross-correlation, and its
    gait figures equal those from the capture the session file holds."""
    prefex_host = Host(0.0, 0.0)
    lab = Lab(lsl_minus, prefex_host, Host(-873.25, 25e-6))
    streams = [
        XdfStreamData(
            "prefex-markers",
            "Markers",
            "string",
            0.0,
            f"prefex:{session.subject}:sim:markers",
            ["event"],
            np.array(markers.stamps),
            [s[0] for s in markers.samples],
            desc={"subject": session.subject},
            offsets=regular_offsets(np.array(markers.stamps), 0.0),
        ),
        XdfStreamData(
            "prefex-telemetry",
            "Exoskeleton",
            "float32",
            500.0,
            f"prefex:{session.subject}:sim:telemetry",
            [c.label for c in TELEMETRY_CHANNELS],
            np.array(telemetry.stamps),
            np.array(telemetry.samples),
            offsets=regular_offsets(np.array(telemetry.stamps), 0.0),
        ),
        mocap_stream(session_mocap(session), lab),
    ]
    recording = write_xdf(folder / "lab.xdf", streams)
    summaries = {}
    for label, extra in (("own", []), ("xdf", ["--xdf", f"{session.subject}={recording}"])):
        report = folder / label
        result = runner.invoke(
            app, ["analyze", str(out), "--out", str(report), "--workers", "1", *extra]
        )
        assert result.exit_code == 0, result.output
        summary = json.loads((report / "summary.json").read_text())
        summaries[label] = summary["subjects"][session.subject]
    source = summaries["xdf"]["mocap_source"]
    assert f"aligned by {len(session.events)} prefex markers" in source, source
    assert "cross-correlation" not in source
    assert len(on_session_clock(session).mocap) > 1_500  # 100 Hz for about 18 s
    own, xdf = summaries["own"]["gait_agreement"], summaries["xdf"]["gait_agreement"]
    assert own and len(own) == len(xdf)
    for a, b in zip(xdf, own, strict=True):
        assert a == pytest.approx(b, abs=1e-3)  # ms: the same strikes on the same samples
