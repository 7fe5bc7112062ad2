"""The six features of a torque profile: their names, units and labels, as files spell them.

The names are the keys of every feature mapping in protocol files, session files, summaries and
tables (Table I of the paper): extension and flexion peak torque (Nm), peak time
and rise time (%GC).
"""

from __future__ import annotations

FEATURE_NAMES: tuple[str, ...] = (
    "extension_peak_torque",
    "extension_peak_time",
    "extension_rise_time",
    "flexion_peak_torque",
    "flexion_peak_time",
    "flexion_rise_time",
)
FEATURE_UNITS: dict[str, str] = {
    "extension_peak_torque": "Nm",
    "extension_peak_time": "%GC",
    "extension_rise_time": "%GC",
    "flexion_peak_torque": "Nm",
    "flexion_peak_time": "%GC",
    "flexion_rise_time": "%GC",
}
FEATURE_LABELS: dict[str, str] = {
    "extension_peak_torque": "Extension peak torque",
    "extension_peak_time": "Extension peak time",
    "extension_rise_time": "Extension rise time",
    "flexion_peak_torque": "Flexion peak torque",
    "flexion_peak_time": "Flexion peak time",
    "flexion_rise_time": "Flexion rise time",
}


def feature_value(value: float) -> str:
    """A feature's value with at least the grid's one decimal, so a column of them lines up
    ("5.0", not "5"); finer values keep their digits."""
    return f"{value:.1f}" if round(value, 1) == value else f"{value:g}"
