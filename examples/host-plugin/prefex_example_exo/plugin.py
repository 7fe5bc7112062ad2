"""``--exo example-exo[:PORT]``: prefex drives the example SDK's exoskeleton (sdk.py)."""

from __future__ import annotations

from prefex_cli.errors import DeviceError
from prefex_cli.exo.device import DeviceInfo, LinkState
from prefex_cli.exo.plugins import ExoContext
from prefex_cli.profiles import TorqueProfile
from prefex_cli.records.telemetry import TelemetryBlock

from .sdk import PHASES, RATE_HZ, ExoDevice, SDKError


class ExampleExo:
    """prefex's Exoskeleton interface (prefex_cli/exo/device.py) over ExoDevice."""

    def __init__(self, port: str, context: ExoContext) -> None:
        self.spec, self.safe = context.device, False
        self.sdk = ExoDevice(
            port, context.clock.now_s, context.walker_seed, self.spec.stride_time_s
        )
        limit = min(self.spec.safety.torque_limit_nm, 12.0)
        self.info = DeviceInfo(self.sdk.name, 1, limit, RATE_HZ, (RATE_HZ,))

    def set_profile(self, profile: TorqueProfile) -> None:
        table = profile.torque_nm(PHASES, self.spec.shape)  # both legs alike
        try:
            self.sdk.set_profile(table, table, self.spec.safety.ramp_s, profile.id)
        except SDKError as exc:
            raise DeviceError(f"{self.sdk.name} refused profile {profile.id}: {exc}") from None

    def set_assistance(self, on: bool) -> None:
        if on and self.safe:
            raise DeviceError("the exoskeleton is in its safe state: rearm it first")
        self.sdk.set_gain(1.0 if on else 0.0, self.spec.safety.ramp_s)

    def read_telemetry(self) -> TelemetryBlock:
        s = self.sdk.read_sensors()
        return TelemetryBlock(
            time_s=s["t"],
            hip_angle_deg=s["hip_deg"],
            hip_velocity_deg_s=s["hip_vel_deg_s"],
            torque_command_nm=s["torque_nm"],
            torque_measured_nm=s["torque_nm"],  # no torque sensor: the command stands in
            phase_pct=s["phase_pct"],
            heel_strike=s["heel_strike"],
            assistance=s["gain"],
            profile_id=s["tag"],
        )

    def link_state(self) -> LinkState:
        return LinkState.SAFE if self.safe else LinkState.OK

    def rearm(self) -> None:
        self.safe = False

    def safe_stop(self) -> None:
        self.sdk.stop()
        self.safe = True

    def close(self) -> None:
        self.sdk.close()


def open_exo(arg: str | None, context: ExoContext) -> ExampleExo:
    return ExampleExo(arg or "/dev/example0", context)
