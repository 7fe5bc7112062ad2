"""--foxglove as typed: its address, the bare flag, the missing extra, a port in use."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.errors import UsageError
from prefex_cli.live.foxglove import FoxgloveLive
from prefex_cli.session.session_settings import LiveAddress

runner = CliRunner()


@pytest.mark.parametrize(
    ("text", "host", "port"),
    [
        ("", "127.0.0.1", 8765),
        ("9000", "127.0.0.1", 9000),
        ("0", "127.0.0.1", 0),
        ("0.0.0.0:8766", "0.0.0.0", 8766),
        ("lab-pc", "lab-pc", 8765),
        ("[::1]:8800", "::1", 8800),
    ],
)
def test_the_address_given(text: str, host: str, port: int) -> None:
    assert LiveAddress.parse(text) == LiveAddress(host, port)


@pytest.mark.parametrize("text", ["abc:x", "70000", "lab-pc:-1"])
def test_a_bad_address_is_one_line(text: str) -> None:
    with pytest.raises(UsageError) as caught:
        LiveAddress.parse(text)
    expected = f"--foxglove: expected PORT (0-65535) or HOST:PORT, got {text!r}"
    assert str(caught.value) == expected


def test_bare_foxglove_takes_no_value_from_the_next_option(tmp_path: Path) -> None:
    """--foxglove alone is the default address: the option after it is still read (here the
    subject, whose error comes before any server is opened)."""
    out = tmp_path / "s.mcap"
    result = runner.invoke(
        app,
        ["session", "--out", str(out), "--foxglove", "--subject", " ", "--fast"],
    )
    assert result.exit_code == 1
    assert result.stderr.strip() == "Error: --subject: expected a non-empty subject id"
    assert not out.exists()


def test_without_the_sdk_it_says_what_to_install(tmp_path: Path) -> None:
    """The package made unimportable in a real prefex process: one line, no file."""
    out = tmp_path / "s.mcap"
    code = (
        "import sys; sys.modules['foxglove'] = None; "
        "from prefex_cli.cli.main import main; "
        f"sys.argv = ['prefex', 'session', '--fast', '--participant', 'sim:linear', "
        f"'--out', {str(out)!r}, '--foxglove=0']; main()"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 1
    assert result.stderr.strip() == (
        "Error: --foxglove: live viewing needs Foxglove's SDK, the foxglove-sdk package "
        "(pip install 'prefex[live]')"
    )
    assert not out.exists()


def test_a_port_in_use_is_one_line() -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(UsageError) as caught:
            FoxgloveLive("127.0.0.1", port)
    message = str(caught.value)
    assert message.startswith(f"--foxglove: cannot listen on 127.0.0.1:{port} (")
    assert "\n" not in message


def test_a_study_script_serves_each_session_and_validation_step(tmp_path: Path) -> None:
    """prefex run --foxglove=0: the session step and the validation step each say where."""
    demo = Path(__file__).resolve().parents[2] / "prefex_cli" / "protocols" / "demo.yaml"
    script = tmp_path / "day.yaml"
    script.write_text(
        "format_version: 1\nsubject: D1\n"
        f"protocol: {demo}\nparticipant: sim:linear\nfast: true\n"
        f"out_dir: {tmp_path / 'out'}\nsteps:\n  - session\n  - validate\n",
        encoding="utf-8",
    )
    result = subprocess.run(
        [sys.executable, "-m", "prefex_cli", "run", str(script), "--foxglove=0"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    lines = [line for line in result.stdout.splitlines() if "Foxglove live view:" in line]
    assert len(lines) == 2
    assert all(line.startswith("Foxglove live view: ws://127.0.0.1:") for line in lines)
    assert (tmp_path / "out" / "D1-session.mcap").exists()
    assert (tmp_path / "out" / "D1-validation.mcap").exists()
