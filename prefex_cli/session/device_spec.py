"""The device's part of a protocol: the DeviceSpec the device layer runs on, built here, one
floor above exo/ (which never sees a ProtocolSpec)."""

from __future__ import annotations

from ..exo.device import DeviceSpec
from ..protocol import ProtocolSpec


def device_spec(protocol: ProtocolSpec) -> DeviceSpec:
    """What a device needs of ``protocol``: its safety, lobe shape, controller rate, the
    phase estimator's prior stride, the simulated motion capture's rate, and its name."""
    return DeviceSpec(
        safety=protocol.safety,
        shape=protocol.shape,
        control_rate_hz=float(protocol.control_rate_hz),
        stride_time_s=float(protocol.stride_time_s),
        mocap_rate_hz=float(protocol.mocap_rate_hz),
        protocol_name=protocol.name,
    )
