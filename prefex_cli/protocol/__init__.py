"""The protocol: every parameter of an experiment (spec.py), the documented range of every value
and the checks of values against each other (ranges.py), and loading a protocol file (loading.py).

May import: the ground floor (errors, records, yaml_section), profiles and learning (the
protocol composes the learning settings). spec.py imports neither of the other two; ranges.py
imports spec.py; loading.py both.
"""

from .loading import load_protocol, parse_protocol, protocol_from_text, recorded_protocol
from .spec import (
    FAMILIARIZATION_PROFILE,
    PAPER_RANGES,
    PROTOCOL_FORMAT_VERSION,
    TOP_LEVEL_KEYS,
    FamiliarizationSpec,
    ProtocolSpec,
    SafetySpec,
    SignRule,
    TimingSpec,
    ValidationSpec,
)

__all__ = [
    "FAMILIARIZATION_PROFILE",
    "PAPER_RANGES",
    "PROTOCOL_FORMAT_VERSION",
    "TOP_LEVEL_KEYS",
    "FamiliarizationSpec",
    "ProtocolSpec",
    "SafetySpec",
    "SignRule",
    "TimingSpec",
    "ValidationSpec",
    "load_protocol",
    "parse_protocol",
    "protocol_from_text",
    "recorded_protocol",
]
