"""What a session, a validation or a study-script step runs with: frozen settings.

``prefex session``, ``prefex validate``, ``prefex run`` and ``prefex demo`` all describe what to
run with these dataclasses; session/parts.py turns them into objects once. The options that
set them on the command line are declared in session/options.py.
"""

from __future__ import annotations

import enum
import zlib
from dataclasses import dataclass
from pathlib import Path

from ..errors import UsageError
from ..exo.plugins import known_exoskeleton, split_spec
from ..protocol import ProtocolSpec
from ..records.features import FEATURE_NAMES


class ParticipantKind(enum.StrEnum):
    INTERACTIVE = "interactive"
    LINEAR = "sim:linear"
    POWER = "sim:power"
    IDEAL = "sim:ideal"


@dataclass(frozen=True)
class ExoSettings:
    """``address`` the ``--exo`` spec: "sim" (the built-in simulator), "tcp://HOST:PORT" or
    an installed plug-in's ``NAME[:ARG]`` (exo/plugins.py)."""

    address: str = "sim"
    key_file: Path | None = None
    walker_seed: int = 0

    def __post_init__(self) -> None:
        known_exoskeleton(self.address)

    @property
    def plugin(self) -> str:
        """The plug-in's name: "sim", "tcp", "hardware" or a lab's."""
        return split_spec(self.address)[0]

    @property
    def simulated(self) -> bool:
        return self.address == "sim"


@dataclass(frozen=True)
class ParticipantSettings:
    kind: ParticipantKind = ParticipantKind.INTERACTIVE
    seed: int = 0
    beta: float = 5.0
    weights: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not self.beta > 0:
            raise UsageError(f"--sim-beta: expected a positive number, got {self.beta:g}")
        if self.weights is not None and len(self.weights) != len(FEATURE_NAMES):
            raise UsageError(
                f"--sim-weights: expected {len(FEATURE_NAMES)} comma-separated "
                f"numbers, got {len(self.weights)}"
            )

    @property
    def simulated(self) -> bool:
        return self.kind is not ParticipantKind.INTERACTIVE


@dataclass(frozen=True)
class LiveAddress:
    """Where ``--foxglove`` serves the live view: a host and a port (0: any free port)."""

    host: str = "127.0.0.1"
    port: int = 8765

    @classmethod
    def parse(cls, text: str, option: str = "--foxglove") -> LiveAddress:
        """``PORT``, ``HOST:PORT`` or ``HOST`` (then the default port); UsageError if not."""
        host, sep, port_text = text.strip().rpartition(":")
        if not sep:
            host, port_text = ("", port_text) if port_text.isdigit() else (port_text, "")
        host = host.strip("[]") or cls.host
        if not port_text:
            return cls(host)
        if not port_text.isdigit() or int(port_text) > 65535:
            raise UsageError(f"{option}: expected PORT (0-65535) or HOST:PORT, got {text!r}")
        return cls(host, int(port_text))


@dataclass(frozen=True)
class SessionSettings:
    protocol: ProtocolSpec
    subject: str
    out: Path
    exo: ExoSettings = ExoSettings()
    participant: ParticipantSettings = ParticipantSettings()
    seed: int | None = None
    fast: bool = False
    familiarize: bool = False
    overwrite: bool = False
    lsl: bool = False  # publish markers and telemetry on Lab Streaming Layer (lsl/)
    lsl_wait_s: float = 60.0  # how long to wait for a recorder before the session starts
    foxglove: LiveAddress | None = None  # serve the live view in Foxglove there (live/)

    def __post_init__(self) -> None:
        if self.fast and self.exo.plugin == "tcp":
            raise UsageError(
                "--fast runs on the virtual clock, which a networked device does not have; "
                "drop --fast to drive a device in real time"
            )
        if self.lsl and self.fast:
            raise UsageError("--lsl publishes in real time: drop --fast to use it")
        if not self.lsl_wait_s >= 0:
            raise UsageError(f"--lsl-wait: expected seconds >= 0, got {self.lsl_wait_s:g}")
        if not self.subject.strip():
            raise UsageError("--subject: expected a non-empty subject id")


def subject_walker_seed(subject: str) -> int:
    """The simulated walker's seed of a subject started without ``--sim-seed``: from the
    subject id (CRC-32 of its UTF-8, below 100,000), so S1, S2 and S7 walk with different gaits
    and one subject walks the same gait every time. The file records it (``seeds.walker``), and
    a resumed or validated session walks with the recorded seed."""
    return zlib.crc32(subject.encode("utf-8")) % 100_000
