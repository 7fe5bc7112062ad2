"""The Exoskeleton commands of a device that runs prefex's Controller itself: the simulator
(simulated.py) and the device kit on a hardware backend (exo/hardware/kit.py).

Both tick a Controller under a lock, and ``_catch_up()`` runs the ticks due by now (a thread
on the wall clock, lazily on a virtual one) and returns the device time. What a host asks of
either is then the same few lines, here once: every command is dated at that time, so a
crossfade or a ramp starts where the last tick left the torque.
"""

from __future__ import annotations

import threading

from ...errors import DeviceError
from ...profiles import TorqueProfile
from ...records.telemetry import TelemetryBlock
from ..device import LinkState
from .controller import Controller, ControllerState


class ControlledExoskeleton:
    """``set_profile``, ``set_assistance``, ``read_telemetry``, ``link_state``, ``rearm`` and
    ``safe_stop`` over ``controller``; subclasses tick it and fill ``_telemetry``."""

    controller: Controller
    lock: threading.RLock
    _telemetry: list[TelemetryBlock]

    def _catch_up(self) -> float:
        raise NotImplementedError

    def set_profile(self, profile: TorqueProfile) -> None:
        """Crossfade to ``profile``; DeviceError (nothing moves) if the device refuses it."""
        with self.lock:
            self.controller.set_profile(profile, self._catch_up())

    def set_assistance(self, on: bool) -> None:
        """Ramp assistance on or off; DeviceError for on while in the safe state."""
        with self.lock:
            if not self.controller.set_assistance(on, self._catch_up()):
                raise DeviceError(
                    "the exoskeleton is in its safe state: rearm it before switching assistance on"
                )

    def read_telemetry(self) -> TelemetryBlock:
        """Every sample since the previous read."""
        with self.lock:
            self._catch_up()
            blocks, self._telemetry = self._telemetry, []
        return blocks[0] if len(blocks) == 1 else TelemetryBlock.concat(blocks)

    def link_state(self) -> LinkState:
        with self.lock:
            self._catch_up()
            return LinkState.SAFE if self.controller.state is ControllerState.SAFE else LinkState.OK

    def rearm(self) -> None:
        with self.lock:
            self._catch_up()
            self.controller.rearm()

    def safe_stop(self) -> None:
        with self.lock:
            self.controller.fault_stop(self._catch_up())
