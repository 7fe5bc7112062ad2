"""The opensourceleg hardware backend: its YAML (everywhere), and with the library installed
(CI's own environment for the extra: opensourceleg pins numpy<2) the whole device path through
the library's actuator classes in offline mode, the simulated walker feeding their encoders: a
session, a kill -9, a --resume and a validation."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from prefex_cli.clock import VirtualClock
from prefex_cli.errors import ProtocolError
from prefex_cli.exo.hardware.backend import HardwareContext
from prefex_cli.exo.hardware.kit import HardwareExo
from prefex_cli.exo.hardware.opensourceleg_backend import LegConfig, read_config
from prefex_cli.log.chain import read_chain
from prefex_cli.log.reader import read_session
from prefex_cli.profiles import TorqueProfile
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.session.device_spec import device_spec
from tests.support.device_examples import REPO

DEMO = REPO / "protocols" / "demo.yaml"
LEGS = """\
offline: true
walker: true
legs:
  right: {actuator: DephyActuator, port: /dev/ttyACM0, gear_ratio: 9.0, direction: 1,
          encoder: walker}
  left: {actuator: MoteusActuator, can_id: 2, bus: 1, gear_ratio: 9.0, direction: -1,
         encoder: walker, offset_deg: 2.0}
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "legs.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def test_the_yaml_names_each_legs_actuator(tmp_path: Path) -> None:
    config = read_config(write(tmp_path, LEGS))
    assert config.offline and config.walker
    assert config.log_dir == tmp_path / "."
    assert config.legs[0] == LegConfig("DephyActuator", gear_ratio=9.0, encoder="walker")
    assert config.legs[1] == LegConfig(
        "MoteusActuator", can_id=2, bus=1, direction=-1, encoder="walker", offset_deg=2.0
    )


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            ("DephyActuator", "Dephy"),
            "legs.right.actuator: expected one of DephyActuator, DephyLegacyActuator, "
            "MoteusActuator, TMotorServoActuator, got 'Dephy'",
        ),
        (("direction: -1", "direction: 2"), "legs.left.direction: expected 1 or -1, got 2"),
        (("gear_ratio: 9.0, d", "gear_ratio: 0, d"), "legs.right.gear_ratio: expected a positive"),
        (("offline: true", "offline: false"), "walker: expected false unless offline: true"),
        (("encoder: walker}", "encodr: walker}"), "legs.right.encodr: unknown key"),
    ],
)
def test_a_bad_yaml_is_one_line_naming_the_key(
    tmp_path: Path, change: tuple[str, str], message: str
) -> None:
    path = write(tmp_path, LEGS.replace(*change, 1))
    with pytest.raises(ProtocolError) as refused:
        read_config(path)
    assert str(path) in str(refused.value)
    assert message in str(refused.value)
    assert "\n" not in str(refused.value)


def test_offline_library_path_feeds_the_walker_and_keeps_the_limit(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("opensourceleg")
    from prefex_cli.exo.hardware.opensourceleg_backend import open_backend

    monkeypatch.chdir(tmp_path)
    spec = device_spec(ProtocolSpec())
    clock = VirtualClock()
    backend = open_backend(str(write(tmp_path, LEGS)), HardwareContext(spec, clock, 1))
    assert [type(a).__name__ for a in backend.actuators] == [
        "OfflineDephyActuator",
        "OfflineMoteusActuator",
    ]
    sent: list[tuple[str, float]] = []
    for actuator in backend.actuators:  # the library's own set_output_torque (offline stub)

        def recorded(value: float, tag: str = actuator.tag, f: Any = actuator.set_output_torque):
            sent.append((tag, value))
            f(value)

        actuator.set_output_torque = recorded
    exo = HardwareExo(spec, clock, backend)
    exo.set_profile(TorqueProfile((12.0, 12.0, 15.0, 12.0, 58.0, 15.0), id=1))
    exo.set_assistance(True)
    clock.advance(6.0)
    telemetry = exo.read_telemetry()
    # the walker's angles came back through the library's output_position, direction and
    # offset undone: the same subject as the walker backend
    assert backend.walker is not None
    expected = backend.walker.hip_flexion_deg(telemetry.time_s)
    np.testing.assert_allclose(telemetry.hip_angle_deg, expected, atol=1e-9)
    assert np.isfinite(telemetry.phase_pct[1500:]).all()
    right = np.array([value for tag, value in sent if tag == "right"])
    left = np.array([value for tag, value in sent if tag == "left"])
    np.testing.assert_allclose(right[-len(telemetry) :], telemetry.torque_command_nm[:, 0])
    np.testing.assert_allclose(left[-len(telemetry) :], -telemetry.torque_command_nm[:, 1])
    assert 11.0 < np.abs(telemetry.torque_command_nm).max() <= 12.0
    exo.close()
    # torque_sensor: false: the command stands in for the measurement
    np.testing.assert_array_equal(telemetry.torque_measured_nm, telemetry.torque_command_nm)


def test_session_kill_resume_and_validation_through_opensourceleg(tmp_path: Path) -> None:
    pytest.importorskip("opensourceleg")
    legs = write(tmp_path, LEGS)
    exo = f"hardware:opensourceleg:{legs}"
    first, second = tmp_path / "s.mcap", tmp_path / "s-2.mcap"

    def prefex(*args: str | Path, failpoint: str | None = None) -> subprocess.CompletedProcess[str]:
        import os

        env = {k: v for k, v in os.environ.items() if k != "PREFEX_FAILPOINT"}
        if failpoint:
            env["PREFEX_FAILPOINT"] = failpoint
        return subprocess.run(
            [sys.executable, "-m", "prefex_cli", *map(str, args)],
            capture_output=True, text=True, env=env, cwd=tmp_path, timeout=180,
        )  # fmt: skip

    sim = ["--participant", "sim:linear", "--sim-seed", "3", "--seed", "5"]
    crashed = prefex(
        "session", "-p", DEMO, "--exo", exo, *sim, "--fast", "--out", first, failpoint="learned:2"
    )
    assert crashed.returncode == -9, crashed.stderr
    resumed = prefex("session", "--resume", first, "--out", second)
    assert resumed.returncode == 0, resumed.stderr
    validated = prefex("validate", second, "--out", tmp_path / "v.mcap")
    assert validated.returncode == 0, validated.stderr
    chain = read_chain(second)
    assert [record.comparison for record in chain.learning] == [1, 2, 3, 4]
    assert {segment.metadata.exo.address for segment in chain.segments} == {exo}
    validation = read_session(tmp_path / "v.mcap")
    assert validation.metadata.exo.device["name"] == (
        "opensourceleg DephyActuator/MoteusActuator (offline)"
    )
    assert np.abs(validation.telemetry.torque_command_nm).max() <= 12.0
