"""Joint power and the power ratio of the paper (its section on data analysis).

P(t) = omega(t) * tau(t) in W, omega in rad/s, tau in Nm. With flexion positive for both,
P > 0 when torque and motion agree (an extension torque while the hip extends), P < 0 when the
device brakes the joint. PR = mean(|P| over samples with P < 0) / mean(P over samples with
P > 0): lower is better (less negative power transmitted).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def joint_power_w(velocity_deg_s: ArrayLike, torque_nm: ArrayLike) -> NDArray[np.float64]:
    """Elementwise P = omega * tau, omega converted from deg/s to rad/s."""
    return np.deg2rad(np.asarray(velocity_deg_s, dtype=float)) * np.asarray(torque_nm, float)


def power_ratio(power_w: ArrayLike) -> float:
    """PR = mean|P-| / mean(P+) over all given samples (NaN if there is no positive power).

    The means are over the samples of each sign (as in the paper: the mean negative power
    magnitude over the mean positive power).
    """
    p = np.asarray(power_w, dtype=float).ravel()
    positive = p[p > 0]
    negative = p[p < 0]
    if positive.size == 0:
        return float("nan")
    if negative.size == 0:
        return 0.0
    return float(np.mean(-negative) / np.mean(positive))
