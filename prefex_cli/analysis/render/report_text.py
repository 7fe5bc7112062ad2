"""The report's fixed text: how each number was computed (kept next to, not inside, the code)."""

from __future__ import annotations

TABLE2_NOTE = (
    "Mean and sample standard deviation (ddof = 1) of each subject's final preferred feature. "
    "Each row is labeled by the feature it holds; the paper's Table II has the rows "
    "'flexion peak time' (17.2 +/- 2.7) and 'flexion rise time' (58.3 +/- 2.2) swapped (each "
    "value lies outside the other row's range)."
)

METHOD_NOTES = (
    "Times: every signal is put on the session clock, seconds since the file's origin_ns on "
    "the host, from the log time of each sample (continuous across resumed segments).",
    "Gait cycles: heel strike to next heel strike of the same leg, from the exoskeleton's "
    "heel-strike flags and, separately, from motion-capture foot-contact rising edges. Cycles "
    "shorter than 0.4 s, longer than 3 s or more than 40 % away from the leg's median are "
    "dropped. Curves (torque, power, angles, synergies) are resampled onto 101 points of "
    "normalized time [0, 1]; PR is not (below).",
    "Profile cycles: an exoskeleton cycle counts for a profile when the assistance gain stays "
    ">= 0.99 and the active profile does not change during the whole cycle (ramps excluded).",
    "Preferred profile: the mean measured torque over its cycles in the session, else in the "
    "validation files, else its nominal curve (marked 'nominal').",
    "Power: P = omega * tau, omega the encoder hip velocity (rad/s), tau the commanded torque "
    "(Nm), as in the paper's Methods; flexion positive for both.",
    "PR = mean|P| over samples with P < 0 divided by mean P over samples with P > 0, per "
    "cycle, from the cycle's raw telemetry samples at the controller rate (500 Hz: heel strike "
    "included, the next heel strike excluded), not from the 101 resampled points (on which the "
    "share of negative samples would be quantized to about 1 %GC); a profile's PR is the mean "
    "over its cycles (both legs). PR chosen / discarded: the mean over decided comparisons "
    "(not 'about equal') of the chosen and the other profile's PR.",
    "Stance/swing: stance = heel strike to foot-off, swing = foot-off to the next heel strike, "
    "ratio = total stance over total swing time of the cycles inside the comparison's two "
    "trials, both legs. Foot-off is the motion-capture contact's falling edge; without motion "
    "capture it is estimated at peak hip extension, which precedes foot-off, so that ratio "
    "reads low.",
    "Heel-strike agreement: each motion-capture strike is matched to the nearest exoskeleton "
    "strike within 150 ms (one-to-one); dt = exoskeleton minus motion capture.",
    "Synergies: hip against knee flexion of the right leg, mean over the cycles of each trial.",
    "MVNX: frames of type 'normal' only; hip and knee flexion are the third jointAngle value "
    "of jRightHip/jRightKnee/jLeftHip/jLeftKnee; a foot is in contact when heel or toe is. "
    "Aligned by the recording's Unix start time against the session origin (else the first "
    "right heel strikes), refined by cross-correlating hip flexion with the encoder angle "
    "within half a stride.",
    "Validation: a group counts as passed when the preferred profile was chosen in more than "
    "half of that group's comparisons ('about equal' is not chosen).",
    "Group test: two-sided Wilcoxon signed-rank test, exact (over all 2^m signs; tied "
    "magnitudes share their average rank), of PR chosen vs PR discarded, one pair per "
    "subject, zero differences dropped. With m "
    "non-zero differences the smallest p an exact two-sided test can give is 2 / 2^m, below "
    "0.05 only from m = 6: with fewer the test is reported as not informative, without a "
    "p-value.",
)
