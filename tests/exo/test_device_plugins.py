"""Device plug-ins through real entry-point discovery: prefex's own (sim, tcp, hardware), the
two examples/ packages (registered by a .dist-info on the path, as pip would), unknown and
broken plug-ins, and a session, a kill -9, a --resume and a validation against each device."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from importlib.metadata import entry_points
from pathlib import Path

import numpy as np
import pytest

from prefex_cli.exo.plugins import EXOSKELETON_GROUP, HARDWARE_GROUP
from prefex_cli.log.chain import read_chain
from prefex_cli.log.reader import read_session
from prefex_cli.records.session import ExoKind
from tests.support.device_examples import (
    HARDWARE_BACKEND,
    HOST_PLUGIN,
    REPO,
    code_lines,
    example_environment,
    register_broken,
    registered,
)

DEMO = REPO / "protocols" / "demo.yaml"
SIM = ["--participant", "sim:linear", "--sim-seed", "3", "--seed", "5"]


def prefex(
    site: Path, *args: str | Path, failpoint: str | None = None
) -> subprocess.CompletedProcess[str]:
    env = example_environment(site)
    if failpoint is not None:
        env["PREFEX_FAILPOINT"] = failpoint
    return subprocess.run(
        [sys.executable, "-m", "prefex_cli", *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        cwd=site,
        timeout=120,
    )


@pytest.fixture
def site(tmp_path: Path) -> Path:
    """A folder on the path holding both examples' distribution metadata."""
    folder = tmp_path / "site"
    folder.mkdir()
    registered(folder, HOST_PLUGIN)
    registered(folder, HARDWARE_BACKEND)
    return folder


def test_prefex_registers_its_own_devices_by_entry_point() -> None:
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    for group in (EXOSKELETON_GROUP, HARDWARE_GROUP):
        installed = {point.name: point.value for point in entry_points(group=group)}
        assert project["entry-points"][group].items() <= installed.items()
    assert project["entry-points"][EXOSKELETON_GROUP] == {
        "sim": "prefex_cli.exo.builtin:open_simulator",
        "tcp": "prefex_cli.exo.builtin:open_network",
        "hardware": "prefex_cli.exo.builtin:open_hardware",
    }


def test_each_example_is_at_most_60_lines_of_code() -> None:
    assert code_lines(HOST_PLUGIN / "prefex_example_exo" / "plugin.py") <= 60
    assert code_lines(HARDWARE_BACKEND / "prefex_example_motors" / "backend.py") <= 60


def test_exo_list_shows_what_is_installed_and_who_registers_it(site: Path) -> None:
    run = prefex(site, "exo", "list")
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[0] == "prefex.exoskeletons: exoskeletons (--exo NAME[:ARG])"
    assert "  example-exo      prefex_example_exo.plugin:open_exo  (prefex-example-exo)" in lines
    assert "  sim              prefex_cli.exo.builtin:open_simulator  (prefex)" in lines
    assert (
        "  example-motors   prefex_example_motors.backend:open_backend  (prefex-example-motors)"
        in lines
    )
    hardware = lines.index(
        "prefex.hardware: hardware backends (prefex exo serve --hardware NAME[:CONFIG])"
    )
    assert (
        lines.index(
            "  walker           prefex_cli.exo.hardware.walker_backend:open_backend  (prefex)"
        )
        > hardware
    )


@pytest.mark.parametrize(
    ("exo", "message"),
    [
        (
            "nosuch",
            "Error: --exo nosuch: no plug-in named 'nosuch' is installed in prefex.exoskeletons "
            "(installed: example-exo, hardware, lab, sim, tcp; `prefex exo list` shows them)",
        ),
        (
            "lab:7",
            "Error: --exo lab: the plug-in no_such_lab_module:open_exo failed to load "
            "(ModuleNotFoundError: No module named 'no_such_lab_module')",
        ),
        (
            "hardware:nosuch:x.yaml",
            "Error: --hardware nosuch: no plug-in named 'nosuch' is installed in prefex.hardware "
            "(installed: example-motors, opensourceleg, walker; `prefex exo list` shows them)",
        ),
    ],
)
def test_an_unknown_or_broken_plugin_is_one_line(site: Path, exo: str, message: str) -> None:
    register_broken(site, EXOSKELETON_GROUP, "lab", "no_such_lab_module:open_exo")
    run = prefex(site, "session", "-p", DEMO, "--exo", exo, *SIM, "--fast", "--out", "s.mcap")
    assert run.returncode != 0
    assert run.stderr.strip() == message
    assert not (site / "s.mcap").exists()


@pytest.mark.parametrize("exo", ["example-exo", "hardware:example-motors", "hardware:walker"])
def test_session_kill_resume_and_validation_against_a_plugin(site: Path, exo: str) -> None:
    first = site / "s.mcap"
    crashed = prefex(
        site, "session", "-p", DEMO, "--exo", exo, *SIM, "--fast", "--out", first,
        failpoint="learned:2",
    )  # fmt: skip
    assert crashed.returncode == -9, crashed.stderr
    second = site / "s-2.mcap"
    resumed = prefex(site, "session", "--resume", first, "--out", second)
    assert resumed.returncode == 0, resumed.stderr
    validated = prefex(site, "validate", second, "--out", site / "v.mcap")
    assert validated.returncode == 0, validated.stderr

    chain = read_chain(second)
    assert [record.comparison for record in chain.learning] == [1, 2, 3, 4]
    for segment in chain.segments:
        assert segment.metadata.exo.kind is ExoKind.PLUGIN
        assert segment.metadata.exo.address == exo
    validation = read_session(site / "v.mcap")
    assert validation.metadata.exo.address == exo
    telemetry = validation.telemetry
    limit = validation.metadata.exo.device["torque_limit_nm"]
    assert limit == 12.0
    assert np.max(np.abs(telemetry.torque_command_nm)) <= limit
    assert np.max(np.abs(telemetry.torque_command_nm)) > 1.0  # it assisted
    steps = np.diff(telemetry.time_s)
    assert np.allclose(steps, 1 / 500, atol=1e-9)  # every tick, none dropped
    assert np.isfinite(telemetry.phase_pct).mean() > 0.9  # phase from the hip encoders
