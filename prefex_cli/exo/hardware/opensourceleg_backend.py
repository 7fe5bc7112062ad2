"""``opensourceleg``: the hip motors through the opensourceleg SDK (``prefex.hardware``).

``prefex exo serve --hardware opensourceleg:legs.yaml`` (install ``prefex[opensourceleg]``).
The YAML names each leg's actuator; every key but ``actuator`` has a default::

    offline: false        # true: the library's offline mode (every hardware call a stub)
    walker: false         # offline only: the simulated walker's hip angles feed the encoders
    log_dir: .            # where opensourceleg writes its own log file (relative: to the YAML)
    legs:
      right:
        actuator: DephyActuator   # DephyActuator, DephyLegacyActuator, MoteusActuator,
                                  # TMotorServoActuator
        port: /dev/ttyACM0        # Dephy: the serial port
        can_id: 1                 # Moteus: servo id; TMotor: motor CAN id
        bus: 1                    # Moteus: bus id
        motor_type: AK80-9        # TMotor only
        gear_ratio: 9.0           # motor turns per joint turn (the library divides by it)
        direction: 1              # +1 or -1: hip flexion = direction * actuator output
        encoder: actuator         # actuator: its output position; walker: simulated (offline)
        offset_deg: 0.0           # encoder reading (deg, after direction) at hip neutral
        torque_sensor: false      # true: measured torque = direction * gear_ratio *
                                  #       motor_torque; false: telemetry reports the command
      left: {...}

Per tick, per leg: ``actuator.update()``, angle = direction * degrees(output_position) -
offset_deg; then ``set_output_torque(direction * torque)`` in CURRENT mode (the library turns
joint torque into motor current with its gear ratio and motor constants). ``safe_stop`` commands
zero and puts each actuator in IDLE (not offline: see ``safe_stop``); ``close`` calls
``stop()``.

Offline mode stubs the library's hardware calls (start, stop, update, set_output_torque, the
sensor properties return constants). With ``walker: true`` the offline class's
``motor_position`` is replaced by the simulated walker's hip angle times the gear ratio, so the
library's own ``output_position`` hands the kit a walking person's angles: the whole device
path (library classes and calls, phase estimation, lobes, limits, watchdog) runs without
hardware. Nothing here was run on hardware.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import UsageError
from ...yaml_section import Section, load_yaml_mapping
from .backend import HardwareContext, HipReading

ACTUATORS = ("DephyActuator", "DephyLegacyActuator", "MoteusActuator", "TMotorServoActuator")
LEGS = ("right", "left")


@dataclass(frozen=True)
class LegConfig:
    actuator: str
    port: str = "/dev/ttyACM0"
    can_id: int = 1
    bus: int = 1
    motor_type: str = "AK80-9"
    gear_ratio: float = 9.0
    direction: int = 1
    encoder: str = "actuator"
    offset_deg: float = 0.0
    torque_sensor: bool = False


@dataclass(frozen=True)
class LegsConfig:
    legs: tuple[LegConfig, LegConfig]
    offline: bool = False
    walker: bool = False
    log_dir: Path = Path(".")


def read_config(path: Path) -> LegsConfig:
    """The YAML of the module doc; ProtocolError naming the file and key for a bad value."""
    top = Section(str(path), "", load_yaml_mapping(path))
    offline = top.boolean("offline", False)
    walker = top.boolean("walker", False)
    log_dir = Path(top.string("log_dir", "."))
    legs_section = top.section("legs", required=True)
    legs = []
    for name in LEGS:
        leg = legs_section.section(name, required=True)
        config = LegConfig(
            actuator=leg.choice("actuator", ACTUATORS),
            port=leg.string("port", "/dev/ttyACM0"),
            can_id=leg.integer("can_id", 1, minimum=0),
            bus=leg.integer("bus", 1, minimum=0),
            motor_type=leg.string("motor_type", "AK80-9"),
            gear_ratio=leg.number("gear_ratio", 9.0, positive=True),
            direction=_direction(leg),
            encoder=leg.choice("encoder", ("actuator", "walker"), "actuator"),
            offset_deg=leg.number("offset_deg", 0.0),
            torque_sensor=leg.boolean("torque_sensor", False),
        )
        if config.encoder == "walker" and not walker:
            raise leg.error("encoder", "walker needs walker: true at the top (offline only)")
        leg.finish()
        legs.append(config)
    legs_section.finish()
    if walker and not offline:
        raise top.error("walker", "expected false unless offline: true (no hardware)", walker)
    top.finish()
    if not log_dir.is_absolute():
        log_dir = path.parent / log_dir
    return LegsConfig((legs[0], legs[1]), offline, walker, log_dir)


def _direction(leg: Section) -> int:
    value = leg.raw("direction", 1)
    if value not in (1, -1) or isinstance(value, bool):
        raise leg.error("direction", "expected 1 or -1", value)
    return int(value)


class OpenSourceLegBackend:
    """Two opensourceleg actuators as the kit's physical I/O (module doc)."""

    def __init__(self, config: LegsConfig, context: HardwareContext, source: str) -> None:
        from opensourceleg.actuators.base import CONTROL_MODES
        from opensourceleg.logging.logger import Logger, LogLevel

        # the library's own logger: its file in log_dir, only warnings on the console
        Logger(log_path=str(config.log_dir), stream_level=LogLevel.WARNING)
        self._modes = CONTROL_MODES
        self.config = config
        self._source = source
        self._time_s = 0.0
        rate = round(context.device.control_rate_hz)
        self.actuators = [
            _make_actuator(leg, tag, rate, config.offline)
            for leg, tag in zip(config.legs, LEGS, strict=True)
        ]
        self.walker = None
        if config.walker:
            from ..sim.walker import Walker, WalkerParams

            params = WalkerParams.random(
                np.random.default_rng([context.walker_seed, 7]),
                stride_time_s=context.device.stride_time_s,
            )
            seed = np.random.SeedSequence(context.walker_seed).spawn(1)[0]
            self.walker = Walker(params, np.random.default_rng(seed))
            for index, (leg, actuator) in enumerate(zip(config.legs, self.actuators, strict=True)):
                if leg.encoder == "walker":
                    _feed_from_walker(actuator, self, index, leg)
        self._stopped = False

    @property
    def name(self) -> str:
        kinds = "/".join(leg.actuator for leg in self.config.legs)
        return f"opensourceleg {kinds}" + (" (offline)" if self.config.offline else "")

    @property
    def simulated(self) -> bool:
        return self.config.walker

    def start(self) -> None:
        for leg, actuator in zip(self.config.legs, self.actuators, strict=True):
            actuator.start()
            actuator.set_control_mode(self._modes.CURRENT)
            if leg.actuator != "TMotorServoActuator":  # T-Motor servo mode has its own loop
                actuator.set_current_gains()  # the library's default gains
            actuator.set_output_torque(0.0)

    def walker_angle_deg(self, leg: int) -> float:
        assert self.walker is not None
        return float(self.walker.hip_flexion_deg(np.array([self._time_s]))[0, leg])

    def read(self, time_s: float) -> HipReading:
        self._time_s = time_s
        angle = np.empty(2)
        torque = np.full(2, np.nan)
        for k, (leg, actuator) in enumerate(zip(self.config.legs, self.actuators, strict=True)):
            actuator.update()
            angle[k] = leg.direction * math.degrees(actuator.output_position) - leg.offset_deg
            if leg.torque_sensor:
                torque[k] = leg.direction * leg.gear_ratio * actuator.motor_torque
        return HipReading(angle, torque)

    def command(self, torque_nm: NDArray[np.float64]) -> None:
        if self._stopped:
            return
        for k, (leg, actuator) in enumerate(zip(self.config.legs, self.actuators, strict=True)):
            actuator.set_output_torque(leg.direction * float(torque_nm[k]))

    def safe_stop(self) -> None:
        for actuator in self.actuators:
            try:
                actuator.set_output_torque(0.0)
            finally:
                # Offline, opensourceleg 3.5's Dephy class leaves CURRENT mode through
                # flexsea's stop_motor, which needs the device library it has not opened
                # (AttributeError _clib): offline there is no motor to idle.
                if not self.config.offline:
                    actuator.set_control_mode(self._modes.IDLE)
        self._stopped = True

    def close(self) -> None:
        for actuator in self.actuators:
            actuator.stop()


