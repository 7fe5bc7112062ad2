"""The worked example of docs/wire-protocol.md, generated from the real encoder.

``python -m tests.support.wire_example`` prints the Markdown block that sits between the
``example:begin`` and ``example:end`` markers of the document; tests/exo/test_wire.py checks
that the document still holds exactly this text, so the example never goes stale.
"""

from __future__ import annotations

import numpy as np

from prefex_cli.exo.link import auth
from prefex_cli.exo.link.capabilities import device_hello
from prefex_cli.exo.link.messages import (
    SAMPLE_DTYPE,
    Auth,
    Hello,
    Message,
    SetProfile,
    Telemetry,
    encode_message,
)
from prefex_cli.exo.link.wire import FrameEncoder
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.session.device_spec import device_spec

EXAMPLE_KEY = bytes(range(32))
EXAMPLE_HOST_NONCE = bytes(range(0x10, 0x30))
EXAMPLE_DEVICE_NONCE = bytes(range(0xA0, 0xC0))


def hex_dump(data: bytes) -> str:
    """16 bytes a line, offset first, a gap after 8 bytes."""
    lines = []
    for start in range(0, len(data), 16):
        chunk = data[start : start + 16]
        left = " ".join(f"{b:02x}" for b in chunk[:8])
        right = " ".join(f"{b:02x}" for b in chunk[8:])
        lines.append(f"{start:04x}  {left}  {right}".rstrip())
    return "\n".join(lines)


def _frame(encoder: FrameEncoder, message: Message) -> bytes:
    message_type, payload = encode_message(message)
    return encoder.encode(message_type, payload)


def example_frames() -> dict[str, bytes]:
    """Every value of the example, by name (frames and derived keys)."""
    key = EXAMPLE_KEY
    hello_key = auth.hello_key(key)
    host, device = FrameEncoder(hello_key), FrameEncoder(hello_key)
    hello = _frame(host, Hello(EXAMPLE_HOST_NONCE, "prefex"))
    device_hello_frame = _frame(
        device,
        device_hello(
            device_spec(ProtocolSpec()), "prefex reference eWalk", EXAMPLE_DEVICE_NONCE, 12.5
        ),
    )
    keys = auth.session_keys(key, EXAMPLE_HOST_NONCE, EXAMPLE_DEVICE_NONCE)
    digest = auth.transcript(hello, device_hello_frame)
    host.key, device.key = keys.host_to_device, keys.device_to_host
    host_auth = _frame(host, Auth(auth.host_proof(key, digest)))
    device_auth = _frame(device, Auth(auth.device_proof(key, digest)))
    profile = _frame(host, SetProfile(7, (6.5, 12.0, 15.5, 7.0, 58.0, 12.5)))
    sample = np.zeros(1, dtype=SAMPLE_DTYPE)
    sample[0] = (
        6250,
        1,
        12.5,
        (20.5, -10.25),
        (-45.0, 60.0),
        (-6.5, 3.0),
        (-6.25, 2.75),
        (0.0, 50.0),
        1.0,
        7,
    )
    telemetry = _frame(device, Telemetry(sample))
    return {
        "K_hello": hello_key,
        "K_hd": keys.host_to_device,
        "K_dh": keys.device_to_host,
        "T": digest,
        "P_host": auth.host_proof(key, digest),
        "P_dev": auth.device_proof(key, digest),
        "HELLO": hello,
        "DEVICE_HELLO": device_hello_frame,
        "AUTH (host)": host_auth,
        "AUTH (device)": device_auth,
        "SET_PROFILE": profile,
        "TELEMETRY": telemetry,
    }


_CAPTIONS = {
    "HELLO": 'host -> device, seq 0, tagged with K_hello: nonce Nh, host name "prefex"',
    "DEVICE_HELLO": "device -> host, seq 0, tagged with K_hello: nonce Nd, name, device time "
    "12.5 s, the paper's protocol's limits and shape, 500 Hz",
    "AUTH (host)": "host -> device, seq 1, tagged with K_hd: P_host",
    "AUTH (device)": "device -> host, seq 1, tagged with K_dh: P_dev",
    "SET_PROFILE": "host -> device, seq 2, tagged with K_hd: profile 7, features 6.5 Nm, "
    "12 %GC, 15.5 %GC, 7 Nm, 58 %GC, 12.5 %GC",
    "TELEMETRY": "device -> host, seq 2, tagged with K_dh: one sample, index 6250, heel strike "
    "right, t = 12.5 s, angles 20.5 / -10.25 deg, velocities -45 / 60 deg/s, "
    "command -6.5 / 3 Nm, measured -6.25 / 2.75 Nm, phase 0 / 50 %GC, "
    "assistance 1, profile 7",
}


def example_markdown() -> str:
    values = example_frames()
    out = ["Key K = 00 01 02 ... 1f (32 bytes), Nh = 10 11 ... 2f, Nd = a0 a1 ... bf.", ""]
    out += ["```text"]
    out += [
        f"{name:<7} = {values[name].hex()}"
        for name in ("K_hello", "K_hd", "K_dh", "T", "P_host", "P_dev")
    ]
    out += ["```", ""]
    for name, caption in _CAPTIONS.items():
        out += [
            f"{name} ({len(values[name])} bytes; {caption}):",
            "",
            "```text",
            hex_dump(values[name]),
            "```",
            "",
        ]
    return "\n".join(out).rstrip() + "\n"


if __name__ == "__main__":
    print(example_markdown(), end="")
