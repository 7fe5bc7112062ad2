"""The device's part of a protocol is built above the device layer (exo/ never sees a
ProtocolSpec): each field of the DeviceSpec comes from its place in the protocol."""

from __future__ import annotations

from prefex_cli.exo.device import DeviceSpec
from prefex_cli.profiles import LobeShape, SafetySpec, Smoothing
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.session.device_spec import device_spec


def test_every_field_comes_from_the_protocol() -> None:
    protocol = ProtocolSpec(
        name="lab-a",
        safety=SafetySpec(torque_limit_nm=9.0, rate_limit_nm_per_s=150.0, ramp_s=0.25),
        shape=LobeShape(extension_fall_pct=18.0, smoothing=Smoothing.C2),
        control_rate_hz=250,  # an int, as a protocol file may give it: a float in the spec
        stride_time_s=1.25,
        mocap_rate_hz=60,
    )
    spec = device_spec(protocol)
    assert spec == DeviceSpec(
        safety=SafetySpec(torque_limit_nm=9.0, rate_limit_nm_per_s=150.0, ramp_s=0.25),
        shape=LobeShape(extension_fall_pct=18.0, smoothing=Smoothing.C2),
        control_rate_hz=250.0,
        stride_time_s=1.25,
        mocap_rate_hz=60.0,
        protocol_name="lab-a",
    )
    assert isinstance(spec.control_rate_hz, float) and isinstance(spec.mocap_rate_hz, float)


def test_the_defaults_are_the_paper_protocols() -> None:
    assert device_spec(ProtocolSpec()) == DeviceSpec()
