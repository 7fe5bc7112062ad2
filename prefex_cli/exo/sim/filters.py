"""Causal low-pass filters of order 1 and 2, with their state carried from call to call.

- :func:`butterworth_lowpass`: the 2nd-order Butterworth low-pass (``scipy.signal.butter``: the
  bilinear transform with the cutoff prewarped; unit gain at DC, |H| = 1 / sqrt(2) at f_c).
- :func:`first_order_lag`: y_i = p y_{i-1} + (1 - p) x_i, p = exp(-1 / (f_s tau)).

:class:`RecursiveFilter` runs ``scipy.signal.lfilter`` along axis 0 and hands each call's final
conditions to the next call as its initial ones. lfilter (direct form II transposed) does the
same floating-point operations for every sample whatever came before it in the call, so a
signal cut into calls anywhere gives the same bits as the whole signal in one call: a session
gives the same telemetry at any tick size. scipy.signal (slow to import) is imported with
this module, which only the simulator, the phase estimator and the device kit import, so never
while a clock runs: imported when the first filter was built, it made a simulator opened on a
running clock start behind it by the import (prefex exo check sim saw its first samples late).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from ...errors import UsageError


def butterworth_lowpass(
    cutoff_hz: float, rate_hz: float
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(b, a) of the 2nd-order Butterworth low-pass at ``cutoff_hz`` for ``rate_hz`` samples/s."""
    if not (rate_hz > 0 and 0 < cutoff_hz < rate_hz / 2):
        raise UsageError(
            f"Butterworth filter: need 0 < cutoff ({cutoff_hz} Hz) < half the "
            f"sample rate ({rate_hz} Hz)"
        )
    b, a = signal.butter(2, cutoff_hz, fs=rate_hz)
    return tuple(map(float, b)), tuple(map(float, a))


def first_order_lag(
    time_constant_s: float, rate_hz: float
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(b, a) of y_i = p y_{i-1} + (1 - p) x_i, p = exp(-1 / (rate_hz time_constant_s))."""
    if not (time_constant_s > 0 and rate_hz > 0):
        raise UsageError("first-order lag: time constant and sample rate must be positive")
    pole = math.exp(-1.0 / (rate_hz * time_constant_s))
    return (1.0 - pole,), (1.0, -pole)


class RecursiveFilter:
    """y = H(z) x along axis 0 of inputs shaped ``(n, *channels)``; state carried between calls.

    ``start_at_rest``: the filter starts as if its first input sample had been there forever
    (no start-up transient: ``scipy.signal.lfilter_zi`` scaled by that sample); otherwise from
    zero state.
    """

    def __init__(
        self,
        b: Sequence[float],
        a: Sequence[float],
        channels: tuple[int, ...] = (),
        start_at_rest: bool = False,
    ) -> None:
        if len(a) not in (2, 3) or a[0] != 1.0 or not 0 < len(b) <= len(a):
            raise UsageError(
                "recursive filter: need a = (1, a1) or (1, a1, a2) and len(b) <= len(a)"
            )
        if not np.all(np.abs(np.roots(a)) < 1.0):
            raise UsageError("recursive filter: the poles must lie inside the unit circle")
        self._lfilter = signal.lfilter
        self._b = np.asarray(b, dtype=float)
        self._a = np.asarray(a, dtype=float)
        self._channels = tuple(channels)
        self._rest = signal.lfilter_zi(self._b, self._a)  # the state for a unit constant input
        self._state: NDArray[np.float64] | None = (
            None if start_at_rest else np.zeros((len(a) - 1, *self._channels))
        )

    def step(self, x: ArrayLike) -> NDArray[np.float64]:
        """The outputs for the next ``n`` input samples, same shape as ``x``."""
        values = np.asarray(x, dtype=float)
        if values.shape[1:] != self._channels:
            raise UsageError(
                f"recursive filter: input shape {values.shape} does not match "
                f"(n, {', '.join(map(str, self._channels))})"
            )
        if values.shape[0] == 0:
            return values.copy()
        if self._state is None:
            self._state = np.multiply.outer(self._rest, values[0])
        out, self._state = self._lfilter(self._b, self._a, values, axis=0, zi=self._state)
        return np.asarray(out)
