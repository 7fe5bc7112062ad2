"""What a figure caption or the report's first lines say: simulated data, the PR test.

A figure names the subjects it shows whose data behind it are simulated, and which side: the
gait figures (torque, power, PR, stance/swing) depend on the exoskeleton, the synergies on the
motion capture, the learning figures (profiles tested, features, weights, pairs) on who answered.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from ..group import ALPHA, MIN_INFORMATIVE_N, STATUS_NOT_INFORMATIVE, STATUS_OK, GroupMetrics
from ..provenance import EXOSKELETON, MOTION_CAPTURE, PARTICIPANT
from ..subject import SubjectMetrics

SIDE_WORDS = {
    EXOSKELETON: "simulated exoskeleton",
    PARTICIPANT: "simulated participant",
    MOTION_CAPTURE: "simulated motion capture",
}


def simulated_note(subjects: Sequence[SubjectMetrics], sides: Iterable[str]) -> str:
    """`` Simulated data: S1, S2 (simulated exoskeleton and participant).`` for the subjects
    whose data on any of ``sides`` are simulated; empty when none is."""
    wanted = tuple(sides)
    groups: dict[tuple[str, ...], list[str]] = {}
    for s in subjects:
        mine = tuple(side for side in s.provenance.simulated_sides() if side in wanted)
        if mine:
            groups.setdefault(mine, []).append(s.subject)
    if not groups:
        return ""
    parts = [f"{', '.join(names)} ({_sides_text(mine)})" for mine, names in groups.items()]
    return f" Simulated data: {'; '.join(parts)}."


def flat_kinematics_note(subjects: Sequence[SubjectMetrics], sides: Iterable[str]) -> str:
    """For a figure of kinematics: the subjects whose gait on ``sides`` is prefex's simulated
    walker, which does not respond to the torque (by design: the paper found that the profiles
    did not alter joint kinematics), so that a flat figure is not read as a finding. Empty when
    no subject's gait is simulated."""
    wanted = set(sides)
    names = [s.subject for s in subjects if wanted & set(s.provenance.simulated_sides())]
    if not names:
        return ""
    return (
        f" The simulated gait of {', '.join(names)} does not respond to the torque, by design "
        "(the paper found that the profiles did not alter joint kinematics): its kinematics "
        "are the same under every profile, and a flat figure here is the simulator's, not a "
        "finding."
    )


def _sides_text(sides: tuple[str, ...]) -> str:
    words = [SIDE_WORDS[side] for side in sides]
    if len(words) == 1:
        return words[0]
    return ", ".join(words[:-1]) + " and " + words[-1]


def data_source_lines(subjects: Sequence[SubjectMetrics]) -> list[str]:
    """One line per subject: the exoskeleton and who answered, simulated sides named first."""
    lines = []
    for s in subjects:
        p = s.provenance
        exo = (
            "the simulator" if p.simulated_exoskeleton else f"a networked device ({p.exoskeleton})"
        )
        who = (
            f"a simulated participant ({p.participant})"
            if p.simulated_participant
            else "the experimenter's keys (a person answering)"
        )
        flag = "SIMULATED: " if p.simulated else ""
        lines.append(f"{flag}{s.subject}: exoskeleton {exo}; answers from {who}")
    return lines


def describe_test(group: GroupMetrics) -> str:
    test = group.pr_test
    if test.status == STATUS_NOT_INFORMATIVE:
        return (
            f"Wilcoxon signed-rank, chosen vs discarded: not informative at n = {test.n} (an "
            f"exact two-sided test reaches p < {ALPHA:g} only from {MIN_INFORMATIVE_N} "
            "subjects with a non-zero difference); no p-value"
        )
    if test.status != STATUS_OK or test.p_value is None:
        return f"Wilcoxon signed-rank, chosen vs discarded: {test.status} (n = {test.n})"
    return (
        f"Wilcoxon signed-rank (two-sided), chosen vs discarded: p = {test.p_value:.3g}, "
        f"n = {test.n}"
    )