def _make_actuator(leg: LegConfig, tag: str, rate: int, offline: bool) -> Any:
    if leg.actuator in ("DephyActuator", "DephyLegacyActuator"):
        from opensourceleg.actuators import dephy

        kind = getattr(dephy, leg.actuator)
        return kind(
            tag=tag, port=leg.port, gear_ratio=leg.gear_ratio, frequency=rate, offline=offline
        )
    if leg.actuator == "MoteusActuator":
        from opensourceleg.actuators.moteus import MoteusActuator

        return MoteusActuator(
            tag=tag,
            servo_id=leg.can_id,
            bus_id=leg.bus,
            gear_ratio=leg.gear_ratio,
            frequency=rate,
            offline=offline,
        )
    from opensourceleg.actuators.tmotor import TMotorServoActuator

    return TMotorServoActuator(
        tag=tag,
        motor_type=leg.motor_type,
        motor_id=leg.can_id,
        gear_ratio=leg.gear_ratio,
        frequency=rate,
        offline=offline,
    )


def _feed_from_walker(
    actuator: Any, backend: OpenSourceLegBackend, index: int, leg: LegConfig
) -> None:
    """Offline testing: the offline class's constant ``motor_position`` becomes the walker's
    hip angle (rad) times the gear ratio, over the direction and offset the backend undoes."""

    def motor_position(_: Any) -> float:
        joint_deg = (backend.walker_angle_deg(index) + leg.offset_deg) * leg.direction
        return math.radians(joint_deg) * leg.gear_ratio

    type(actuator).motor_position = property(motor_position)


def open_backend(arg: str | None, context: HardwareContext) -> OpenSourceLegBackend:
    """``--hardware opensourceleg:LEGS.yaml``."""
    if not arg:
        raise UsageError("--hardware opensourceleg: expected opensourceleg:LEGS.yaml")
    path = Path(arg)
    config = read_config(path)
    try:
        import opensourceleg  # noqa: F401
    except ImportError:
        raise UsageError(
            "--hardware opensourceleg: the opensourceleg library is not installed "
            "(pip install 'prefex[opensourceleg]')"
        ) from None
    return OpenSourceLegBackend(config, context, str(path))
