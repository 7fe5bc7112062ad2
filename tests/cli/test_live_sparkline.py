"""The live screen's sparkline: a sample a device could not measure is a gap, not a crash
(a plug-in device without a sensor may report NaN; the screen crashed mid-session before)."""

from __future__ import annotations

import numpy as np

from prefex_cli.cli.live_display import _BARS, sparkline


def test_nan_is_a_gap_and_the_rest_is_scaled() -> None:
    line = sparkline(np.array([-10.0, np.nan, 10.0, 0.0]), -10, 10)
    assert line == _BARS[0] + " " + _BARS[-1] + _BARS[round(0.5 * (len(_BARS) - 1))]
