"""What a device says it can do (DEVICE_HELLO), and whether that fits a protocol.

The host refuses a device that cannot run the protocol as written: a torque limit below the
protocol's ``safety.torque_limit_nm``, a controller rate other than ``rates.control_hz``, a
telemetry stream that is not every controller tick, a lobe shape other than the protocol's
(the torque the person feels would not be the profile that is logged), or a heartbeat timeout
too short for the host's heartbeat interval.
"""

from __future__ import annotations

import math

from ...errors import DeviceError
from ...profiles import Smoothing
from ..device import DeviceSpec
from .messages import DeviceHello, SmoothingCode
from .wire import MAX_PAYLOAD_BYTES

HEARTBEAT_TIMEOUT_MS = 300
FAULT_RAMP_MS = 100
HOST_HEARTBEAT_INTERVAL_S = 0.1

_SMOOTHING_CODES = {Smoothing.C1: SmoothingCode.C1, Smoothing.C2: SmoothingCode.C2}


def device_hello(
    spec: DeviceSpec, device_name: str, nonce: bytes, device_time_s: float
) -> DeviceHello:
    """The DEVICE_HELLO of a device running ``spec``'s safety, rate and shape."""
    return DeviceHello(
        nonce=nonce,
        device_name=device_name,
        device_time_s=device_time_s,
        torque_limit_nm=spec.safety.torque_limit_nm,
        control_rate_hz=spec.control_rate_hz,
        rate_limit_nm_per_s=spec.safety.rate_limit_nm_per_s,
        ramp_s=spec.safety.ramp_s,
        extension_fall_pct=spec.shape.extension_fall_pct,
        flexion_fall_pct=spec.shape.flexion_fall_pct,
        plateau_pct=spec.shape.plateau_pct,
        smoothing=int(_SMOOTHING_CODES[spec.shape.smoothing]),
        telemetry_rates_hz=(spec.control_rate_hz,),
        heartbeat_timeout_ms=HEARTBEAT_TIMEOUT_MS,
        fault_ramp_ms=FAULT_RAMP_MS,
        max_payload_bytes=MAX_PAYLOAD_BYTES,
    )


def check_device(device: DeviceHello, spec: DeviceSpec, address: str) -> None:
    """DeviceError naming the address and the first mismatch, if the device does not fit."""
    problem = _mismatch(device, spec)
    if problem is not None:
        raise DeviceError(
            f"the exoskeleton at {address} cannot run protocol {spec.protocol_name!r}: {problem}"
        )


def _mismatch(device: DeviceHello, spec: DeviceSpec) -> str | None:
    limit = spec.safety.torque_limit_nm
    if not device.torque_limit_nm >= limit:
        return (
            f"its torque limit is {device.torque_limit_nm:g} Nm, below the protocol's "
            f"safety.torque_limit_nm of {limit:g} Nm"
        )
    rate = spec.control_rate_hz
    if not math.isclose(device.control_rate_hz, rate, rel_tol=1e-9):
        return (
            f"its controller runs at {device.control_rate_hz:g} Hz, the protocol's "
            f"rates.control_hz is {rate:g} Hz"
        )
    streamed = device.telemetry_rates_hz[0] if device.telemetry_rates_hz else 0.0
    if not math.isclose(streamed, rate, rel_tol=1e-9):
        return (
            f"it streams telemetry at {streamed:g} Hz, prefex needs every controller tick "
            f"({rate:g} Hz)"
        )
    shape = spec.shape
    wanted = (
        shape.extension_fall_pct,
        shape.flexion_fall_pct,
        shape.plateau_pct,
        int(_SMOOTHING_CODES[shape.smoothing]),
    )
    got = (device.extension_fall_pct, device.flexion_fall_pct, device.plateau_pct, device.smoothing)
    if not all(math.isclose(a, b, abs_tol=1e-9) for a, b in zip(wanted, got, strict=True)):
        return (
            f"its lobe shape (extension fall {got[0]:g} %GC, flexion fall {got[1]:g} %GC, "
            f"plateau {got[2]:g} %GC, smoothing code {got[3]}) differs from the protocol's "
            f"shape ({wanted[0]:g}, {wanted[1]:g}, {wanted[2]:g}, {wanted[3]})"
        )
    if device.heartbeat_timeout_ms < 2000 * HOST_HEARTBEAT_INTERVAL_S:
        return (
            f"its heartbeat timeout of {device.heartbeat_timeout_ms} ms is shorter than two "
            f"host heartbeat intervals ({2000 * HOST_HEARTBEAT_INTERVAL_S:g} ms)"
        )
    return None
