"""How late a vector sensor's readings are against the gyro's, measured on the data.

A magnetometer sampled more slowly than the gyro, or behind a digital filter, reports the field
some milliseconds late; at 2 rad/s a 14 ms lag is a 1.6° error in every reading. The Earth's
field stands still in the gyro's strapdown frame (``quasi_inertial.strapdown``): with the right
lag L the readings r(k + L) turned into that frame vary only by their noise, with a wrong one
they also swing with the rotation. The lag is the L (whole samples) that minimizes the
readings' scatter about their 0.5 s moving mean in the strapdown frame, over the accepted
readings; it is kept only if it explains the readings clearly better than no lag (the scatter
is 2 % lower), so a still sensor reports 0.
"""

from __future__ import annotations

import numpy as np
import scipy.ndimage as nd
from numpy.typing import NDArray

from reconstruct.quasi_inertial import strapdown
from sensors.quaternions import rotate_xyzw

#: the scatter must fall by this fraction for a lag to be reported
_EVIDENCE = 0.02


def shifted_readings(readings: NDArray[np.float64], lag: int) -> NDArray[np.float64]:
    """The readings moved ``lag`` samples earlier (the last ones repeated; negative: later)."""
    if lag == 0:
        return readings
    if lag > 0:
        return np.concatenate([readings[lag:], np.repeat(readings[-1:], lag, axis=0)])
    return np.concatenate([np.repeat(readings[:1], -lag, axis=0), readings[:lag]])


def _scatter(i_from_imu, unit, use, window: int) -> float:
    in_i = rotate_xyzw(i_from_imu, unit)
    mean = nd.uniform_filter1d(in_i, window, axis=0, mode='nearest')
    return float(np.mean(np.sum((in_i - mean)[use] ** 2, axis=1)))


def reading_lag(
    rate_imu: NDArray[np.float64],
    readings: NDArray[np.float64],
    rate_hz: float,
    *,
    usable: NDArray[np.bool_] | None = None,
    max_lag_s: float = 0.05,
) -> int:
    """The readings' lag behind the gyro, whole samples (≥ 0 late, < 0 early).

    Args:
        rate_imu: Gyro rates, rad/s (N, 3), each over [t_k, t_k+1) (bias-corrected or not:
            over 0.5 s a bias barely turns the frame).
        readings: A fixed direction's readings in sensor axes (N, 3), any norm.
        rate_hz: Sampling rate (shared by both).
        usable: Readings to score (undisturbed), (N,) bool.
        max_lag_s: The lags tried, ± this.
    """
    unit = readings / np.linalg.norm(readings, axis=1, keepdims=True)
    ok = np.all(np.isfinite(unit), axis=1)
    use = ok if usable is None else ok & usable
    if use.sum() < rate_hz:
        return 0
    unit = np.where(ok[:, None], unit, 0.0)
    i_from_imu = strapdown(np.nan_to_num(rate_imu), 1.0 / rate_hz)
    window = max(3, round(0.5 * rate_hz))
    span = max(1, round(max_lag_s * rate_hz))
    lags = np.arange(-span, span + 1)
    cost = np.array(
        [_scatter(i_from_imu, shifted_readings(unit, int(lag)), use, window) for lag in lags]
    )
    best = int(lags[np.argmin(cost)])
    return best if cost.min() < (1 - _EVIDENCE) * cost[span] else 0


__all__ = ['reading_lag', 'shifted_readings']
