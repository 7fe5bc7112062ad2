"""Reference devices broken on purpose, to prove that ``prefex exo check`` catches each fault.

``python -m tests.support.faulty_device --fault NAME --key-file F`` serves the reference device
(``prefex exo serve``) with one fault switched on, and prints ``listening on tcp://HOST:PORT``
as ``prefex exo serve`` does. ``FaultyDevice(fault, key_file)`` runs it as a real process on
loopback (``fault=None``: ``prefex exo serve`` itself). Test code only: the shipped device has
no fault switches.

The faults (``FAULTS``: name -> what the device does wrong):
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from types import TracebackType

import numpy as np
from numpy.typing import NDArray

from prefex_cli.errors import PrefexError
from prefex_cli.exo.link.messages import Ack, Message, SetProfile, StateReason
from prefex_cli.exo.link.wire import ErrorCode, Frame
from prefex_cli.exo.server.reference_device import ReferenceDevice
from prefex_cli.exo.server.server import DeviceServer, ServerConfig, _Session
from prefex_cli.exo.sim.controller import ControlOutput
from prefex_cli.profiles import TorqueProfile
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.session.device_spec import device_spec

REPO = Path(__file__).resolve().parents[2]

FAULTS: dict[str, str] = {
    "ignores_watchdog": "never notices that the heartbeats stopped",
    "steps_torque": "switches profiles and assistance at once, without ramp or rate limit",
    "exceeds_limit": "commands 25 % more torque than the profile (above the limit)",
    "drops_telemetry": "drops every 8th telemetry batch",
    "stalls_loop": "its loop stalls for 350 ms every 2 s",
    "slow_safe_stop": "ramps to zero over 300 ms instead of 80 ms",
    "accepts_invalid_profile": "clamps an out-of-range profile into range and accepts it",
    "wrong_phase": "reports a gait phase 30 %GC late",
    "accepts_wrong_proof": "accepts a host whose proof of the key is wrong",
    "armed_after_drop": "keeps assisting when the link drops",
}
#: the check item (``Item.key``) each fault must fail
CAUGHT_BY: dict[str, str] = {
    "ignores_watchdog": "watchdog",
    "steps_torque": "step_profile",
    "exceeds_limit": "limit",
    "drops_telemetry": "complete",
    "stalls_loop": "jitter",
    "slow_safe_stop": "safe_stop",
    "accepts_invalid_profile": "invalid",
    "wrong_phase": "phase",
    "accepts_wrong_proof": "auth",
    "armed_after_drop": "reconnect",
}
__doc__ = (__doc__ or "") + "\n".join(f"- ``{k}``: {v}" for k, v in FAULTS.items()) + "\n"


class _FaultyReference(ReferenceDevice):
    planted = ""

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self._batches = 0
        self._stalled_s = self.clock.now_s()
        controller = self.exo.controller
        if self.planted == "steps_torque":
            controller.safety = replace(controller.safety, ramp_s=1e-6)
            controller._step_nm = math.inf
        if self.planted == "exceeds_limit":
            original = controller.command

            def boosted(time_s: object, phase_pct: object) -> ControlOutput:
                out = original(time_s, phase_pct)  # type: ignore[arg-type]
                return ControlOutput(out.torque_nm * 1.25, out.gain, out.profile_id)

            controller.command = boosted  # type: ignore[method-assign]

    def heartbeat_stale(self) -> bool:
        if self.planted == "ignores_watchdog":
            return False
        return super().heartbeat_stale()

    def telemetry(self) -> NDArray[np.void]:
        samples = super().telemetry()
        self._batches += 1
        if self.planted == "drops_telemetry" and self._batches % 8 == 0:
            return samples[:0]
        if self.planted == "stalls_loop" and self.clock.now_s() - self._stalled_s > 2.0:
            time.sleep(0.35)
            self._stalled_s = self.clock.now_s()
        if self.planted == "wrong_phase":
            samples["phase_pct"] = (samples["phase_pct"] + 30.0) % 100.0
        return samples

    def fault(self, reason: StateReason, detail: str, at_s: float | None = None) -> bool:
        # a dropped link never stops it, whichever path sees the drop first: the old session's
        # reader (the server's _end) or the next host taking the device over (_take_host)
        if self.planted == "armed_after_drop" and reason is StateReason.LINK_CLOSED:
            return False
        return super().fault(reason, detail, at_s)

    def _set_profile(self, frame: Frame, message: SetProfile) -> list[Message]:
        replies = super()._set_profile(frame, message)
        refused = getattr(replies[0], "code", None) is ErrorCode.INVALID_PROFILE
        if self.planted != "accepts_invalid_profile" or not refused:
            return replies
        features = np.asarray(message.features, dtype=float)
        if not np.isfinite(features).all():
            return replies
        limit = self.exo.controller.safety.torque_limit_nm
        clamped = np.clip(features, 0.0, [limit, 100, 100, limit, 100, 100])
        clamped[[2, 5]] = np.maximum(clamped[[2, 5]], 1.0)
        try:
            self.exo.set_profile(TorqueProfile(tuple(clamped), message.profile_id))
        except PrefexError:
            return replies
        return [
            self.state_report(StateReason.COMMAND),
            Ack(frame.sequence, int(frame.message_type)),
        ]


class _FaultyServer(DeviceServer):
    planted = ""

    def _end(self, session: _Session, reason: StateReason, detail: str) -> None:
        if self.planted == "armed_after_drop" and reason is StateReason.LINK_CLOSED:
            session.finish()
            with self._lock:
                if self._session is session:
                    self._session = None
            return
        super()._end(session, reason, detail)


def faulty_server(fault: str, protocol: ProtocolSpec, key: bytes, port: int = 0) -> DeviceServer:
    """A reference device server with ``fault`` switched on (not yet started)."""
    if fault not in FAULTS:
        raise ValueError(f"unknown fault {fault!r}; known: {', '.join(FAULTS)}")
    if fault == "slow_safe_stop":
        from prefex_cli.exo.sim import controller

        controller.FAULT_RAMP_S = 0.3
    if fault == "accepts_wrong_proof":
        from prefex_cli.exo.link import auth

        auth.proofs_match = lambda expected, received: True
    device_class = type("Device", (_FaultyReference,), {"planted": fault})
    server_class = type("Server", (_FaultyServer,), {"planted": fault})
    device = device_spec(protocol)
    server = server_class(device, key, ServerConfig(port=port))
    server.device = device_class(
        device, server.clock, 0, server.config.device_name, server.config.heartbeat_timeout_s
    )
    return server


def main(argv: list[str] | None = None) -> None:
    from prefex_cli.cli.common import protocol_option
    from prefex_cli.exo.link.auth import load_key
    from prefex_cli.exo.server.server import serve_until_interrupted

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--fault", required=True, choices=sorted(FAULTS))
    parser.add_argument("--key-file", required=True, type=Path)
    parser.add_argument("--port", type=int, default=0)
    args = parser.parse_args(argv)
    server = faulty_server(args.fault, protocol_option(None), load_key(args.key_file), args.port)
    server.start()
    print(f"listening on {server.address}", flush=True)
    serve_until_interrupted(server)


class FaultyDevice:
    """``with FaultyDevice("stalls_loop", key_file) as device:`` then check ``device.address``;
    ``fault=None`` runs ``prefex exo serve`` itself. A real process on loopback."""

    def __init__(self, fault: str | None, key_file: Path) -> None:
        self.fault = fault
        if fault is None:
            self._argv = [sys.executable, "-m", "prefex_cli", "exo", "serve"]
        else:
            self._argv = [sys.executable, "-m", "tests.support.faulty_device", "--fault", fault]
        self._argv += ["--key-file", str(key_file)]
        self._process: subprocess.Popen[str] | None = None
        self.address = ""

    def __enter__(self) -> FaultyDevice:
        env = {**os.environ, "PYTHONPATH": f"{REPO}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
        self._process = subprocess.Popen(
            self._argv,
            cwd=REPO,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        assert self._process.stdout is not None
        line = self._process.stdout.readline().strip()  # blocks until it listens (or dies)
        if not line.startswith("listening on "):
            self.__exit__(None, None, None)
            raise RuntimeError(f"the device {self.fault or 'reference'} did not start: {line!r}")
        self.address = line.removeprefix("listening on ")
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        process = self._process
        if process is None:
            return
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        if process.stdout is not None:
            process.stdout.close()


if __name__ == "__main__":
    main()
