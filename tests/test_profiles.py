"""Torque profiles: shape properties over the whole grid, perturbation, scaling."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from prefex_cli.errors import UsageError
from prefex_cli.profiles import (
    LobeShape,
    Smoothing,
    TorqueLimit,
    TorqueProfile,
    lobe_bounds_pct,
    smoothstep,
)
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.records.features import FEATURE_NAMES

SPACE = ProtocolSpec().features
COUNTS = SPACE.grid_counts()


@st.composite
def grid_profiles(draw: st.DrawFn) -> TorqueProfile:
    indices = np.array([draw(st.integers(0, int(c) - 1)) for c in COUNTS])
    return TorqueProfile(tuple(float(v) for v in SPACE.from_indices(indices)))


shapes = st.builds(
    LobeShape,
    extension_fall_pct=st.sampled_from([10.0, 20.0, 25.0]),
    flexion_fall_pct=st.sampled_from([10.0, 15.0]),
    plateau_pct=st.sampled_from([0.0, 2.0, 5.0]),
    smoothing=st.sampled_from(list(Smoothing)),
)


@settings(max_examples=300, deadline=None)
@given(grid_profiles(), shapes)
def test_curve_is_continuous_bounded_and_peaks_at_peak_times(
    profile: TorqueProfile, shape: LobeShape
) -> None:
    phase = np.linspace(-100.0, 200.0, 30001)  # 0.01 %GC steps over three cycles
    torque = profile.torque_nm(phase, shape)
    ext, flex = profile["extension_peak_torque"], profile["flexion_peak_torque"]
    # continuous: a lobe's smoothstep is steepest at 1.5 (C1) or 1.875 (C2) * peak / its knot
    # span; where the extension lobe's fall overlaps the flexion lobe's rise (the hypothesis
    # profiles need not keep a protocol's no-overlap rule), both slopes add up. A step of the
    # torque would be a whole peak in one 0.01 %GC sample, far above this bound.
    shortest = min(
        profile["extension_rise_time"],
        profile["flexion_rise_time"],
        shape.extension_fall_pct,
        shape.flexion_fall_pct,
    )
    max_step = 1.875 * (ext + flex) / shortest * 0.01
    assert np.max(np.abs(np.diff(torque))) <= max_step + 1e-9
    assert torque.min() >= -ext - 1e-12 and torque.max() <= flex + 1e-12
    peaks = profile.torque_nm(
        np.array([profile["extension_peak_time"], profile["flexion_peak_time"]]), shape
    )
    assert peaks[0] == pytest.approx(-ext, abs=1e-12)
    assert peaks[1] == pytest.approx(flex, abs=1e-12)
    # periodic: wraps modulo 100 %GC
    np.testing.assert_allclose(
        profile.torque_nm(phase[:10001], shape),
        profile.torque_nm(phase[:10001] + 100.0, shape),
        atol=1e-9,
    )


@settings(max_examples=200, deadline=None)
@given(grid_profiles(), shapes)
def test_zero_outside_lobes(profile: TorqueProfile, shape: LobeShape) -> None:
    bounds = lobe_bounds_pct(profile, shape)
    phase = np.linspace(0.0, 100.0, 2001)
    torque = profile.torque_nm(phase, shape)
    inside = np.zeros_like(phase, dtype=bool)
    for onset, end in bounds.values():
        d = np.mod(phase - onset, 100.0)
        inside |= d <= (end - onset)
    assert np.all(torque[~inside] == 0.0)
    # the knots that no other lobe can reach are exactly zero
    ext_onset, flex_end = bounds["extension"][0], bounds["flexion"][1]
    assert profile.torque_nm(np.array([ext_onset, flex_end]), shape) == pytest.approx([0, 0])


def test_extension_onset_wraps_into_previous_cycle() -> None:
    profile = TorqueProfile((7.0, 10.0, 20.0, 7.0, 60.0, 15.0))
    # onset at -10 %GC = 90 %GC of the previous cycle: torque already negative at 95 %GC
    torque = profile.torque_nm(np.array([89.0, 95.0, 0.0, 10.0]))
    assert torque[0] == 0.0
    assert torque[1] < 0.0 and torque[2] < torque[1]
    assert torque[3] == -7.0


@pytest.mark.parametrize("smoothing", list(Smoothing))
def test_smoothstep_knots(smoothing: Smoothing) -> None:
    x = np.array([0.0, 0.5, 1.0])
    np.testing.assert_allclose(smoothstep(x, smoothing), [0.0, 0.5, 1.0])
    h = 1e-6
    slope = (
        smoothstep(np.array([h, 1.0]), smoothing) - smoothstep(np.array([0.0, 1.0 - h]), smoothing)
    ) / h
    np.testing.assert_allclose(slope, [0.0, 0.0], atol=1e-5)


def test_c1_smoothstep_value_hand_computed() -> None:
    # 3 (0.25)^2 - 2 (0.25)^3 = 0.15625
    assert smoothstep(np.array([0.25]), Smoothing.C1)[0] == pytest.approx(0.15625)
    # 6 x^5 - 15 x^4 + 10 x^3 at 0.25 = 0.103515625
    assert smoothstep(np.array([0.25]), Smoothing.C2)[0] == pytest.approx(0.103515625)


def test_torque_limit_is_enforced_and_capped_at_device_maximum() -> None:
    profile = TorqueProfile((9.0, 15.0, 15.0, 9.0, 60.0, 15.0))
    torque = profile.torque_nm(np.linspace(0, 100, 1001), limit=TorqueLimit(8.0))
    assert torque.min() == -8.0 and torque.max() == 8.0
    with pytest.raises(UsageError, match=r"torque limit must be in \(0, 32\] Nm, got 40"):
        TorqueLimit(40.0)


@pytest.mark.parametrize(
    ("group", "sign", "changed", "expected"),
    [
        ("peak_torques", 1, ("extension_peak_torque", "flexion_peak_torque"), (9.0, 8.5)),
        ("peak_times", -1, ("extension_peak_time", "flexion_peak_time"), (5.0, 53.0)),
        ("rise_times", 1, ("extension_rise_time", "flexion_rise_time"), (22.0, 19.0)),
    ],
)
def test_perturbation(
    group: str, sign: int, changed: tuple[str, str], expected: tuple[float, float]
) -> None:
    base = TorqueProfile((7.0, 12.0, 15.0, 6.5, 60.0, 12.0), id=3)
    moved = base.perturbed(group, sign, 2.0, 7.0)
    assert tuple(moved[name] for name in changed) == expected
    for name in FEATURE_NAMES:
        if name not in changed:
            assert moved[name] == base[name]
    assert moved.id == -1


def test_perturbation_keeps_profile_valid() -> None:
    base = TorqueProfile((1.0, 12.0, 5.0, 1.5, 60.0, 6.0))
    assert base.perturbed("peak_torques", -1, 2.0, 7.0)["extension_peak_torque"] == 0.0
    assert base.perturbed("rise_times", -1, 2.0, 7.0)["extension_rise_time"] == 1.0
    with pytest.raises(UsageError, match="unknown perturbation group 'knees'"):
        base.perturbed("knees", 1, 2.0, 7.0)


def test_scaling_round_trip() -> None:
    features = np.array([[5.0, 10.0, 10.0, 5.0, 55.0, 10.0], [8.0, 20.0, 20.0, 8.0, 65.0, 20.0]])
    scaled = SPACE.scale(features)
    np.testing.assert_allclose(scaled, [[0.0] * 6, [1.0] * 6])
    np.testing.assert_allclose(SPACE.unscale(scaled), features)


def test_profile_rejects_wrong_length() -> None:
    with pytest.raises(UsageError, match="a torque profile has 6 features, got 5"):
        TorqueProfile((1.0, 2.0, 3.0, 4.0, 5.0))
