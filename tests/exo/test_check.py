"""``prefex exo check``: its measurements on hand-computed telemetry, its report, its one-line
errors, the reference device passing it, and every planted fault caught by a named line.

The devices are real processes on loopback (``prefex exo serve``, or the reference device with
one fault switched on, tests/support/faulty_device.py); the checks are the real command.
"""

from __future__ import annotations

import json
import math
import re
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from prefex_cli.exo.check import measure
from prefex_cli.exo.check.in_process import unchecked_profile
from prefex_cli.exo.check.probe import WireProbe, try_wrong_key, try_wrong_proof
from prefex_cli.exo.check.run import CheckSettings, run_check
from prefex_cli.exo.check.target import in_process
from prefex_cli.exo.check.verdicts import CheckReport, Item, Verdict
from prefex_cli.exo.link.auth import write_key_file
from prefex_cli.exo.plugins import EXOSKELETON_GROUP, installed
from prefex_cli.profiles import TorqueProfile
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.session.device_spec import device_spec
from tests.support.faulty_device import CAUGHT_BY, FAULTS, FaultyDevice
from tests.support.study_day import prefex

# --- the measurements, on hand-computed inputs -------------------------------------------------


def test_batch_rate_counts_the_samples_after_the_first_batch_over_the_host_time() -> None:
    # batches of 5 at 0, 10, 20 ms: 10 samples after the first batch in 20 ms = 500 Hz
    receipt = np.repeat([0.0, 0.01, 0.02], 5)
    assert measure.batch_rate_hz(receipt) == pytest.approx(500.0, rel=1e-12)
    assert math.isnan(measure.batch_rate_hz(np.zeros(5)))


def test_missing_samples_are_the_gaps_in_the_index_and_a_wrap_is_no_gap() -> None:
    assert measure.missing_samples(np.array([1, 2, 5, 6, 8])) == 3
    assert measure.missing_samples(np.array([2**32 - 2, 2**32 - 1, 0, 1])) == 0


def test_arrival_spread_is_how_late_beyond_the_earliest() -> None:
    device = np.arange(100) * 0.002
    receipt = device + 0.001
    receipt[50] += 0.3  # one sample 300 ms late
    spread = measure.arrival_spread(receipt, device)
    assert spread.max_s == pytest.approx(0.3, abs=1e-12)
    assert spread.p99_s == pytest.approx(0.003, abs=1e-9)  # numpy's linear p99 of 99 x 0, 0.3


def test_largest_slope_is_taken_over_consecutive_samples_in_the_window_only() -> None:
    device = np.arange(10) * 0.002
    index = np.arange(10)
    torque = np.zeros((10, 2))
    torque[4:, 1] = 1.0  # a 1 Nm step on the left leg between samples 3 and 4: 500 Nm/s
    slope = measure.largest_slope(device, index, torque, 0.0, 1.0)
    assert (slope.nm_per_s, slope.leg, slope.device_s) == (pytest.approx(500.0), 1, 0.008)
    assert measure.largest_slope(device, index, torque, 0.01, 1.0).nm_per_s == 0.0
    index[4:] += 1  # a gap between 3 and 4: not neighbours, no slope there
    assert measure.largest_slope(device, index, torque, 0.0, 1.0).nm_per_s == 0.0


def test_time_to_zero_is_the_first_sample_from_which_the_torque_stays_zero() -> None:
    device = np.arange(0, 0.5, 0.01)
    torque = np.zeros((len(device), 2))
    torque[:10, 0] = 6.0
    torque[10:18, 0] = np.linspace(5, 1, 8)  # ramping down from 0.10 s
    torque[19, 0] = 0.5  # back up once at 0.19 s: zero only from 0.20 s
    result = measure.time_to_zero(device, torque, 0.095, 0.45)
    assert result.torque_before_nm == 6.0
    assert result.after_s == pytest.approx(0.20 - 0.095)
    torque[-1, 1] = -2.0  # not zero at the end of the window
    assert measure.time_to_zero(device, torque, 0.095, 0.5).after_s is None


