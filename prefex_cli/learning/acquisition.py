"""Acquisition functions (placeholder: the learning core replaces this module)."""

ACQUISITION_NAMES: tuple[str, ...] = (
    "best_profile_information",
    "mutual_information",
    "volume_removal",
    "thompson",
    "disagreement",
    "random",
)
