"""Key files (keygen, mode check, content check) and the challenge-response derivations."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.exo.link import auth
from prefex_cli.exo.link.auth import KeyFileError, load_key, parse_key_text, write_key_file

posix_only = pytest.mark.skipif(os.name != "posix", reason="file modes are POSIX")


@posix_only
def test_keygen_writes_32_random_bytes_as_hex_mode_0600(tmp_path: Path) -> None:
    first, second = write_key_file(tmp_path / "a.key"), write_key_file(tmp_path / "b.key")
    assert stat.S_IMODE(first.stat().st_mode) == 0o600
    text = first.read_text(encoding="ascii")
    assert len(text) == 65 and text.endswith("\n")
    assert len(load_key(first)) == 32
    assert load_key(first) != load_key(second)


@posix_only
def test_keygen_mode_is_0600_whatever_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o000)
    try:
        path = write_key_file(tmp_path / "k.key")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600


def test_keygen_refuses_to_overwrite(tmp_path: Path) -> None:
    path = tmp_path / "k.key"
    path.write_text("precious\n")
    with pytest.raises(KeyFileError) as caught:
        write_key_file(path)
    assert str(caught.value) == (
        f"{path}: already exists; refusing to overwrite a key (delete "
        "it first or choose another --out)"
    )
    assert path.read_text() == "precious\n"


@posix_only
@pytest.mark.parametrize("mode", [0o640, 0o604, 0o644])
def test_a_key_readable_by_others_is_refused(tmp_path: Path, mode: int) -> None:
    path = write_key_file(tmp_path / "k.key")
    path.chmod(mode)
    with pytest.raises(KeyFileError) as caught:
        load_key(path)
    assert str(caught.value) == (
        f"{path}: the key file is readable by group or others (mode "
        f"{mode:04o}); run `chmod 600 {path}`"
    )


@pytest.mark.parametrize(
    "content", ["", "abc\n", "zz" * 32 + "\n", "00" * 31 + "\n", "00" * 33 + "\n"]
)
def test_wrong_content_is_refused(tmp_path: Path, content: str) -> None:
    path = tmp_path / "k.key"
    path.write_text(content)
    path.chmod(0o600)
    with pytest.raises(KeyFileError) as caught:
        load_key(path)
    length = len(content.strip())
    assert str(caught.value) == (
        f"{path}: expected 64 hexadecimal characters (a key made by "
        f"`prefex exo keygen`), got {length} characters that are not "
        "such a key"
    )


def test_binary_and_missing_files(tmp_path: Path) -> None:
    binary = tmp_path / "b.key"
    binary.write_bytes(b"\xff\xfe" * 32)
    binary.chmod(0o600)
    with pytest.raises(KeyFileError, match="got binary content"):
        load_key(binary)
    with pytest.raises(KeyFileError) as caught:
        load_key(tmp_path / "none.key")
    assert str(caught.value) == (
        f"{tmp_path / 'none.key'}: no such key file (make one with "
        f"`prefex exo keygen --out {tmp_path / 'none.key'}`)"
    )


def test_upper_case_hex_and_surrounding_space_are_fine() -> None:
    key = bytes(range(0xA0, 0xC0))
    assert parse_key_text("  " + key.hex().upper() + "\r\n") == key


@pytest.mark.parametrize(
    ("key", "distinct"),
    [
        (bytes(32), 1),  # all zero
        (b"\xff" * 32, 1),
        (bytes(range(8)) * 4, 8),  # a short pattern repeated
        (bytes(range(15)) + bytes(17), 15),  # one value short of the rule
    ],
)
def test_a_weak_key_is_refused_in_one_line(tmp_path: Path, key: bytes, distinct: int) -> None:
    path = tmp_path / "weak.key"
    path.write_text(key.hex() + "\n")
    path.chmod(0o600)
    with pytest.raises(KeyFileError) as caught:
        load_key(path)
    values = "value" if distinct == 1 else "values"
    assert str(caught.value) == (
        f"{path}: a weak key ({distinct} distinct byte {values} among its 32, at least 16 "
        "expected); make a random one with `prefex exo keygen`"
    )


def test_sixteen_distinct_bytes_are_enough() -> None:
    key = bytes(range(16)) * 2
    assert parse_key_text(key.hex()) == key


def test_keygen_never_makes_a_weak_key(tmp_path: Path) -> None:
    for index in range(200):
        key = load_key(write_key_file(tmp_path / f"{index}.key"))
        assert len(set(key)) >= auth.MIN_DISTINCT_BYTES


@posix_only
@pytest.mark.parametrize(
    "command",
    [
        ["exo", "serve"],
        ["session", "--exo", "tcp://127.0.0.1:9", "--participant", "sim:power", "--out", "s.mcap"],
    ],
)
def test_the_commands_refuse_an_all_zero_key(tmp_path: Path, command: list[str]) -> None:
    path = tmp_path / "zero.key"
    path.write_text("00" * 32 + "\n")
    path.chmod(0o600)
    result = subprocess.run(
        [sys.executable, "-m", "prefex_cli", *command, "--key-file", str(path)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 1
    assert result.stderr.replace("\n", " ").strip() == (
        f"Error: {path}: a weak key (1 distinct byte value among its 32, at least 16 "
        "expected); make a random one with `prefex exo keygen`"
    )
    assert not (tmp_path / "s.mcap").exists()


def test_derived_keys_and_proofs_differ_and_depend_on_both_nonces() -> None:
    key = bytes(range(32))
    nonce_a, nonce_b, nonce_c = b"a" * 32, b"b" * 32, b"c" * 32
    keys = auth.session_keys(key, nonce_a, nonce_b)
    values = {
        auth.hello_key(key),
        keys.host_to_device,
        keys.device_to_host,
        auth.session_keys(key, nonce_a, nonce_c).host_to_device,
        auth.session_keys(key, nonce_c, nonce_b).host_to_device,
        auth.session_keys(bytes(32), nonce_a, nonce_b).host_to_device,
    }
    assert len(values) == 6
    digest = auth.transcript(b"hello", b"device hello")
    assert auth.host_proof(key, digest) != auth.device_proof(key, digest)
    assert auth.proofs_match(auth.host_proof(key, digest), auth.host_proof(key, digest))
    assert not auth.proofs_match(auth.host_proof(key, digest), auth.device_proof(key, digest))


def test_cli_keygen(tmp_path: Path) -> None:
    runner = CliRunner()
    path = tmp_path / "lab.key"
    result = runner.invoke(app, ["exo", "keygen", "--out", str(path)])
    assert result.exit_code == 0, result.output
    assert f"Wrote a new key to {path} (mode 0600)" in result.output
    again = runner.invoke(app, ["exo", "keygen", "--out", str(path)])
    assert again.exit_code == 1
    assert "Error: " in again.output and "refusing to overwrite a key" in again.output