def test_phase_quality_measures_the_phase_at_heel_strikes_and_between_the_legs() -> None:
    t = np.arange(0, 3.3, 0.002)
    right = (t / 1.1 * 100.0) % 100.0
    left = (right + 50.0) % 100.0
    phase = np.stack([right, left], axis=1)
    heel = np.stack([np.diff(right, prepend=-1.0) < 0, np.diff(left, prepend=49.0) < 0], axis=1)
    good = measure.phase_quality(phase, heel)
    assert good.strikes == (2, 3)
    assert good.worst_at_strike_pct < 0.2
    assert good.legs_apart_pct == pytest.approx(50.0, abs=1e-9)
    late = measure.phase_quality((phase + 30.0) % 100.0, heel)
    assert late.worst_at_strike_pct == pytest.approx(30.0, abs=0.2)


# --- the report -----------------------------------------------------------------------------


def test_report_lines_json_and_verdict() -> None:
    items = (
        Item("rate", "telemetry rate", "500.0 Hz", "500 Hz +/- 2%", Verdict.PASS),
        Item("limit", "torque limit", "15 Nm", "<= 12 Nm", Verdict.FAIL, "torque reached 15 Nm"),
        Item("reconnect", "reconnection", "-", "within 1 s", Verdict.NOT_RUN, "link lost"),
    )
    report = CheckReport("tcp://x:1", "dev", "p", True, 2.5, items)
    assert not report.passed
    assert report.failures == [
        "FAIL torque limit: torque reached 15 Nm",
        "not run reconnection: link lost",
    ]
    data = report.to_json()
    assert data["passed"] is False
    assert [i["verdict"] for i in data["items"]] == ["pass", "FAIL", "not run"]
    assert (
        report.summary() == "dev FAILED (2 of 3 items): 1 of 3 items within the contract, in 2.5 s"
    )


# --- one-line errors ----------------------------------------------------------------------


def test_an_unknown_target_is_one_line() -> None:
    run = prefex("exo", "check", "serial:/dev/ttyUSB0")
    assert run.returncode != 0
    names = ", ".join(info.name for info in installed(EXOSKELETON_GROUP))  # a lab's too
    assert run.stderr.strip() == (
        "Error: TARGET serial: no plug-in named 'serial' is installed in prefex.exoskeletons "
        f"(installed: {names}; `prefex exo list` shows them)"
    )


def test_a_network_target_without_a_key_is_one_line() -> None:
    run = prefex("exo", "check", "tcp://127.0.0.1:9")
    assert run.returncode != 0
    assert run.stderr.strip() == (
        "Error: --key-file: checking a networked device needs its pre-shared key file"
    )


def test_an_unreachable_device_is_one_line(tmp_path: Path) -> None:
    key = write_key_file(tmp_path / "lab.key")
    run = prefex("exo", "check", "tcp://127.0.0.1:9", "--key-file", key)
    assert run.returncode == 1
    lines = [line for line in run.stderr.splitlines() if line.startswith("Error:")]
    assert lines == [
        "Error: cannot reach the exoskeleton at tcp://127.0.0.1:9 (connection refused)"
    ]


def test_checking_with_another_key_fails_authentication_and_runs_nothing_else(
    tmp_path: Path,
) -> None:
    device_key = write_key_file(tmp_path / "device.key")
    other_key = write_key_file(tmp_path / "other.key")
    with FaultyDevice(None, device_key) as device:
        out = tmp_path / "check.json"
        run = prefex("exo", "check", device.address, "--key-file", other_key, "--json", out)
    assert run.returncode == 1
    report = json.loads(out.read_text())
    assert report["failures"][0] == (
        f"FAIL authentication: cannot connect: the exoskeleton at "
        f"{device.address} does not share this key (its reply failed the HMAC check; check "
        "--key-file on both sides)"
    )
    assert [i["verdict"] for i in report["items"]] == ["FAIL"] + ["not run"] * 13
    assert report["items"][0]["measured"] == (
        "wrong key: an answer this key cannot verify; wrong proof: an answer this key cannot verify"
    )


# --- the probe against the in-process reference device ----------------------------------


def test_the_probe_is_refused_a_wrong_key_and_a_wrong_proof_and_accepted_with_its_key() -> None:
    from prefex_cli.exo.server.server import DeviceServer

    key = bytes(range(32))
    server = DeviceServer(device_spec(ProtocolSpec()), key).start()
    try:
        assert try_wrong_key(server.address, key).answer == "ERROR BAD_TAG"
        assert try_wrong_proof(server.address, key).answer == "ERROR AUTH_FAILED"
        probe = WireProbe(server.address, key)
        try:
            assert probe.wait_until(lambda sample: True, 5.0)
            assert probe.device.device_name == "prefex reference eWalk"
        finally:
            probe.close()
    finally:
        server.stop()


