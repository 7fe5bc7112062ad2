"""The pre-shared key and the mutual challenge-response (docs/wire-protocol.md, section 5).

Key file: 64 hexadecimal characters (32 random bytes) and a newline, mode 0600, made by
``prefex exo keygen``. From the key K and the two 32-byte nonces (Nh from the host's HELLO,
Nd from the device's DEVICE_HELLO), with HMAC = HMAC-SHA256 and ``||`` concatenation:

    K_hello = HMAC(K, "prefex-wire-1 hello")                    tags HELLO, DEVICE_HELLO and
                                                                any ERROR before AUTH
    K_hd    = HMAC(K, "prefex-wire-1 host-to-device" || Nh || Nd)    tags host frames from AUTH on
    K_dh    = HMAC(K, "prefex-wire-1 device-to-host" || Nh || Nd)    tags device frames from AUTH on
    T       = SHA-256(HELLO frame || DEVICE_HELLO frame)        the transcript, whole frames
    P_host  = HMAC(K, "prefex-wire-1 host proof" || T)          sent by the host in AUTH
    P_dev   = HMAC(K, "prefex-wire-1 device proof" || T)        sent by the device in AUTH

Fresh nonces on both sides make every session's keys and proofs new, so nothing recorded
from one connection is accepted on another; the directional keys stop a frame being reflected
back to its sender.

A key must be one that nobody guesses: fewer than ``MIN_DISTINCT_BYTES`` (16) distinct byte
values among its 32 refuses it (all zeros, a repeated pattern, a counter of a few values). 32
bytes from a CSPRNG have about 30 distinct values; fewer than 16 happens with probability
below 1e-20, and ``generate_key`` draws again if it ever does.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import stat
from dataclasses import dataclass
from pathlib import Path

from ...errors import UsageError
from ...files import input_problem

KEY_BYTES = 32
MIN_DISTINCT_BYTES = 16
_LABEL = b"prefex-wire-1 "


class KeyFileError(UsageError):
    """A key file is missing, unreadable, too widely readable, or not a key."""

    def __init__(self, path: Path | str, problem: str) -> None:
        self.path = str(path)
        super().__init__(f"{path}: {problem}")


@dataclass(frozen=True)
class SessionKeys:
    """The two directional frame keys of one connection."""

    host_to_device: bytes
    device_to_host: bytes


def generate_key() -> bytes:
    """32 bytes from the CSPRNG, never a weak key (see the module doc)."""
    while True:
        key = secrets.token_bytes(KEY_BYTES)
        if key_is_strong(key):
            return key


def key_is_strong(key: bytes) -> bool:
    return len(set(key)) >= MIN_DISTINCT_BYTES


def new_nonce() -> bytes:
    return secrets.token_bytes(32)


def write_key_file(path: Path | str) -> Path:
    """Write a new random key to ``path`` (hex, mode 0600); refuse to overwrite anything."""
    target = Path(path)
    try:
        descriptor = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise KeyFileError(
            target,
            "already exists; refusing to overwrite a key (delete it first or choose another --out)",
        ) from None
    except OSError as exc:
        raise KeyFileError(target, f"cannot create the key file ({exc.strerror})") from None
    with os.fdopen(descriptor, "w", encoding="ascii") as handle:
        if hasattr(os, "fchmod"):
            os.fchmod(handle.fileno(), 0o600)  # the umask could have removed owner bits
        handle.write(generate_key().hex() + "\n")
    return target


def load_key(path: Path | str) -> bytes:
    """The 32-byte key in ``path``; KeyFileError if group/other may read it or it is not a key."""
    source = Path(path)
    problem = input_problem(source, cap_bytes=4096)
    if problem is not None and problem != "no such file":
        raise KeyFileError(source, f"the key file {problem}")
    try:
        info = source.stat()
        text = source.read_text(encoding="ascii")
    except FileNotFoundError:
        raise KeyFileError(
            source, f"no such key file (make one with `prefex exo keygen --out {source}`)"
        ) from None
    except UnicodeDecodeError:
        raise KeyFileError(
            source,
            "expected 64 hexadecimal characters (a key made by "
            "`prefex exo keygen`), got binary content",
        ) from None
    except OSError as exc:
        raise KeyFileError(source, f"cannot read the key file ({exc.strerror})") from None
    if os.name == "posix" and info.st_mode & 0o077:
        mode = stat.S_IMODE(info.st_mode)
        raise KeyFileError(
            source,
            f"the key file is readable by group or others (mode "
            f"{mode:04o}); run `chmod 600 {source}`",
        )
    return parse_key_text(text, source)


def parse_key_text(text: str, source: Path | str = "<key>") -> bytes:
    stripped = text.strip()
    try:
        key = bytes.fromhex(stripped)
    except ValueError:
        key = b""
    if len(stripped) != 2 * KEY_BYTES or len(key) != KEY_BYTES:
        raise KeyFileError(
            source,
            "expected 64 hexadecimal characters (a key made by "
            f"`prefex exo keygen`), got {len(stripped)} characters that are "
            "not such a key",
        )
    if not key_is_strong(key):
        distinct = len(set(key))
        raise KeyFileError(
            source,
            f"a weak key ({distinct} distinct byte value{'' if distinct == 1 else 's'} among "
            f"its {KEY_BYTES}, at least {MIN_DISTINCT_BYTES} expected); make a random one "
            "with `prefex exo keygen`",
        )
    return key


def _mac(key: bytes, *parts: bytes) -> bytes:
    return hmac.new(key, b"".join(parts), hashlib.sha256).digest()


def hello_key(key: bytes) -> bytes:
    return _mac(key, _LABEL, b"hello")


def session_keys(key: bytes, host_nonce: bytes, device_nonce: bytes) -> SessionKeys:
    return SessionKeys(
        host_to_device=_mac(key, _LABEL, b"host-to-device", host_nonce, device_nonce),
        device_to_host=_mac(key, _LABEL, b"device-to-host", host_nonce, device_nonce),
    )


def transcript(host_hello_frame: bytes, device_hello_frame: bytes) -> bytes:
    return hashlib.sha256(host_hello_frame + device_hello_frame).digest()


def host_proof(key: bytes, transcript_hash: bytes) -> bytes:
    return _mac(key, _LABEL, b"host proof", transcript_hash)


def device_proof(key: bytes, transcript_hash: bytes) -> bytes:
    return _mac(key, _LABEL, b"device proof", transcript_hash)


def proofs_match(expected: bytes, received: bytes) -> bool:
    """Constant-time comparison (a timing side channel must not leak the proof)."""
    return hmac.compare_digest(expected, received)