def test_unchecked_profile_hands_the_device_what_prefex_would_refuse() -> None:
    profile = unchecked_profile(7, (1.0, 12.0, math.nan, 2.0, 58.0, 0.0))
    assert profile.id == 7
    assert profile.features[:2] == (1.0, 12.0) and math.isnan(profile.features[2])
    assert unchecked_profile(3, (1.0, 12.0, 15.0, 2.0, 58.0, 12.0)) == TorqueProfile(
        (1.0, 12.0, 15.0, 2.0, 58.0, 12.0), 3
    )


# --- whole checks against real device processes -----------------------------------------

#: what the line naming each planted fault must say
NAMED: dict[str, str] = {
    "ignores_watchdog": r"FAIL heartbeat watchdog: torque up to .* never zero .*the device "
    r"ignores the watchdog",
    "steps_torque": r"FAIL profile change: the torque stepped: \d+ Nm/s on the (right|left) leg",
    "exceeds_limit": r"FAIL torque limit: torque reached 15\.00 Nm, above the 12 Nm commanded",
    "drops_telemetry": r"FAIL telemetry complete: \d+ samples missing",
    "stalls_loop": r"FAIL telemetry jitter: samples arrive up to (3\d\d|[4-9]\d\d) ms late",
    "slow_safe_stop": r"FAIL safe stop: torque reached zero \d+ ms after SAFE_STOP "
    r".*more than 100 ms",
    "accepts_invalid_profile": r"FAIL invalid profile: not refused with INVALID_PROFILE: peak "
    r"torque above the limit \(ACK\)",
    "wrong_phase": r"FAIL gait phase: wrong phase: the phase at a heel strike is "
    r"(2[7-9]|3[0-3])\.\d %GC from 0",
    "accepts_wrong_proof": r"FAIL authentication: the device accepted a host with a wrong proof",
    "armed_after_drop": r"FAIL reconnection: the device was still armed on the new connection",
}


def _check(fault: str | None, key: Path, out: Path) -> tuple[int, str, dict, float]:
    with FaultyDevice(fault, key) as device:
        started = time.monotonic()
        run = prefex("exo", "check", device.address, "--key-file", key, "--quick", "--json", out)
        took = time.monotonic() - started
    return run.returncode, run.stdout, json.loads(out.read_text()), took


def test_the_reference_device_passes_every_item(tmp_path: Path) -> None:
    key = write_key_file(tmp_path / "lab.key")
    code, stdout, report, took = _check(None, key, tmp_path / "check.json")
    assert code == 0, stdout
    assert report["passed"] is True
    assert report["device"] == "prefex reference eWalk"
    assert [i["verdict"] for i in report["items"]] == ["pass"] * 14
    assert {i["key"] for i in report["items"]} >= set(CAUGHT_BY.values())
    assert "prefex reference eWalk passed: 14 of 14 items within the contract" in stdout
    assert took < 30.0


@pytest.mark.slow
def test_every_planted_fault_is_caught_by_a_line_naming_it(tmp_path: Path) -> None:
    """Ten faults, four checks at a time (about 40 s on two cores)."""
    key = write_key_file(tmp_path / "lab.key")
    with ThreadPoolExecutor(max_workers=4) as pool:
        runs = dict(
            zip(
                FAULTS,
                pool.map(lambda f: _check(f, key, tmp_path / f"{f}.json"), FAULTS),
                strict=True,
            )
        )
    assert set(NAMED) == set(FAULTS)
    for fault, (code, stdout, report, _) in runs.items():
        assert code == 1, f"{fault}: {stdout}"
        assert report["passed"] is False
        failed = {i["key"] for i in report["items"] if i["verdict"] != "pass"}
        assert CAUGHT_BY[fault] in failed, f"{fault}: {stdout}"
        assert re.search(NAMED[fault], stdout), f"{fault}: {stdout}"


def test_a_host_reconnecting_before_the_device_noticed_the_drop_finds_it_safe() -> None:
    """Found by the check: the device's sender noticed a reset link (and freed the device)
    before its reader stopped the motor, so a host reconnecting at once found it still
    assisting. Here the reader is held back 0.5 s: the new host must find the device SAFE and
    the torque falling, not the old host's assistance."""
    from prefex_cli.exo.link.messages import Assist, DeviceState, Empty, SetProfile
    from prefex_cli.exo.link.wire import MessageType
    from prefex_cli.exo.server.server import DeviceServer

    protocol = ProtocolSpec()
    key = bytes(range(32))
    server = DeviceServer(device_spec(protocol), key).start()
    original_end = server._end

    def slow_end(*args: object) -> None:
        time.sleep(0.5)
        original_end(*args)  # type: ignore[arg-type]

    server._end = slow_end  # type: ignore[assignment]
    try:
        first = WireProbe(server.address, key)
        assert first.command(Empty(), MessageType.REARM).acked
        assert first.command(SetProfile(1, (10.0, 12.0, 15.0, 10.0, 58.0, 15.0))).acked
        assert first.command(Assist(True)).acked
        assert first.wait_until(lambda s: float(np.abs(s["torque_command_nm"]).max()) > 5, 5.0)
        first.close(abort=True)
        deadline = time.monotonic() + 5.0
        second = None
        while second is None:
            try:
                second = WireProbe(server.address, key)
            except Exception:
                assert time.monotonic() < deadline, "no reconnection within 5 s"
                time.sleep(0.01)
        try:
            assert second.wait_until(lambda s: True, 2.0)
            assert second.states[0][1].state is DeviceState.SAFE
            assert server.device.state is DeviceState.SAFE
        finally:
            second.close()
    finally:
        server.stop()


# --- the in-process route (sim; a host plug-in's) ----------------------------------------


def test_sim_in_process_passes_with_the_wire_items_not_applicable(tmp_path: Path) -> None:
    run = prefex("exo", "check", "sim", "--quick", "--json", tmp_path / "sim.json")
    assert run.returncode == 0, run.stdout
    report = json.loads((tmp_path / "sim.json").read_text())
    verdicts = {i["key"]: i["verdict"] for i in report["items"]}
    assert {k for k, v in verdicts.items() if v == "n/a"} == {"auth", "watchdog", "reconnect"}
    assert {v for k, v in verdicts.items() if k not in ("auth", "watchdog", "reconnect")} == {
        "pass"
    }
    assert "passed: 11 of 11 items within the contract (3 not applicable)" in run.stdout


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:divide by zero")  # it runs the zero-rise-time profile
def test_an_in_process_device_that_steps_and_trusts_the_host_is_caught() -> None:
    """An Exoskeleton object (the route of a host plug-in) without ramps, rate limit or
    profile validation: the check fails it on both steps and on invalid profiles."""
    from prefex_cli.clock import RealClock
    from prefex_cli.exo.sim.simulated import RealTimeDriver, SimulatedExo

    protocol = ProtocolSpec()
    exo = SimulatedExo(device_spec(protocol), RealClock())
    exo.controller.safety = replace(exo.controller.safety, ramp_s=1e-6)
    exo.controller._step_nm = math.inf
    exo.controller.validate_profile = lambda profile: None  # type: ignore[method-assign]
    driver = RealTimeDriver(exo).start()
    target = in_process("broken", (exo, driver.stop))
    try:
        report = run_check(target, device_spec(protocol), CheckSettings(quick=True))
    finally:
        target.close()
    in_process_failed = {i.key for i in report.items if i.verdict is Verdict.FAIL}
    assert {"step_profile", "step_assist", "invalid"} <= in_process_failed
    assert any(
        line.startswith("FAIL profile change: the torque stepped") for line in report.failures
    )


@pytest.mark.slow
def test_a_device_that_went_safe_on_its_own_is_re_armed_once_with_a_note() -> None:
    """As when the checking host stalls past the watchdog: the run goes on, and says so."""
    import threading

    from prefex_cli.clock import RealClock
    from prefex_cli.exo.sim.simulated import RealTimeDriver, SimulatedExo

    protocol = ProtocolSpec()
    exo = SimulatedExo(device_spec(protocol), RealClock())
    driver = RealTimeDriver(exo).start()
    timer = threading.Timer(1.2, exo.safe_stop)  # during the steady stretch, before any window
    target = in_process("sim", (exo, driver.stop))
    try:
        timer.start()
        report = run_check(target, device_spec(protocol), CheckSettings(quick=True))
    finally:
        timer.cancel()
        target.close()
    assert report.passed, report.text()
    assert report.notes == (
        "the device went SAFE on its own (safe) while it should have been assisting; the check "
        "re-armed it (a host stalled for 300 ms makes a correct device do this: run the check "
        "on a quiet host)",
    )
